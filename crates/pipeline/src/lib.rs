//! # viewsync-pipeline
//!
//! The pipelines of viewsync on in-memory tracks, for every front end (the command line, the
//! Python package, a service): no files, no plots, no video, no global state. Parallelism is
//! explicit ([`Par`]), long calls report to a [`Progress`] that can cancel, and errors are
//! typed ([`Error`], `#[non_exhaustive]`) in the library's words, never a command-line flag.
//!
//! Modules:
//! * [`options`]: [`AlignOptions`] and [`Method`] (each method with its own parameters), and
//!   the label grammar (`"rank+eq6+pyr3seed"`) every front end shares;
//! * [`prepare`]: points paired by name, a moving camera stabilised, views normalised;
//! * [`mod@align`]: [`Aligner`] (builder, threads, progress) and [`fn@align`], the result
//!   [`AlignOutput`] with its path, sub-frame mapping, geometry and one-line summary;
//! * [`sync`]: N recordings onto one timeline, with the consistency of every triple;
//! * [`timing`]: tracks with frame times (variable rates, dropped frames) aligned in time;
//! * [`export`]: every camera on one constant frame grid over their common span;
//! * [`coach`]: where a trainee pauses, changes tempo or moves differently from a master;
//! * [`recognize`]: a library ranked against a query (what was skipped is reported);
//! * [`error`]: the typed [`Error`].
//!
//! Runnable programs on the repository's bundled data, from its root:
//! `cargo run --release -p viewsync-pipeline --example align` (and `sync`, `coach`,
//! `recognize`): two real cameras aligned, four put on one timeline, a trainee compared with a
//! master, actions recognised against a library.
//!
//! The default method on three cameras of one take, put on one timeline (B starts 4 frames
//! after A, C 7 frames before it; no anchors: several points per frame suffice):
//!
//! ```
//! use std::collections::HashMap;
//! use viewsync_pipeline::{sync::sync, AlignOptions, Aligner, Silent, Track};
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! // Six points of a moving body, seen from a camera turned by `tilt`, `shift` frames late.
//! let view = |shift: f64, tilt: f64| -> Result<Track, viewsync_types::TypesError> {
//!     let mut xy = Vec::new();
//!     for f in 0..80 {
//!         let t = (f as f64 + shift) * 0.08;
//!         for p in 0..6 {
//!             let (u, z) = (p as f64, 5.0 + (p as f64 * 0.7).sin());
//!             let (x, y) = ((u * 1.3 + t).sin() * 2.0 + 0.4 * t, (u * 0.9 + 2.0 * t).cos());
//!             let (xr, zr) = (x * tilt.cos() + z * tilt.sin(), -x * tilt.sin() + z * tilt.cos() + 4.0);
//!             xy.push([300.0 * xr / zr + 320.0, 300.0 * y / zr + 240.0]);
//!         }
//!     }
//!     Track::new((0..80).collect(), (0..6).map(|p| format!("p{p}")).collect(), xy, None)
//! };
//! let cams = vec![("A".to_string(), view(0.0, 0.0)?), ("B".into(), view(4.0, 0.5)?), ("C".into(), view(-7.0, -0.4)?)];
//! let r = sync(&cams, 0, &HashMap::new(), &Aligner::new(AlignOptions::default()), &Silent)?;
//! let offsets = r.offsets.as_ref().ok_or("every pair affine")?;
//! // Frame k of B shows A's frame k + 4: B's offset on A's timeline is +4.
//! assert!((offsets.sequences[1].offset - 4.0).abs() < 0.5, "{:?}", offsets.sequences);
//! assert!((offsets.sequences[2].offset + 7.0).abs() < 0.5, "{:?}", offsets.sequences);
//! # Ok(())
//! # }
//! ```
#![deny(missing_docs)]
// Index loops over several parallel arrays read better than zipped iterators in numeric code.
#![allow(clippy::needless_range_loop)]

pub mod align;
pub mod coach;
pub mod error;
pub mod export;
pub mod options;
pub mod people;
pub mod prepare;
pub mod recognize;
pub mod sync;
pub mod timing;

pub use align::{
    align, check_anchors, cost_matrix, AlignOutput, AlignReport, Aligner, AlignerBuilder, Excerpt, FramesUnobserved,
    Geometry, TimeChoice, TimeFit, Verdict, Warning, COPLANAR_CONFIDENCE,
};
pub use error::Error;
pub use options::{AlignOptions, Dtw, Epipolar, LabelError, Linear, Method, Pyramid, Rank, Search, TimeModel, Warp};
pub use viewsync_core::dtw::Alignment;
pub use viewsync_core::geometry::CameraModel;
pub use viewsync_core::par::Par;
pub use viewsync_core::progress::{Cancel, FnProgress, Progress, Silent};
pub use viewsync_types::{Anchors, Mapping, PathRow, TimeBase, Track};
