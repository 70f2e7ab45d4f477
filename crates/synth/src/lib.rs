//! # viewsync-synth
//!
//! Cases with known truth, for tests and the laboratory (never a dependency of the product's
//! pipelines):
//!
//! * [`case`]: a 3-D motion (the paper's curve or a motion-capture clip) seen by two random
//!   cameras, B time-warped, with noise, glitches, excerpts, pauses and deviations; the truth is
//!   B's time of every frame of A;
//! * [`scene`]: test videos of a case (a textured scene, one coloured marker per point);
//! * [`error`]: the typed [`SynthError`].
//!
//! ```
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! use viewsync_synth::{synthesize, Source, SynthOptions, CURVE_FRAMES};
//! let case = synthesize(&SynthOptions::new(Source::Curve { frames: CURVE_FRAMES }, 1, 0.5))?;
//! assert_eq!(case.a.len(), CURVE_FRAMES);
//! assert_eq!(case.anchors.len(), 8);
//! # Ok(())
//! # }
//! ```
#![deny(missing_docs)]
// Index loops over several parallel arrays read better than zipped iterators in numeric code.
#![allow(clippy::needless_range_loop)]

pub mod case;
pub mod error;
pub mod long;
pub mod scene;

pub use case::*;
pub use error::SynthError;
