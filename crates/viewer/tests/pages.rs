//! Pages, figures and the study analysis without a browser.

mod support;

use mocap_viewer::compare::{compare, Comparison};
use mocap_viewer::jnd::Model;
use mocap_viewer::staircase::{Config, Observer, Rng, Session};
use mocap_viewer::study::{self, Results, StudyClip, StudyOptions, TrialRecord, RESULTS_FORMAT};
use mocap_viewer::{plot_errors, view_page, Error, Limits, ViewOptions};

#[test]
fn compare_measures_what_the_codec_bounds() {
    let a = support::tiny();
    let same = compare(&a, &a, &Limits::default()).unwrap();
    assert_eq!(Comparison::peak(&same.max_rotation(true)), 0.0);
    assert_eq!(Comparison::peak(&same.max_position_cm()), 0.0);
    assert_eq!(Comparison::peak(&same.jump_cm), 0.0);
    assert_eq!(same.jump_cm.len(), same.frames);
    assert_eq!(same.smooth.accel.all.ratio(), 1.0);
    let t_l = 0.01;
    let b = support::roundtrip(&a, t_l);
    let c = compare(&a, &b, &Limits::default()).unwrap();
    assert_eq!(c.frames, a.motion.frame_count());
    let lower = Comparison::peak(&c.max_rotation(true));
    let upper = Comparison::peak(&c.max_rotation(false));
    assert!(lower <= t_l * (1.0 + 1e-6), "lower {lower}");
    assert!(upper <= 2.0 * t_l * (1.0 + 1e-6), "upper {upper}");
    assert!(lower + upper > 0.0, "a lossy round trip shows some error");
    // A clip of another skeleton is refused.
    let mut other = a.clone();
    other.skeleton.joints[1].name = "renamed".into();
    assert!(matches!(
        compare(&a, &other, &Limits::default()),
        Err(Error::Mismatch(_))
    ));
}

#[test]
fn view_page_is_self_contained_and_deterministic() {
    let a = support::tiny();
    let b = support::roundtrip(&a, 0.01);
    let opts = ViewOptions {
        title: "<tiny> & co".into(),
        ..ViewOptions::default()
    };
    let p = view_page(&a, Some(&b), &opts).unwrap();
    assert_eq!(p, view_page(&a, Some(&b), &opts).unwrap());
    assert!(p.starts_with("<!doctype html>"));
    assert!(p.contains("<title>&lt;tiny&gt; &amp; co</title>"));
    assert!(
        !p.contains("http://") && !p.contains("https://"),
        "no network references"
    );
    assert!(p.contains("\"errors\":{"));
    let single = view_page(&a, None, &ViewOptions::default()).unwrap();
    assert!(single.contains("\"errors\":null"));
    let limits = Limits {
        max_frames: 2,
        ..Limits::default()
    };
    let small = ViewOptions {
        limits,
        ..ViewOptions::default()
    };
    assert!(matches!(
        view_page(&a, None, &small),
        Err(Error::LimitExceeded { .. })
    ));
    let bad = ViewOptions {
        t_l: -1.0,
        ..ViewOptions::default()
    };
    assert!(view_page(&a, None, &bad).is_err());
}

#[test]
fn shared_clip_pages_stay_small() {
    let Some(a) = support::cmu("61", "04") else {
        return;
    };
    let b = support::roundtrip(&a, 0.01);
    let orig = view_page(&a, None, &ViewOptions::default()).unwrap();
    let pair = view_page(&a, Some(&b), &ViewOptions::default()).unwrap();
    let minutes = a.motion.duration() / 60.0;
    let per_minute = pair.len() as f64 / minutes;
    println!(
        "61_04: {:.1} s; original-only page {} bytes, original+decoded(t_L 0.01) page {} bytes, {:.0} bytes per minute",
        a.motion.duration(),
        orig.len(),
        pair.len(),
        per_minute
    );
    assert!(per_minute < 5.0e6, "{per_minute} bytes per minute");
    std::fs::write(support::artifacts().join("view-61_04.html"), &pair).unwrap();
}

#[test]
fn error_figure_is_svg() {
    let a = support::tiny();
    let b = support::roundtrip(&a, 0.01);
    let path = support::artifacts().join("errors-tiny.svg");
    plot_errors(&a, &b, &path).unwrap();
    let svg = std::fs::read_to_string(&path).unwrap();
    assert!(svg.starts_with("<svg"));
    assert!(svg.contains("time (s)") && svg.contains("position error (cm)"));
    assert!(svg.matches("<polyline").count() >= 4, "joint and max lines");
    assert!(svg.contains("error jump (cm)") && svg.contains("accel p99 ratio"));
    assert!(plot_errors(&a, &b, &support::artifacts().join("errors.pdf")).is_err());
}

fn small_study_options() -> StudyOptions {
    StudyOptions {
        config: Config {
            ceiling_level: 13,
            ..Config::paper()
        },
        max_seconds: Some(1.0),
        ..StudyOptions::default()
    }
}

#[test]
fn study_page_holds_every_level_within_its_bound() {
    let clips = [
        StudyClip {
            name: "a".into(),
            clip: support::tiny(),
        },
        StudyClip {
            name: "b".into(),
            clip: support::tiny(),
        },
    ];
    let opts = small_study_options();
    let sp = study::study_page(&clips, &opts).unwrap();
    let again = study::study_page(&clips, &opts).unwrap();
    assert_eq!(sp.html, again.html, "deterministic");
    assert_eq!(sp.manifest.study_id, again.manifest.study_id);
    assert!(sp.html.contains(&sp.manifest.study_id));
    for c in &sp.manifest.clips {
        assert_eq!(c.levels.len(), 13);
        for l in &c.levels {
            assert!(l.max_distance_lower <= l.t_l * (1.0 + 1e-6), "{l:?}");
            assert!(l.max_distance_upper <= 2.0 * l.t_l * (1.0 + 1e-6), "{l:?}");
        }
        // Coarser levels never cost more bytes than the finest.
        assert!(c.levels.last().unwrap().bytes <= c.levels[0].bytes);
    }
    assert!(study::study_page(&[], &opts).is_err());
    let bad = StudyOptions {
        max_seconds: Some(-1.0),
        ..small_study_options()
    };
    assert!(study::study_page(&clips, &bad).is_err());
    let dir = support::artifacts().join("study-tiny");
    let p = study::prepare(&clips, &dir, &opts).unwrap();
    assert_eq!(std::fs::metadata(&p.page).unwrap().len(), p.page_bytes);
    assert!(std::fs::read_to_string(&p.manifest_path)
        .unwrap()
        .contains("\"levels\""));
}

/// The results a page would save for a simulated observer.
fn simulate(participant: &str, seed: u32, obs: Observer, answers: &mut Rng) -> Results {
    let cfg = Config::paper();
    let mut s = Session::new(cfg, 5, seed).unwrap();
    let mut trials = Vec::new();
    while let Some(t) = s.trial() {
        let right = answers.next_f64() < obs.p_correct(cfg.t_l(t.level));
        let chosen = match (right, t.original) {
            (true, o) => o,
            (false, mocap_viewer::staircase::Side::Left) => mocap_viewer::staircase::Side::Right,
            (false, mocap_viewer::staircase::Side::Right) => mocap_viewer::staircase::Side::Left,
        };
        let (correct, _) = s.answer(chosen).unwrap();
        trials.push(TrialRecord {
            index: t.index,
            clip: t.clip,
            level: t.level,
            t_l: cfg.t_l(t.level),
            original: t.original,
            chosen,
            correct,
            response_ms: 900.0 + f64::from(t.index),
        });
    }
    Results {
        format: RESULTS_FORMAT.into(),
        version: 1,
        study_id: "0123456789abcdef".into(),
        clips: ["94_02", "61_04", "02_02", "79_44", "135_04"]
            .map(String::from)
            .to_vec(),
        participant: participant.into(),
        seed,
        config: cfg,
        trials,
        reversals: s.staircase().reversals().to_vec(),
        threshold: s.staircase().threshold(),
        finished: s.staircase().finished(),
        started: None,
        ended: None,
    }
}

#[test]
fn analysis_of_simulated_participants() {
    // Twenty observers with thresholds spread like the paper's outcome.
    let mut answers = Rng::new(77);
    let mut truth = Vec::new();
    let mut files = Vec::new();
    for k in 0..20u32 {
        let t = 0.010 + 0.006 * f64::from(k) / 19.0;
        truth.push(t);
        let r = simulate(
            &format!("P{k:02}"),
            1000 + k,
            Observer {
                threshold: t,
                spread: 0.0012,
            },
            &mut answers,
        );
        let text = serde_json::to_string_pretty(&r).unwrap();
        files.push(study::parse_results(&text, &Limits::default()).unwrap());
    }
    let an = study::analyze(&files).unwrap();
    let true_mean = truth.iter().sum::<f64>() / truth.len() as f64;
    let mean = an.mean.unwrap();
    println!("simulated study: true mean threshold {true_mean:.4}, estimated {mean:.4} (min {:.4}, max {:.4}); psychometric 70.7% point {:?}",
        an.min.unwrap(), an.max.unwrap(), an.psychometric_t70);
    assert_eq!(an.participants.len(), 20);
    assert!((mean - true_mean).abs() < 0.0015, "{mean} vs {true_mean}");
    let t70 = an.psychometric_t70.unwrap();
    assert!((t70 - true_mean).abs() < 0.003, "{t70}");
    let m = an.model.as_ref().unwrap();
    assert!(m.share_noticing(0.006) < 0.2 && m.share_noticing(0.02) > 0.8);
    assert!(an.warnings.is_empty());
    let report = an.report();
    assert!(
        report.contains("P19") && report.contains("psychometric") && report.contains("JND model")
    );
    assert_eq!(an, study::analyze(&files).unwrap(), "deterministic");
}

#[test]
fn tampered_or_foreign_results_are_refused() {
    let mut answers = Rng::new(3);
    let good = simulate(
        "P",
        9,
        Observer {
            threshold: 0.012,
            spread: 0.001,
        },
        &mut answers,
    );
    let lim = Limits::default();
    let ok = serde_json::to_string(&good).unwrap();
    assert!(study::parse_results(&ok, &lim).is_ok());
    let mut r = good.clone();
    r.trials[3].correct = !r.trials[3].correct;
    assert!(matches!(
        study::parse_results(&serde_json::to_string(&r).unwrap(), &lim),
        Err(Error::Results(_))
    ));
    let mut r = good.clone();
    r.trials[5].level += 1;
    assert!(study::parse_results(&serde_json::to_string(&r).unwrap(), &lim).is_err());
    let mut r = good.clone();
    r.seed += 1;
    assert!(study::parse_results(&serde_json::to_string(&r).unwrap(), &lim).is_err());
    let mut r = good.clone();
    r.threshold = Some(0.5);
    assert!(study::parse_results(&serde_json::to_string(&r).unwrap(), &lim).is_err());
    let mut r = good.clone();
    r.format = "other".into();
    assert!(study::parse_results(&serde_json::to_string(&r).unwrap(), &lim).is_err());
    assert!(study::parse_results("{", &lim).is_err());
    let tiny = Limits {
        max_results_bytes: 10,
        ..lim
    };
    assert!(matches!(
        study::parse_results(&ok, &tiny),
        Err(Error::LimitExceeded { .. })
    ));
    assert!(study::analyze(&[]).is_err());
}

#[test]
fn paper_jnd_model_is_labelled_and_plausible() {
    let m = Model::paper();
    assert!(m.label.contains("approximation") && m.label.contains("0.012"));
    println!(
        "paper JND model: mu {:.4} sigma {:.4}; share noticing at 0.008 {:.3}, 0.010 {:.3}, 0.012 {:.3}, 0.014 {:.3}, 0.016 {:.3}",
        m.mu,
        m.sigma,
        m.share_noticing(0.008),
        m.share_noticing(0.010),
        m.share_noticing(0.012),
        m.share_noticing(0.014),
        m.share_noticing(0.016)
    );
    assert!(m.share_noticing(0.012) > 0.3 && m.share_noticing(0.012) < 0.7);
}

#[test]
fn codec_helpers_round_trip() {
    let a = support::tiny();
    let (b, report) = mocap_viewer::codec::roundtrip(&a, 0.01, 2.0).unwrap();
    assert_eq!(b.motion, support::roundtrip(&a, 0.01).motion);
    assert_eq!(b.motion.frame_count(), report.frames);
    assert!(report.max_distance_lower <= 0.01 * (1.0 + 1e-6));
    assert!(mocap_viewer::codec::decode(&a, b"not a stream").is_err());
}
