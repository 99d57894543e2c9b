//! The clip manifest (`xtask/clips.toml`): which clips the paper used, in
//! which role, at which frame rate, and the figures it reports for them.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use serde::Deserialize;

/// Path of the manifest in the repository.
pub fn default_path() -> PathBuf {
    crate::workspace_root().join("xtask/clips.toml")
}

/// What the paper used a clip for (or `Extra`: a shared clip the paper does not use).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Role {
    /// Trains the primitive database.
    Training,
    /// Compressed in Table 1 (and Table 2).
    Evaluated,
    /// Compressed in the `S_M` delay experiment of section 3.
    Delay,
    /// Not in the paper; another shared CMU clip, compressed in Tables 1 and 2.
    Extra,
}

impl Role {
    /// Short name.
    pub fn label(self) -> &'static str {
        match self {
            Role::Training => "training",
            Role::Evaluated => "evaluated",
            Role::Delay => "delay",
            Role::Extra => "extra (not in the paper)",
        }
    }
}

/// One clip of the manifest.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ClipEntry {
    /// CMU name, e.g. `61_04`.
    pub name: String,
    /// What the clip shows.
    pub description: String,
    /// The AMC file relative to the data directory (its `.asf` is found
    /// beside it); the clip is "not available" when the file is absent.
    pub file: String,
    /// Frames per second (AMC files carry none; from the CMU index).
    pub fps: f64,
    /// Roles in the paper.
    pub roles: Vec<Role>,
    /// The paper's Table 1 compression ratio, when it gives one.
    #[serde(default)]
    pub paper_cr: Option<f64>,
    /// The paper's Table 2 row (one ratio per [`Manifest::t_l_sweep`] entry).
    #[serde(default)]
    pub paper_sweep: Option<Vec<f64>>,
    /// The paper's delay figures (one ratio per [`Manifest::delay_s_m`] entry).
    #[serde(default)]
    pub paper_delay: Option<Vec<f64>>,
    /// Remarks shown beside the clip.
    #[serde(default)]
    pub note: Option<String>,
}

impl ClipEntry {
    /// Whether the clip has `role`.
    pub fn has(&self, role: Role) -> bool {
        self.roles.contains(&role)
    }

    /// Roles as `training, evaluated`.
    pub fn roles_label(&self) -> String {
        self.roles
            .iter()
            .map(|r| r.label())
            .collect::<Vec<_>>()
            .join(", ")
    }

    /// The AMC path under `data`.
    pub fn path(&self, data: &Path) -> PathBuf {
        data.join(&self.file)
    }

    /// CMU subject (`61` of `61_04`).
    pub fn subject(&self) -> &str {
        self.name.split('_').next().unwrap_or(&self.name)
    }
}

/// The manifest.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Manifest {
    /// `t_L` of Table 1 (must be one of [`t_l_sweep`](Self::t_l_sweep)).
    pub table1_t_l: f64,
    /// `t_L` values of Table 2.
    pub t_l_sweep: Vec<f64>,
    /// `S_M` values of the delay experiment.
    pub delay_s_m: Vec<usize>,
    /// The clips, in the order tables list them.
    #[serde(rename = "clip")]
    pub clips: Vec<ClipEntry>,
}

impl Manifest {
    /// Parses and checks manifest text.
    pub fn parse(text: &str) -> Result<Manifest> {
        let m: Manifest = toml::from_str(text).context("parsing the clip manifest")?;
        m.validate()?;
        Ok(m)
    }

    /// Reads and checks a manifest file.
    pub fn load(path: &Path) -> Result<Manifest> {
        let text =
            std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
        Self::parse(&text).with_context(|| format!("in {}", path.display()))
    }

    /// Index of [`table1_t_l`](Self::table1_t_l) in the sweep.
    pub fn table1_index(&self) -> Option<usize> {
        self.t_l_sweep.iter().position(|t| *t == self.table1_t_l)
    }

    fn validate(&self) -> Result<()> {
        if self.table1_index().is_none() {
            bail!(
                "table1_t_l = {} is not in t_l_sweep {:?}",
                self.table1_t_l,
                self.t_l_sweep
            );
        }
        if let Some(t) = self
            .t_l_sweep
            .iter()
            .find(|t| !(t.is_finite() && **t > 0.0 && **t <= 1.0))
        {
            bail!("t_L = {t} not in (0, 1]");
        }
        if self.delay_s_m.iter().any(|s| !(2..=1024).contains(s)) {
            bail!("delay_s_m {:?}: S_M must be in 2..=1024", self.delay_s_m);
        }
        let mut names = BTreeSet::new();
        for c in &self.clips {
            if !names.insert(c.name.as_str()) {
                bail!("clip {} listed twice", c.name);
            }
            if !(c.fps.is_finite() && c.fps > 0.0) {
                bail!("clip {}: fps {} not positive", c.name, c.fps);
            }
            if c.roles.is_empty() {
                bail!("clip {} has no role", c.name);
            }
            if let Some(r) = &c.paper_sweep {
                if r.len() != self.t_l_sweep.len() {
                    bail!(
                        "clip {}: paper_sweep has {} values, t_l_sweep {}",
                        c.name,
                        r.len(),
                        self.t_l_sweep.len()
                    );
                }
            }
            if let Some(r) = &c.paper_delay {
                if r.len() != self.delay_s_m.len() {
                    bail!(
                        "clip {}: paper_delay has {} values, delay_s_m {}",
                        c.name,
                        r.len(),
                        self.delay_s_m.len()
                    );
                }
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const HEAD: &str = "table1_t_l = 0.01\nt_l_sweep = [0.005, 0.01]\ndelay_s_m = [16, 32]\n";

    #[test]
    fn repository_manifest_parses() {
        let m = Manifest::load(&default_path()).unwrap();
        assert!(m.clips.iter().any(|c| c.name == "61_04"));
        for c in m.clips.iter().filter(|c| c.has(Role::Delay)) {
            assert!(c.paper_delay.is_some(), "{}", c.name);
        }
    }

    #[test]
    fn rejects_bad_manifests() {
        let clip = "[[clip]]\nname = \"a\"\ndescription = \"\"\nfile = \"a.amc\"\nfps = 60\nroles = [\"delay\"]\n";
        assert!(Manifest::parse(&format!("{HEAD}{clip}")).is_ok());
        let twice = format!("{HEAD}{clip}{clip}");
        assert!(Manifest::parse(&twice).is_err());
        let off = HEAD.replace("table1_t_l = 0.01", "table1_t_l = 0.02");
        assert!(Manifest::parse(&format!("{off}{clip}")).is_err());
        let short = format!("{HEAD}{clip}paper_delay = [1]\n");
        assert!(Manifest::parse(&short).is_err());
        let unknown = format!("{HEAD}{clip}colour = 1\n");
        assert!(Manifest::parse(&unknown).is_err());
        let no_role = clip.replace("[\"delay\"]", "[]");
        assert!(Manifest::parse(&format!("{HEAD}{no_role}")).is_err());
    }
}
