//! The whole ratio-table run: every available clip of the manifest under
//! every setup the tables need, the ablations and the baselines.

use std::path::PathBuf;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::{Duration, Instant};

use anyhow::{anyhow, Context, Result};
use mocap_codec::{Encoded, Settings};
use mocap_primitives::Database;

use crate::baselines::{self, Baselines};
use crate::manifest::{ClipEntry, Manifest, Role};
use crate::measure::{self, Errors, Loaded, Row, Setup, Variant};
use crate::primitives_only;

/// What to run.
#[derive(Debug, Clone)]
pub struct Options {
    /// Data directory.
    pub data: PathBuf,
    /// The manifest.
    pub manifest: Manifest,
    /// Timed runs per median (0: no timing).
    pub runs: usize,
    /// Clips measured at once (forced to 1 when timing).
    pub threads: usize,
    /// Directory for the decoded files (each is deleted once read back).
    pub scratch: PathBuf,
}

/// The database every stream refers to.
#[derive(Debug, Clone, PartialEq)]
pub struct DbInfo {
    /// Serialized size.
    pub bytes: usize,
    /// Fingerprint (recorded in every stream).
    pub fingerprint: u64,
    /// Joints.
    pub joints: usize,
    /// Primitives over all joints.
    pub primitives: usize,
    /// Clips it was trained from (its own record).
    pub trained_from: Vec<String>,
    /// The manifest's available training clips.
    pub training_role: Vec<String>,
    /// Fingerprint of a database trained now from the manifest's training
    /// clips as `train-default-db` trains.
    pub retrained_fingerprint: u64,
    /// Fingerprint of the embedded stream models.
    pub models_fingerprint: u64,
    /// Fingerprint of stream models trained now as `train-default-db` trains
    /// them (with the embedded database).
    pub retrained_models_fingerprint: u64,
    /// Fingerprint of the embedded payload models of containers.
    pub payload_fingerprint: u64,
    /// Fingerprint of payload models trained now as `train-default-db`
    /// trains them.
    pub retrained_payload_fingerprint: u64,
    /// The same two of the short-window payload models (embedded, trained
    /// now).
    pub short_payload_fingerprints: (u64, u64),
}

impl DbInfo {
    /// Whether the embedded database is what the training roles give.
    pub fn matches_training(&self) -> bool {
        self.fingerprint == self.retrained_fingerprint
    }

    /// Whether the embedded stream and payload models are what training gives.
    pub fn models_match_training(&self) -> bool {
        self.models_fingerprint == self.retrained_models_fingerprint
            && self.payload_fingerprint == self.retrained_payload_fingerprint
            && self.short_payload_fingerprints.0 == self.short_payload_fingerprints.1
    }
}

/// The primitives-only ablation of a clip.
#[derive(Debug, Clone, PartialEq)]
pub struct PrimRow {
    /// Settings it follows (segmentation and translation).
    pub setup: Setup,
    /// Rotation segments.
    pub segments: usize,
    /// Estimated bytes.
    pub bytes: usize,
    /// Bits of primitive ids.
    pub id_bits: f64,
    /// Bits of segment lengths.
    pub length_bits: f64,
    /// Bits of translation (as the codec codes it).
    pub translation_bits: f64,
    /// Bits of joints the database lacks.
    pub other_bits: f64,
    /// Joints the database lacks.
    pub unmapped: Vec<String>,
    /// Errors of the decoded file (unbounded).
    pub errors: Errors,
}

/// Everything measured on one clip.
#[derive(Debug, Clone, PartialEq)]
pub struct ClipResults {
    /// Frames.
    pub frames: usize,
    /// Frame rate used.
    pub fps: f64,
    /// DOF values per frame.
    pub dofs: usize,
    /// DOF values x 4 B.
    pub raw_bytes: u64,
    /// AMC file size.
    pub amc_bytes: u64,
    /// One row per `t_l_sweep` entry.
    pub sweep: Vec<Row>,
    /// One row per `delay_s_m` entry (delay clips only).
    pub delay: Vec<Row>,
    /// The same with the paper's zero-crossing segmentation.
    pub delay_zero_crossing: Vec<Row>,
    /// Without the database, at Table 1's `t_L`.
    pub no_database: Row,
    /// The paper's coefficient rule, at Table 1's `t_L`.
    pub paper_coefficients: Row,
    /// The paper's zero-crossing segmentation, at Table 1's `t_L`.
    pub zero_crossing: Row,
    /// Without the in-loop filter, at Table 1's `t_L`.
    pub unfiltered: Row,
    /// With the container's own tables only, at Table 1's `t_L`.
    pub own_tables: Row,
    /// With the search of earlier releases, at Table 1's `t_L`.
    pub earlier_search: Row,
    /// Without cross-joint contexts, at Table 1's `t_L`.
    pub no_joint_contexts: Row,
    /// At the paper's `S_M` (32), at Table 1's `t_L`.
    pub paper_window: Row,
    /// With parent compensation, at Table 1's `t_L`.
    pub compensated: Row,
    /// Primitives only, at Table 1's `t_L`.
    pub primitives_only: PrimRow,
    /// Lossless baselines.
    pub baselines: Baselines,
    /// Error-bounded peers at Table 1's guarantee.
    pub peers: crate::peers::PeerResults,
    /// gltfpack on our `.glb` at Table 1's guarantee.
    pub gltfpack: crate::gltfpack::Outcome,
    /// Streaming at Table 1's `t_L`.
    pub stream: crate::streaming::StreamRow,
}

impl ClipResults {
    /// The Table 1 row.
    pub fn table1<'a>(&'a self, m: &Manifest) -> Option<&'a Row> {
        self.sweep.get(m.table1_index()?)
    }

    /// The ablation rows at Table 1's `t_L`, labelled, in the order every
    /// table shows them (primitives only, an estimate, apart).
    pub fn ablations(&self) -> [(&'static str, &Row); 9] {
        [
            (Variant::NoDatabase.label(), &self.no_database),
            (Variant::PaperCoefficients.label(), &self.paper_coefficients),
            (Variant::ZeroCrossing.label(), &self.zero_crossing),
            (Variant::Unfiltered.label(), &self.unfiltered),
            (Variant::OwnTables.label(), &self.own_tables),
            (Variant::EarlierSearch.label(), &self.earlier_search),
            (Variant::NoJointContexts.label(), &self.no_joint_contexts),
            (Variant::PaperWindow.label(), &self.paper_window),
            (Variant::Compensated.label(), &self.compensated),
        ]
    }
}

/// A manifest clip and, when its file is present, its results.
#[derive(Debug, Clone, PartialEq)]
pub struct ClipOutcome {
    /// Manifest entry.
    pub entry: ClipEntry,
    /// `None`: not available in the data directory.
    pub results: Option<ClipResults>,
}

/// The full run.
#[derive(Debug, Clone)]
pub struct RatioTable {
    /// The manifest.
    pub manifest: Manifest,
    /// Data directory used.
    pub data: PathBuf,
    /// The database.
    pub db: DbInfo,
    /// Clips in manifest order.
    pub clips: Vec<ClipOutcome>,
    /// Timed runs per median (0: none).
    pub runs: usize,
    /// Wall time of the run.
    pub elapsed: Duration,
}

/// Runs everything.
pub fn run(opts: &Options) -> Result<RatioTable> {
    let t0 = Instant::now();
    let m = &opts.manifest;
    let db = mocap_codec::default_database()?;
    let db_info = db_info(&db, opts)?;
    let n = m.clips.len();
    // Largest files first so the threads finish together.
    let mut order: Vec<usize> = (0..n).collect();
    let size = |i: usize| std::fs::metadata(m.clips[i].path(&opts.data)).map_or(0, |md| md.len());
    order.sort_by_key(|&i| std::cmp::Reverse(size(i)));
    let threads = if opts.runs > 0 {
        1
    } else {
        opts.threads.clamp(1, n.max(1))
    };
    // Timed runs code a clip's joints on one thread too, so the timings are
    // of one core; untimed runs let them share every core.
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(if opts.runs > 0 { 1 } else { 0 })
        .build()?;
    let next = AtomicUsize::new(0);
    let slots: Vec<Mutex<Option<Result<Option<ClipResults>>>>> =
        (0..n).map(|_| Mutex::new(None)).collect();
    std::thread::scope(|s| {
        for _ in 0..threads {
            s.spawn(|| loop {
                let k = next.fetch_add(1, Ordering::Relaxed);
                let Some(&i) = order.get(k) else { break };
                let entry = &m.clips[i];
                let r = Loaded::load(entry, &opts.data).and_then(|l| match l {
                    Some(l) => pool.install(|| clip_results(&l, m, &db, opts)).map(Some),
                    None => Ok(None),
                });
                let r = r.with_context(|| format!("clip {}", entry.name));
                if let Ok(mut slot) = slots[i].lock() {
                    *slot = Some(r);
                }
            });
        }
    });
    let mut clips = Vec::with_capacity(n);
    for (entry, slot) in m.clips.iter().zip(slots) {
        let r = slot
            .into_inner()
            .map_err(|_| anyhow!("a worker panicked"))?
            .ok_or_else(|| anyhow!("clip {} was not run", entry.name))??;
        clips.push(ClipOutcome {
            entry: entry.clone(),
            results: r,
        });
    }
    Ok(RatioTable {
        manifest: m.clone(),
        data: opts.data.clone(),
        db: db_info,
        clips,
        runs: opts.runs,
        elapsed: t0.elapsed(),
    })
}

fn db_info(db: &Database, opts: &Options) -> Result<DbInfo> {
    let training: Vec<&ClipEntry> = opts
        .manifest
        .clips
        .iter()
        .filter(|c| c.has(Role::Training) && c.path(&opts.data).is_file())
        .collect();
    let pairs: Vec<(&str, &str)> = training
        .iter()
        .map(|c| (c.subject(), c.name.as_str()))
        .collect();
    let retrained = crate::train::train_from(&opts.data, &pairs)?;
    let models = mocap_codec::stream::default_stream_models()?;
    let retrained_models = crate::train::train_stream_models_from(&opts.data, &pairs, db)?;
    let payload = mocap_codec::stream::default_payload_models()?;
    let defaults = Settings::default();
    let retrained_payload =
        crate::train::train_payload_models_from(&opts.data, &pairs, db, &defaults)?;
    let short = mocap_codec::stream::models::payload_models(
        mocap_codec::container::BUILTIN_PAYLOAD_MODELS_V3,
    )
    .map_or(0, |m| m.fingerprint());
    let short_settings = defaults.with_s_m(mocap_codec::PAPER_S_M);
    let retrained_short =
        crate::train::train_payload_models_from(&opts.data, &pairs, db, &short_settings)?;
    Ok(DbInfo {
        short_payload_fingerprints: (short, retrained_short.fingerprint()),
        payload_fingerprint: payload.fingerprint(),
        retrained_payload_fingerprint: retrained_payload.fingerprint(),
        models_fingerprint: models.fingerprint(),
        retrained_models_fingerprint: retrained_models.fingerprint(),
        bytes: db.encoded_len(),
        fingerprint: db.fingerprint(),
        joints: db.joint_count(),
        primitives: db.joints().iter().map(|j| j.primitive_count()).sum(),
        trained_from: db.params().clip_names.clone(),
        training_role: training.iter().map(|c| c.name.clone()).collect(),
        retrained_fingerprint: retrained.fingerprint(),
    })
}

/// Measures a setup once per clip, reusing a row already measured with the
/// same setup (Table 1 is a Table 2 column; the default `S_M` is a delay figure).
struct Memo<'a> {
    clip: &'a Loaded,
    db: &'a Database,
    opts: &'a Options,
    rows: Vec<(Row, Encoded)>,
}

impl Memo<'_> {
    fn get(&mut self, setup: Setup) -> Result<(Row, &Encoded)> {
        let i = match self.rows.iter().position(|(r, _)| r.setup == setup) {
            Some(i) => i,
            None => {
                let got = measure::measure(
                    self.clip,
                    setup,
                    self.db,
                    &self.opts.scratch,
                    self.opts.runs,
                )?;
                self.rows.push(got);
                self.rows.len() - 1
            }
        };
        let (r, e) = &self.rows[i];
        Ok((r.clone(), e))
    }
}

fn clip_results(clip: &Loaded, m: &Manifest, db: &Database, opts: &Options) -> Result<ClipResults> {
    let s_m = Settings::default().segments.s_m;
    let mut memo = Memo {
        clip,
        db,
        opts,
        rows: Vec::new(),
    };
    let ours = |t_l: f64, s_m: usize| Setup {
        variant: Variant::Ours,
        t_l,
        s_m,
    };
    let mut sweep = Vec::with_capacity(m.t_l_sweep.len());
    for &t in &m.t_l_sweep {
        sweep.push(memo.get(ours(t, s_m))?.0);
    }
    let (mut delay, mut delay_zero_crossing) = (Vec::new(), Vec::new());
    if clip.entry.has(Role::Delay) {
        for &n in &m.delay_s_m {
            delay.push(memo.get(ours(m.table1_t_l, n))?.0);
            let zc = Setup {
                variant: Variant::ZeroCrossing,
                ..ours(m.table1_t_l, n)
            };
            delay_zero_crossing.push(memo.get(zc)?.0);
        }
    }
    let base = ours(m.table1_t_l, s_m);
    let mut ablated = |variant| -> Result<Row> { Ok(memo.get(Setup { variant, ..base })?.0) };
    let no_database = ablated(Variant::NoDatabase)?;
    let paper_coefficients = ablated(Variant::PaperCoefficients)?;
    let zero_crossing = ablated(Variant::ZeroCrossing)?;
    let unfiltered = ablated(Variant::Unfiltered)?;
    let own_tables = ablated(Variant::OwnTables)?;
    let earlier_search = ablated(Variant::EarlierSearch)?;
    let no_joint_contexts = ablated(Variant::NoJointContexts)?;
    let compensated = ablated(Variant::Compensated)?;
    let paper_window = memo
        .get(Setup {
            variant: Variant::PaperWindow,
            s_m: mocap_codec::PAPER_S_M,
            ..base
        })?
        .0;
    let primitives_only = {
        let settings = base.settings();
        let (_, full) = memo.get(base)?;
        let p = primitives_only::reconstruct(clip, db, &settings, full)?;
        let mut motion =
            p.tracks
                .to_motion(&clip.skeleton, clip.motion.angle, Some(&clip.motion))?;
        motion.frame_time = clip.motion.frame_time;
        motion.first_frame_number = clip.motion.first_frame_number;
        motion.amc_header = clip.motion.amc_header.clone();
        let stem = format!("{}_primitives_only", clip.entry.name);
        let (skel, back) = measure::round_trip(
            &opts.scratch,
            &stem,
            &clip.skeleton,
            &motion,
            clip.entry.fps,
        )?;
        let errors = measure::errors(
            clip,
            &skel,
            &back,
            &settings.thresholds.body_map,
            measure::seam_grid(&settings),
        )?;
        PrimRow {
            setup: base,
            segments: p.segments,
            bytes: p.bytes(),
            id_bits: p.id_bits,
            length_bits: p.length_bits,
            translation_bits: p.translation_bits,
            other_bits: p.other_bits,
            unmapped: p.unmapped,
            errors,
        }
    };
    let amc_text = std::fs::read(&clip.path)?;
    let baselines = baselines::measure(&clip.motion, &amc_text)?;
    let peers = crate::peers::measure(clip, &base.settings(), opts.runs)?;
    let gltfpack = crate::gltfpack::measure(clip, &base.settings(), &opts.scratch)?;
    let stream = crate::streaming::measure(clip, db, m.table1_t_l)?;
    Ok(ClipResults {
        frames: clip.frames(),
        fps: clip.entry.fps,
        dofs: clip.motion.channels,
        raw_bytes: clip.raw_bytes(),
        amc_bytes: clip.amc_bytes,
        sweep,
        delay,
        delay_zero_crossing,
        no_database,
        paper_coefficients,
        zero_crossing,
        unfiltered,
        own_tables,
        earlier_search,
        no_joint_contexts,
        paper_window,
        compensated,
        primitives_only,
        baselines,
        peers,
        gltfpack,
        stream,
    })
}
