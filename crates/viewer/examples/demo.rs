//! Writes a viewer page, an error figure and a study page for one clip
//! against its own encoding at `t_L = 0.01`:
//!
//! `cargo run -p mocap-viewer --example demo -- CLIP.amc|CLIP.bvh OUT_DIR`

use std::path::PathBuf;

use mocap_codec::{Decoder, Encoder, Settings};
use mocap_io::clip::{self, Clip};
use mocap_viewer::study::{self, StudyClip, StudyOptions};
use mocap_viewer::{plot_errors, view_page, ViewOptions};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let (Some(input), Some(out)) = (args.next(), args.next()) else {
        return Err("usage: demo CLIP OUT_DIR".into());
    };
    let input = PathBuf::from(input);
    let out = PathBuf::from(out);
    std::fs::create_dir_all(&out)?;
    let a = clip::load(&input, None, None, &mocap_io::Limits::default())?;
    let db = mocap_codec::default_database()?;
    let enc = Encoder::new(Some(&db), Settings::default().with_t_l(0.01))?
        .encode(&a.skeleton, &a.motion)?;
    let dec = Decoder::new(Some(&db)).decode(&enc.bytes, Some(&a.skeleton))?;
    let b = Clip {
        motion: dec.motion,
        ..a.clone()
    };
    let name = input
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or("clip")
        .to_string();
    let opts = ViewOptions {
        title: format!("{name}: original vs t_L = 0.01"),
        labels: ["original".into(), "decoded (t_L 0.01)".into()],
        ..ViewOptions::default()
    };
    let page = view_page(&a, Some(&b), &opts)?;
    std::fs::write(out.join("view.html"), &page)?;
    plot_errors(&a, &b, &out.join("errors.svg"))?;
    let prepared = study::prepare(
        &[StudyClip { name, clip: a }],
        &out.join("study"),
        &StudyOptions::default(),
    )?;
    println!(
        "view.html {} bytes; study page {} bytes",
        page.len(),
        prepared.page_bytes
    );
    Ok(())
}
