//! A written `.glb` in a browser: three.js' GLTFLoader in headless Chromium
//! (driven through chromedriver as the viewer's browser tests do), served
//! with three.js from this test's own HTTP server on the loopback interface,
//! no network. The animated bone world positions at a few frames match
//! `mocap_io::fk` within 1e-3 cm.

mod support;
// The viewer's WebDriver client; this test uses only part of it.
#[allow(dead_code)]
#[path = "../../viewer/tests/support/webdriver.rs"]
mod webdriver;

use std::io::{BufRead, BufReader, Write};
use std::net::TcpListener;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use mocap_gltf::{write_glb, WriteOptions};
use mocap_io::fk;
use serde_json::Value;

const TOL_CM: f64 = 1e-3;

/// Serves `/clip.glb`, `/bones.html` and `/three/...` (from node_modules)
/// until the process ends; returns the port.
fn serve(glb: Vec<u8>) -> u16 {
    let l = TcpListener::bind(("127.0.0.1", 0)).unwrap();
    let port = l.local_addr().unwrap().port();
    let glb = Arc::new(glb);
    let web = support::web();
    std::thread::spawn(move || {
        for s in l.incoming() {
            let Ok(mut s) = s else { continue };
            let mut line = String::new();
            let mut r = BufReader::new(s.try_clone().unwrap());
            if r.read_line(&mut line).is_err() {
                continue;
            }
            // Drain the request headers.
            let mut h = String::new();
            while r.read_line(&mut h).is_ok_and(|n| n > 2) {
                h.clear();
            }
            let path = line.split_whitespace().nth(1).unwrap_or("/").to_string();
            let path = path.split('?').next().unwrap_or("/");
            let body: Option<(Vec<u8>, &str)> = if path == "/clip.glb" {
                Some((glb.to_vec(), "model/gltf-binary"))
            } else if path.contains("..") {
                None
            } else {
                let file: PathBuf = match path.strip_prefix("/three/") {
                    Some(rest) => web.join("node_modules/three").join(rest),
                    None => web.join(path.trim_start_matches('/')),
                };
                let kind = match file.extension().and_then(|e| e.to_str()) {
                    Some("js" | "mjs") => "text/javascript",
                    Some("html") => "text/html; charset=utf-8",
                    _ => "application/octet-stream",
                };
                std::fs::read(&file).ok().map(|b| (b, kind))
            };
            let resp = match body {
                Some((b, kind)) => {
                    let mut v = format!(
                        "HTTP/1.1 200 OK\r\nContent-Type: {kind}\r\nContent-Length: {}\r\nConnection: close\r\n\r\n",
                        b.len()
                    )
                    .into_bytes();
                    v.extend(b);
                    v
                }
                None => b"HTTP/1.1 404 Not Found\r\nContent-Length: 0\r\nConnection: close\r\n\r\n"
                    .to_vec(),
            };
            let _ = s.write_all(&resp);
        }
    });
    port
}

fn check(d: &webdriver::Driver, clip_path: &Path) -> f64 {
    let c = support::load(clip_path);
    let glb = write_glb(&c.skeleton, &c.motion, &WriteOptions::default()).unwrap();
    let n = c.motion.frame_count();
    let frames = [0, n / 3, (2 * n) / 3, n - 1];
    let port = serve(glb);
    let list: Vec<String> = frames.iter().map(|f| f.to_string()).collect();
    d.goto(&format!(
        "http://127.0.0.1:{port}/bones.html?frames={}",
        list.join(",")
    ));
    d.wait("window.bonesResult !== undefined", 60);
    let r: Value = d.js("return window.bonesResult;");
    assert!(r.get("error").is_none(), "{}", r["error"]);
    let cm = c.skeleton.units.cm_per_unit().unwrap_or(1.0);
    let poses = fk::poses(&c.skeleton, &c.motion).unwrap();
    let mut worst: f64 = 0.0;
    let mut compared = 0;
    for f in frames {
        let got = &r["frames"][f.to_string()];
        let p = &poses[f];
        let mut points: Vec<(String, glam::DVec3)> = Vec::new();
        for (j, joint) in c.skeleton.joints.iter().enumerate() {
            points.push((joint.name.clone(), p.origins[j]));
            if let Some(t) = p.tips[j] {
                // Leaf ends are bones of their own, `<joint>_end`.
                points.push((format!("{}_end", joint.name), t));
            }
        }
        for (name, ours) in points {
            let Some(v) = got[name.as_str()].as_array() else {
                assert!(name.ends_with("_end"), "no bone {name}");
                continue;
            };
            let xyz: Vec<f64> = v.iter().map(|x| x.as_f64().unwrap() * 100.0).collect();
            let ours = ours * cm;
            let dist =
                ((xyz[0] - ours.x).powi(2) + (xyz[1] - ours.y).powi(2) + (xyz[2] - ours.z).powi(2))
                    .sqrt();
            worst = worst.max(dist);
            compared += 1;
        }
    }
    println!(
        "{}: three.js {} bones, {} tracks, {} keys; frames {frames:?}: {compared} bone positions, max deviation {worst:.2e} cm",
        clip_path.display(),
        r["bones"],
        r["tracks"],
        r["keys"]
    );
    assert!(worst <= TOL_CM, "{}: {worst} cm", clip_path.display());
    worst
}

#[test]
fn three_js_plays_the_bones_where_fk_puts_them() {
    if support::node_with_packages().is_none() {
        return;
    }
    let dir = support::artifacts();
    let Some(d) = webdriver::Driver::start(&dir) else {
        support::skip("no Chromium or chromedriver");
        return;
    };
    let clips = support::clips();
    // The bundled clip, and a BVH clip of another skeleton when the data is present.
    check(&d, &clips[0]);
    if let Some(b) = clips
        .iter()
        .find(|p| p.extension().is_some_and(|e| e == "bvh"))
    {
        check(&d, b);
    }
}
