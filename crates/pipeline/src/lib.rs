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
//! * [`coach`]: where a trainee pauses, changes tempo or moves differently from a master;
//! * [`recognize`]: a library ranked against a query (what was skipped is reported);
//! * [`error`]: the typed [`Error`].
//!
//! Runnable programs on the repository's bundled data, from its root:
//! `cargo run --release -p viewsync-pipeline --example align` (and `sync`, `coach`,
//! `recognize`): two real cameras aligned, four put on one timeline, a trainee compared with a
//! master, actions recognised against a library.
//!
//! ```
//! use viewsync_pipeline::{Aligner, AlignOptions};
//! use viewsync_types::Track;
//! let xy: Vec<[f64; 2]> = (0..30).map(|i| [i as f64, ((i * i) % 17) as f64]).collect();
//! let a = Track::new((0..30).collect(), vec!["hand".into()], xy.clone(), None).unwrap();
//! let b = Track::new((100..130).collect(), vec!["hand".into()], xy, None).unwrap();
//! let out = Aligner::new("euclidean".parse::<AlignOptions>().unwrap()).align(&a, &b, None).unwrap();
//! assert_eq!(out.rows[0].frame_b, 100);
//! assert!(out.summary().starts_with("method=euclidean "));
//! ```
#![deny(missing_docs)]
// Index loops over several parallel arrays read better than zipped iterators in numeric code.
#![allow(clippy::needless_range_loop)]

pub mod align;
pub mod coach;
pub mod error;
pub mod options;
pub mod people;
pub mod prepare;
pub mod recognize;
pub mod sync;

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
pub use viewsync_types::{Anchors, Mapping, PathRow, Track};
