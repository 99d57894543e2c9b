//! The pages in a real browser: headless Chromium driven through
//! chromedriver, pages loaded from file://. Skipped (with the reason printed)
//! when Chromium or chromedriver is not installed.

mod support;
#[path = "support/webdriver.rs"]
mod webdriver;

use mocap_viewer::staircase::{Config, Session, Side};
use mocap_viewer::study::{self, StudyClip, StudyOptions};
use mocap_viewer::{view_page, Limits, ViewOptions};
use serde_json::json;
use webdriver::Driver;

fn file_url(p: &std::path::Path) -> String {
    format!("file://{}", p.canonicalize().unwrap().display())
}

/// Pixels of a canvas that differ from a background colour.
fn painted(d: &Driver, canvas: &str, bg: [u8; 3]) -> u64 {
    let v = d.js(&format!(
        "var c = document.querySelector('{canvas}'); var p = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
         var n = 0; for (var i = 0; i < p.length; i += 4) {{ if (Math.abs(p[i]-{})+Math.abs(p[i+1]-{})+Math.abs(p[i+2]-{}) > 30) n++; }} return n;",
        bg[0], bg[1], bg[2]
    ));
    v.as_u64().unwrap()
}

/// A checksum of a canvas's pixels.
fn signature(d: &Driver, canvas: &str) -> u64 {
    let v = d.js(&format!(
        "var c = document.querySelector('{canvas}'); var p = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
         var h = 0; for (var i = 0; i < p.length; i++) {{ h = (Math.imul(h, 31) + p[i]) >>> 0; }} return h;"
    ));
    v.as_u64().unwrap()
}

#[test]
fn viewer_page_plays_scrubs_and_plots() {
    let dir = support::artifacts();
    let Some(d) = Driver::start(&dir) else { return };
    let (a, name) = match support::cmu("61", "04") {
        Some(c) => (support::head(&c, 6.0), "61_04 (first 6 s)"),
        None => (support::tiny(), "tiny fixture"),
    };
    let b = support::roundtrip(&a, 0.01);
    let opts = ViewOptions {
        title: format!("{name}: original vs t_L = 0.01"),
        labels: ["original".into(), "decoded, t_L = 0.01".into()],
        ..ViewOptions::default()
    };
    let page = dir.join("view.html");
    std::fs::write(&page, view_page(&a, Some(&b), &opts).unwrap()).unwrap();

    d.goto(&file_url(&page));
    d.wait("document.body.dataset.ready", 30);
    assert_eq!(
        d.js("return document.body.dataset.ready;"),
        json!("1"),
        "{}",
        d.js("return window.mocapViewer.error;")
    );
    assert_eq!(d.js("return window.mocapViewer.hasErrors;"), json!(true));
    let frames = d.js("return window.mocapViewer.frames;").as_u64().unwrap();
    assert_eq!(frames, a.motion.frame_count() as u64);

    // The skeletons and the plot are drawn.
    assert!(
        painted(&d, "#stage", [0x1b, 0x1f, 0x24]) > 500,
        "stage is blank"
    );
    assert!(
        painted(&d, "#plot", [255, 255, 255]) > 2000,
        "plot is blank"
    );
    d.wait("window.mocapViewer.frame() > 3", 10);
    d.screenshot(&dir.join("viewer-playing.png"));

    // Pause, then scrub with the keyboard on the slider: frame, skeleton
    // and plot cursor all follow.
    d.click("#play");
    assert_eq!(
        d.js("return document.getElementById('play').textContent;"),
        json!("Play")
    );
    d.keys("#scrub", "\u{E011}"); // Home
    d.wait("window.mocapViewer.frame() === 0", 5);
    let stage0 = signature(&d, "#stage");
    let plot0 = signature(&d, "#plot");
    let info0 = d.js("return document.getElementById('frameinfo').textContent;");
    d.keys("#scrub", "\u{E010}"); // End
    d.wait(&format!("window.mocapViewer.frame() === {}", frames - 1), 5);
    assert_ne!(
        signature(&d, "#stage"),
        stage0,
        "scrubbing did not redraw the skeletons"
    );
    assert_ne!(
        signature(&d, "#plot"),
        plot0,
        "the plot cursor did not move"
    );
    assert_ne!(
        d.js("return document.getElementById('frameinfo').textContent;"),
        info0
    );
    d.keys("#scrub", "\u{E012}"); // ArrowLeft
    d.wait(&format!("window.mocapViewer.frame() === {}", frames - 2), 5);
    // Clicking the middle of the plot jumps near the middle of the clip.
    d.click("#plot");
    let mid = d.js("return window.mocapViewer.frame();").as_u64().unwrap();
    assert!(
        mid > frames / 4 && mid < frames * 3 / 4,
        "plot click went to frame {mid}"
    );
    assert!(painted(&d, "#stage", [0x1b, 0x1f, 0x24]) > 500);
    d.screenshot(&dir.join("viewer-side.png"));

    // Overlay layout, colouring by position error.
    d.click("#layout option[value=overlay]");
    d.click("#colorby option[value=pos]");
    assert_eq!(
        d.js("return window.mocapViewer.player.layout;"),
        json!("overlay")
    );
    assert!(painted(&d, "#stage", [0x1b, 0x1f, 0x24]) > 300);
    d.screenshot(&dir.join("viewer-overlay.png"));
    assert_eq!(d.js("return window.mocapViewer.error;"), json!(null));
}

#[test]
fn study_page_runs_a_full_staircase() {
    let dir = support::artifacts().join("study");
    let downloads = dir.join("downloads");
    let _ = std::fs::remove_dir_all(&downloads);
    std::fs::create_dir_all(&downloads).unwrap();
    let Some(d) = Driver::start(&downloads) else {
        return;
    };
    let clips: Vec<StudyClip> = match (support::cmu("61", "04"), support::cmu("135", "04")) {
        (Some(x), Some(y)) => vec![
            StudyClip {
                name: "61_04".into(),
                clip: x,
            },
            StudyClip {
                name: "135_04".into(),
                clip: y,
            },
        ],
        _ => vec![
            StudyClip {
                name: "tiny-a".into(),
                clip: support::tiny(),
            },
            StudyClip {
                name: "tiny-b".into(),
                clip: support::tiny(),
            },
        ],
    };
    let opts = StudyOptions {
        start_seconds: 0.0,
        max_seconds: Some(2.0),
        limits: Limits::default(),
        ..StudyOptions::default()
    };
    let prepared = study::prepare(&clips, &dir, &opts).unwrap();
    let (participant, seed) = ("sim-1", 4242u32);
    d.goto(&format!(
        "{}?participant={participant}&seed={seed}&min_view_ms=0",
        file_url(&prepared.page)
    ));
    d.wait("document.body.dataset.ready", 60);
    assert_eq!(
        d.js("return document.body.dataset.ready;"),
        json!("1"),
        "{}",
        d.js("return window.mocapStudy.error;")
    );
    d.click("#start");

    // The scripted participant sees the distortion from t_L 0.012 up and
    // is wrong below; the Rust session predicts every trial.
    let cfg = Config::paper();
    let mut want = Session::new(cfg, clips.len() as u32, seed).unwrap();
    let mut n = 0;
    while let Some(t) = want.trial() {
        d.wait(
            &format!(
                "document.body.dataset.trial === '{}' && !document.getElementById('choose-left').disabled",
                t.index
            ),
            10,
        );
        if n == 0 {
            assert!(
                painted(&d, "#stage", [0x1b, 0x1f, 0x24]) > 500,
                "trial stage is blank"
            );
            d.screenshot(&dir.join("study-trial.png"));
        }
        let pick = if t.level >= 6 {
            t.original
        } else if t.original == Side::Left {
            Side::Right
        } else {
            Side::Left
        };
        // Alternate mouse and keyboard answers.
        match (pick, n % 2) {
            (Side::Left, 0) => d.click("#choose-left"),
            (Side::Right, 0) => d.click("#choose-right"),
            (Side::Left, _) => d.keys("body", "\u{E012}"),
            (Side::Right, _) => d.keys("body", "\u{E014}"),
        }
        want.answer(pick).unwrap();
        n += 1;
    }
    d.wait("document.body.dataset.done === '1'", 10);
    d.click("#download");
    let file = downloads.join(format!("study-{participant}-{seed}.json"));
    let t0 = std::time::Instant::now();
    while !file.exists() {
        assert!(
            t0.elapsed().as_secs() < 15,
            "no download at {}",
            file.display()
        );
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    std::thread::sleep(std::time::Duration::from_millis(200));
    d.screenshot(&dir.join("study-done.png"));

    let r = study::load_results(&file, &Limits::default()).unwrap();
    assert_eq!(r.participant, participant);
    assert_eq!(r.seed, seed);
    assert_eq!(r.study_id, prepared.manifest.study_id);
    assert_eq!(
        r.clips,
        clips.iter().map(|c| c.name.clone()).collect::<Vec<_>>()
    );
    assert_eq!(r.trials.len(), n);
    assert_eq!(r.config, cfg);
    let st = want.staircase();
    assert_eq!(r.reversals, st.reversals());
    assert_eq!(r.reversals, [5, 6, 5, 6, 5, 6, 5, 6, 5, 6]);
    assert_eq!(r.threshold, st.threshold());
    assert!((r.threshold.unwrap() - 0.002 * 17.0 / 3.0).abs() < 1e-12);
    assert!(r.finished);
    for (k, t) in r.trials.iter().enumerate() {
        assert_eq!(t.index as usize, k);
        assert_eq!(t.clip as usize, k % clips.len(), "clips alternate");
        assert_eq!(t.correct, t.level >= 6);
        assert_eq!(t.t_l, cfg.t_l(t.level));
        assert!(t.response_ms >= 0.0);
    }
    let sides = r.trials.iter().filter(|t| t.original == Side::Left).count();
    assert!(sides > 0 && sides < n, "both sides used");
    let an = study::analyze(&[r]).unwrap();
    assert_eq!(an.participants[0].threshold, st.threshold());
}
