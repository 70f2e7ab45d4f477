//! # viewsync-report
//!
//! Pictures and reports, and the only crate that draws with plotters (text uses a bundled
//! DejaVu Sans font, so no system font library is linked):
//!
//! * [`plot`]: the cost matrix with the warping path (and the truth), the error histogram of
//!   the paper's Fig. 2, the confusion matrix of recognition, PNG or SVG, written atomically;
//! * [`coach`]: the coach's self-contained HTML report;
//! * [`player`]: the synchronized player, `OUT/player.html`;
//! * [`text`]: labels drawn on images (mosaics, strips);
//! * [`error`]: the typed [`ReportError`].
//!
//! ```no_run
//! viewsync_report::plot::histogram("errors.png".as_ref(), "alignment errors", &[0.0, 0.5, 1.5]).unwrap();
//! ```
#![deny(missing_docs)]
// Index loops over several parallel arrays read better than zipped iterators in numeric code.
#![allow(clippy::needless_range_loop)]

pub mod coach;
pub mod error;
pub mod player;
pub mod plot;
pub mod text;

pub use error::ReportError;
