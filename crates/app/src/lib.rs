//! # viewsync-app
//!
//! The applications built on the numeric core and the formats:
//!
//! * [`align`]: the alignment pipeline behind `viewsync align` (pairing points by name,
//!   normalisation, the methods `rank`, `euclidean`, `fmatrix`, `linear`, the pyramid);
//! * [`synth`]: two-view cases with known truth (`viewsync synth`);
//! * [`score`]: accuracy of a path against ground truth (`viewsync score`);
//! * [`eval`]: methods × noise × seeds tables (`viewsync eval`);
//! * [`plot`]: cost-matrix heat maps and error histograms;
//! * [`tracker`]: mean-shift point tracking in video frames (`viewsync track`);
//! * [`scene`]: test videos with known truth (`viewsync synth --video`);
//! * [`render`]: synchronized mosaics and key-frame strips (`viewsync render`);
//! * [`video_eval`]: the video pipeline measured end to end (`viewsync track --evaluate`).
//!
//! ```no_run
//! use viewsync_app::align::{align, AlignOptions};
//! use viewsync_io::{anchors::load_anchors, track::{load_track, TrackOptions}};
//! let a = load_track("A.csv".as_ref(), &TrackOptions::default()).unwrap().track;
//! let b = load_track("B.csv".as_ref(), &TrackOptions::default()).unwrap().track;
//! let anchors = load_anchors("anchors.csv".as_ref()).unwrap();
//! let out = align(&a, &b, Some(&anchors), &AlignOptions::default()).unwrap();
//! println!("{}", out.summary());
//! ```
#![deny(missing_docs)]
// Index loops over several parallel arrays read better than zipped iterators in numeric code.
#![allow(clippy::needless_range_loop)]

pub mod align;
pub mod bench;
pub mod coach;
pub mod error;
pub mod eval;
pub mod plot;
pub mod recognize;
pub mod render;
pub mod scene;
pub mod score;
pub mod sync;
pub mod synth;
pub mod tracker;
pub mod video_eval;

pub use error::AppError;
