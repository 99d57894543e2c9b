//! Static error figures (SVG, drawn with plotters; text is left to the SVG
//! renderer, so no font files are needed).

use std::path::Path;

use mocap_codec::Settings;
use mocap_io::clip::Clip;
use plotters::prelude::*;

use crate::compare::{compare_with_seams, Comparison};
use crate::error::{write_file, Error, Result};
use crate::Limits;

/// Options of the error figure.
#[derive(Debug, Clone, PartialEq)]
pub struct PlotOptions {
    /// Figure title.
    pub title: String,
    /// Width and height in pixels.
    pub size: (u32, u32),
    /// Reference `t_L` drawn as a line (with `t_U = t_u_ratio * t_L`).
    pub t_l: Option<f64>,
    /// `t_U / t_L` (default: the codec's, [`Thresholds::t_u_ratio`](mocap_codec::settings::Thresholds::t_u_ratio)).
    pub t_u_ratio: f64,
    /// Segment length S_M in frames: the seams marked on the error-jump
    /// panel (fixed runs; 0: none).
    pub s_m: usize,
    /// Bounds on the input.
    pub limits: Limits,
}

impl Default for PlotOptions {
    fn default() -> Self {
        PlotOptions {
            title: "per-joint error over time".into(),
            size: (1200, 1050),
            t_l: None,
            t_u_ratio: Settings::default().thresholds.t_u_ratio,
            s_m: Settings::default().segments.s_m,
            limits: Limits::default(),
        }
    }
}

fn perr<E: std::fmt::Display>(e: E) -> Error {
    Error::Plot(e.to_string())
}

/// The largest value in each of `buckets` equal time spans: keeps every
/// peak while bounding the figure's size.
fn envelope(series: &[f64], fps: f64, buckets: usize) -> Vec<(f64, f64)> {
    let n = series.len();
    if n == 0 || buckets == 0 {
        return Vec::new();
    }
    let per = n.div_ceil(buckets).max(1);
    series
        .chunks(per)
        .enumerate()
        .map(|(i, c)| {
            let t = ((i * per) as f64 + 0.5 * (c.len() - 1) as f64) / fps;
            (t, c.iter().copied().fold(0.0, f64::max))
        })
        .collect()
}

/// Registers a font shipped as a crate under the family the figures use, so
/// text layout never depends on system fonts.
fn register_font() -> Result<()> {
    plotters::style::register_font(
        "sans-serif",
        plotters::style::FontStyle::Normal,
        epaint_default_fonts::UBUNTU_LIGHT,
    )
    .map_err(|_| Error::InvalidArgument("cannot load the embedded font".into()))
}

/// Draws the comparison as SVG text.
pub fn errors_svg(cmp: &Comparison, opts: &PlotOptions) -> Result<String> {
    register_font()?;
    let (w, h) = opts.size;
    if !(200..=8000).contains(&w) || !(200..=8000).contains(&h) {
        return Err(Error::InvalidArgument(
            "plot size must be 200..=8000 px".into(),
        ));
    }
    let fps = if cmp.fps.is_finite() && cmp.fps > 0.0 {
        cmp.fps
    } else {
        1.0
    };
    let dur = (cmp.frames.max(2) - 1) as f64 / fps;
    let buckets = (w as usize).saturating_sub(100).max(10);
    let lower = cmp.max_rotation(true);
    let upper = cmp.max_rotation(false);
    let pos = cmp.max_position_cm();
    let t_u = opts.t_l.map(|t| t * opts.t_u_ratio);
    let rot_max = [
        Comparison::peak(&lower),
        Comparison::peak(&upper),
        t_u.unwrap_or(0.0),
    ]
    .into_iter()
    .fold(1e-6, f64::max)
        * 1.1;
    let pos_max = Comparison::peak(&pos).max(1e-3) * 1.1;
    let lower_c = RGBColor(31, 119, 180);
    let upper_c = RGBColor(255, 127, 14);
    let pos_c = RGBColor(214, 39, 40);
    let jump_c = RGBColor(44, 160, 44);
    let seam_c = RGBColor(148, 103, 189);
    let jump_max = Comparison::peak(&cmp.jump_cm).max(1e-3) * 1.1;
    let sm = &cmp.smooth;
    // Seam frames: jump_cm[f] is the jump into frame f, a seam when f starts
    // a segment.
    let seams: Vec<usize> = if sm.s_m == 0 {
        Vec::new()
    } else {
        (sm.s_m..cmp.frames).step_by(sm.s_m).collect()
    };
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (w, h)).into_drawing_area();
        root.fill(&WHITE).map_err(perr)?;
        let root = root.titled(&opts.title, ("sans-serif", 22)).map_err(perr)?;
        let panels = root.split_evenly((3, 1));
        let mut rot = ChartBuilder::on(&panels[0])
            .margin(12)
            .x_label_area_size(36)
            .y_label_area_size(70)
            .build_cartesian_2d(0f64..dur, 0f64..rot_max)
            .map_err(perr)?;
        rot.configure_mesh()
            .x_desc("time (s)")
            .y_desc("rotation error (quaternion distance)")
            .light_line_style(RGBColor(235, 235, 235))
            .draw()
            .map_err(perr)?;
        for (j, track) in cmp.rotation.iter().enumerate() {
            let is_lower = cmp.figure.lower.get(j).copied().unwrap_or(false);
            let c = if is_lower { lower_c } else { upper_c };
            rot.draw_series(LineSeries::new(
                envelope(track, fps, buckets),
                c.mix(0.25).stroke_width(1),
            ))
            .map_err(perr)?;
        }
        rot.draw_series(LineSeries::new(
            envelope(&lower, fps, buckets),
            lower_c.stroke_width(2),
        ))
        .map_err(perr)?
        .label("max d, lower body")
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], lower_c.stroke_width(2)));
        rot.draw_series(LineSeries::new(
            envelope(&upper, fps, buckets),
            upper_c.stroke_width(2),
        ))
        .map_err(perr)?
        .label("max d, upper body")
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], upper_c.stroke_width(2)));
        if let (Some(tl), Some(tu)) = (opts.t_l, t_u) {
            for (t, c, name) in [(tl, lower_c, "t_L"), (tu, upper_c, "t_U")] {
                rot.draw_series(LineSeries::new(vec![(0.0, t), (dur, t)], c.mix(0.6)))
                    .map_err(perr)?
                    .label(format!("{name} = {t}"))
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c.mix(0.6)));
            }
        }
        rot.configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .draw()
            .map_err(perr)?;

        let mut pc = ChartBuilder::on(&panels[1])
            .margin(12)
            .x_label_area_size(36)
            .y_label_area_size(70)
            .build_cartesian_2d(0f64..dur, 0f64..pos_max)
            .map_err(perr)?;
        pc.configure_mesh()
            .x_desc("time (s)")
            .y_desc("position error (cm)")
            .light_line_style(RGBColor(235, 235, 235))
            .draw()
            .map_err(perr)?;
        for track in &cmp.position_cm {
            pc.draw_series(LineSeries::new(
                envelope(track, fps, buckets),
                RGBColor(120, 120, 120).mix(0.3).stroke_width(1),
            ))
            .map_err(perr)?;
        }
        pc.draw_series(LineSeries::new(
            envelope(&pos, fps, buckets),
            pos_c.stroke_width(2),
        ))
        .map_err(perr)?
        .label("max over joints")
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], pos_c.stroke_width(2)));
        pc.configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .draw()
            .map_err(perr)?;

        let mut jc = ChartBuilder::on(&panels[2])
            .margin(12)
            .x_label_area_size(36)
            .y_label_area_size(70)
            .build_cartesian_2d(0f64..dur, 0f64..jump_max)
            .map_err(perr)?;
        jc.configure_mesh()
            .x_desc("time (s)")
            .y_desc("error jump (cm)")
            .light_line_style(RGBColor(235, 235, 235))
            .draw()
            .map_err(perr)?;
        // Seam lines only while they stay apart; the seam dots always show.
        if !seams.is_empty() && seams.len() <= buckets / 4 {
            jc.draw_series(seams.iter().map(|&f| {
                let t = f as f64 / fps;
                PathElement::new(vec![(t, 0.0), (t, jump_max)], seam_c.mix(0.2))
            }))
            .map_err(perr)?;
        }
        let j = &sm.jump;
        jc.draw_series(LineSeries::new(
            envelope(&cmp.jump_cm, fps, buckets),
            jump_c.stroke_width(2),
        ))
        .map_err(perr)?
        .label(format!(
            "|e(t) - e(t-1)|, max over joints: p99 {:.4} cm, max {:.4} cm; accel p99 ratio {:.3}",
            j.all.p99,
            j.all.max,
            sm.accel.all.ratio()
        ))
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], jump_c.stroke_width(2)));
        if !seams.is_empty() {
            let dots = seams.iter().filter_map(|&f| {
                let v = *cmp.jump_cm.get(f)?;
                Some(Circle::new((f as f64 / fps, v), 2, seam_c.filled()))
            });
            jc.draw_series(dots)
                .map_err(perr)?
                .label(format!(
                    "at seams (every {} frames): p99 {:.4} cm, inside p99 {:.4} cm; \
                     seam/inside {:.2}",
                    sm.s_m,
                    j.seams.p99,
                    j.inside.p99,
                    sm.seam_inside_ratio()
                ))
                .legend(move |(x, y)| Circle::new((x + 10, y), 3, seam_c.filled()));
        }
        jc.configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .draw()
            .map_err(perr)?;
        root.present().map_err(perr)?;
    }
    Ok(svg)
}

/// Compares B against A and writes the error figure to `path` (`.svg`).
pub fn plot_errors(a: &Clip, b: &Clip, path: &Path) -> Result<()> {
    plot_errors_with(a, b, path, &PlotOptions::default())
}

/// [`plot_errors`] with options.
pub fn plot_errors_with(a: &Clip, b: &Clip, path: &Path, opts: &PlotOptions) -> Result<()> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    match ext.as_deref() {
        Some("svg") => {
            let cmp = compare_with_seams(a, b, &opts.limits, opts.s_m)?;
            write_file(path, errors_svg(&cmp, opts)?.as_bytes())
        }
        _ => Err(Error::InvalidArgument(format!(
            "{}: the error figure is written as .svg",
            path.display()
        ))),
    }
}
