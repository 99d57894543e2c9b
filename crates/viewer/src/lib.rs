//! See it and test it on people: an offline HTML viewer that plays two
//! clips side by side with per-joint error colours and an error plot, static
//! SVG error figures, and the paper's 2AFC staircase study (a page that runs
//! it, and the analysis of its results with a JND model).
//!
//! Pages are single HTML files with everything inline (no network): joint
//! positions are quantized to 16 bits per coordinate in the clip's bounding
//! box, frame-delta coded, deflated and base64-encoded, and inflated by the
//! browser's `DecompressionStream`.
//!
//! ```
//! use mocap_viewer::{jnd, staircase::{Config, Staircase}};
//!
//! # fn main() -> Result<(), mocap_viewer::Error> {
//! let mut s = Staircase::new(Config::paper())?;
//! assert_eq!(s.config().t_l(s.level()), 0.024);
//! s.record(true)?;
//! s.record(true)?; // two correct in a row: one step down
//! assert!((s.config().t_l(s.level()) - 0.022).abs() < 1e-12);
//!
//! let share = jnd::Model::paper().share_noticing(0.012);
//! assert!(share > 0.3 && share < 0.7);
//! # Ok(())
//! # }
//! ```

pub mod codec;
pub mod compare;
pub mod error;
pub mod fit;
pub mod html;
pub mod jnd;
pub mod plot;
pub mod scene;
pub mod staircase;
pub mod study;
pub mod viewer;

pub use compare::{compare, compare_with_seams, Comparison};
pub use error::{Error, Result};
pub use plot::{plot_errors, plot_errors_with, PlotOptions};
pub use viewer::{view_page, Layout, ViewOptions};

/// Bounds applied to inputs before allocating.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Limits {
    /// Largest frame count of a clip.
    pub max_frames: usize,
    /// Largest point count of a figure.
    pub max_points: usize,
    /// Largest clip count of a study.
    pub max_clips: usize,
    /// Largest results file.
    pub max_results_bytes: u64,
}

impl Default for Limits {
    fn default() -> Self {
        Limits {
            max_frames: 2_000_000,
            max_points: 4096,
            max_clips: 64,
            max_results_bytes: 16 << 20,
        }
    }
}
