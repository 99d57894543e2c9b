//! Rate-distortion plots of a [`RatioTable`], as SVG.
//!
//! Only SVG is written: `plotters` renders text into a bitmap only through a
//! font backend (`ttf`/`ab_glyph`), which needs a font file, while its SVG
//! backend writes text as `<text>` elements the viewer lays out. So the
//! plots need no font on the machine that makes them.

use std::path::Path;

use anyhow::{anyhow, Context, Result};
use plotters::prelude::*;

use crate::ratio::RatioTable;

const COLORS: [RGBColor; 8] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(23, 190, 207),
];

const SIZE: (u32, u32) = (820, 520);

/// One curve: name, points, dashed (the paper's figures).
struct Curve {
    name: String,
    points: Vec<(f64, f64)>,
    paper: bool,
    color: RGBColor,
}

fn err<E: std::fmt::Display>(e: E) -> anyhow::Error {
    anyhow!("plotting: {e}")
}

fn max_of(curves: &[Curve], f: impl Fn(&(f64, f64)) -> f64) -> f64 {
    curves
        .iter()
        .flat_map(|c| c.points.iter().map(&f))
        .fold(0.0, f64::max)
}

fn draw<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    title: &str,
    x_desc: &str,
    curves: &[Curve],
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let x_max = max_of(curves, |p| p.0) * 1.08 + 1e-9;
    let y_max = max_of(curves, |p| p.1) * 1.1 + 1e-9;
    let mut chart = ChartBuilder::on(area)
        .caption(title, ("sans-serif", 18))
        .margin(12)
        .x_label_area_size(42)
        .y_label_area_size(52)
        .build_cartesian_2d(0f64..x_max, 0f64..y_max)
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc(x_desc)
        .y_desc("CR (raw / payload)")
        .draw()
        .map_err(err)?;
    for c in curves {
        let color = c.color;
        let style = ShapeStyle::from(&color).stroke_width(2);
        let series = if c.paper {
            chart
                .draw_series(DashedLineSeries::new(c.points.iter().copied(), 6, 4, style))
                .map_err(err)?
        } else {
            chart
                .draw_series(LineSeries::new(c.points.iter().copied(), style))
                .map_err(err)?
        };
        series.label(c.name.clone()).legend(move |(x, y)| {
            PathElement::new(vec![(x, y), (x + 18, y)], color.stroke_width(2))
        });
        if c.paper {
            chart
                .draw_series(c.points.iter().map(|p| Cross::new(*p, 4, color)))
                .map_err(err)?;
        } else {
            chart
                .draw_series(c.points.iter().map(|p| Circle::new(*p, 3, color.filled())))
                .map_err(err)?;
        }
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperLeft)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()
        .map_err(err)?;
    Ok(())
}

/// Draws one figure twice: SVG (text as text) and PNG (text rasterized with
/// a font shipped as a crate, so no system fonts are needed).
macro_rules! figure {
    ($dir:expr, $stem:expr, $size:expr, |$root:ident| $body:block) => {{
        let mut s = String::new();
        {
            let $root = SVGBackend::with_string(&mut s, $size).into_drawing_area();
            $root.fill(&WHITE).map_err(err)?;
            $body
            $root.present().map_err(err)?;
        }
        let svg_path = $dir.join(format!("{}.svg", $stem));
        std::fs::write(&svg_path, s).with_context(|| format!("writing {}", svg_path.display()))?;
        let png_path = $dir.join(format!("{}.png", $stem));
        {
            let $root = BitMapBackend::new(&png_path, $size).into_drawing_area();
            $root.fill(&WHITE).map_err(err)?;
            $body
            $root.present().map_err(err)?;
        }
    }};
}

/// Registers the embedded font under the family plotters uses by default.
fn register_font() -> Result<()> {
    plotters::style::register_font(
        "sans-serif",
        plotters::style::FontStyle::Normal,
        epaint_default_fonts::UBUNTU_LIGHT,
    )
    .map_err(|_| anyhow!("cannot load the embedded font"))
}

/// Curves of CR against `t_L x 1000` and against max position error (cm), per clip.
fn curves(t: &RatioTable) -> (Vec<Curve>, Vec<Curve>) {
    let (mut by_tl, mut by_err) = (Vec::new(), Vec::new());
    let mut k = 0;
    for c in &t.clips {
        let color = COLORS[k % COLORS.len()];
        let mut used = false;
        if let Some(r) = &c.results {
            let cr = |b: usize| r.raw_bytes as f64 / b.max(1) as f64;
            by_tl.push(Curve {
                name: format!("{} ours", c.entry.name),
                points: r
                    .sweep
                    .iter()
                    .map(|x| (x.setup.t_l * 1e3, cr(x.payload_bytes)))
                    .collect(),
                paper: false,
                color,
            });
            by_err.push(Curve {
                name: format!("{} ours", c.entry.name),
                points: r
                    .sweep
                    .iter()
                    .map(|x| (x.errors.max_pos_cm, cr(x.payload_bytes)))
                    .collect(),
                paper: false,
                color,
            });
            used = true;
        }
        if let Some(p) = &c.entry.paper_sweep {
            by_tl.push(Curve {
                name: format!("{} paper", c.entry.name),
                points: t
                    .manifest
                    .t_l_sweep
                    .iter()
                    .zip(p)
                    .map(|(t, y)| (t * 1e3, *y))
                    .collect(),
                paper: true,
                color,
            });
            used = true;
        }
        if used {
            k += 1;
        }
    }
    (by_tl, by_err)
}

/// Writes the plots into `dir`; returns `(title, file name)` pairs.
pub fn write(t: &RatioTable, dir: &Path) -> Result<Vec<(String, String)>> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let (by_tl, by_err) = curves(t);
    let mut out = Vec::new();
    let x_tl = "t_L x 1000";
    let x_err = "max joint position error (cm)";
    register_font()?;
    let name = "cr_vs_tl.svg";
    figure!(dir, "cr_vs_tl", SIZE, |root| {
        draw(&root, "CR against t_L (dashed: the paper)", x_tl, &by_tl)?;
    });
    out.push(("CR against t_L, all clips".to_string(), name.to_string()));
    let name = "cr_vs_max_pos_error.svg";
    figure!(dir, "cr_vs_max_pos_error", SIZE, |root| {
        draw(&root, "CR against max position error", x_err, &by_err)?;
    });
    out.push((
        "CR against max joint position error, all clips".to_string(),
        name.to_string(),
    ));
    for c in &t.clips {
        if c.results.is_none() {
            continue;
        }
        let clip = &c.entry.name;
        let pick = |v: &[Curve]| -> Vec<Curve> {
            v.iter()
                .filter(|x| x.name.split(' ').next() == Some(clip.as_str()))
                .map(|x| Curve {
                    name: x.name.clone(),
                    points: x.points.clone(),
                    paper: x.paper,
                    color: x.color,
                })
                .collect()
        };
        let (a, b) = (pick(&by_tl), pick(&by_err));
        let name = format!("rd_{clip}.svg");
        figure!(dir, format!("rd_{clip}"), (SIZE.0 * 2, SIZE.1), |root| {
            let halves = root.split_evenly((1, 2));
            if let [l, r] = halves.as_slice() {
                draw(l, &format!("{clip}: CR against t_L"), x_tl, &a)?;
                draw(
                    r,
                    &format!("{clip}: CR against max position error"),
                    x_err,
                    &b,
                )?;
            }
        });
        out.push((format!("{clip}: rate-distortion"), name));
    }
    Ok(out)
}
