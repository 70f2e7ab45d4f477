//! # viewsync-vision
//!
//! From pixels to tracks and back to pixels:
//!
//! * [`tracker`]: point trackers behind the [`tracker::Tracker`] trait — kernel mean shift
//!   ([`tracker::MeanShift`]), several named targets at once ([`tracker::MultiTracker`]),
//!   whole videos tracked both ways from a start frame ([`tracker::track_video`]);
//! * [`pose`]: body keypoints from real video (MediaPipe Pose run as a helper program), one
//!   person chosen and followed through the clip;
//! * [`render`]: synchronized mosaics and key-frame strips of several videos, the point colours;
//! * [`error`]: the typed [`VisionError`].
//!
//! Videos are read and written by `viewsync-io` (ffmpeg over pipes, or PNG/JPEG frame folders).
//!
//! ```
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! use image::{Rgb, RgbImage};
//! use viewsync_vision::tracker::{MeanShift, Tracker, TrackerOptions};
//! let frame = |x: f64| RgbImage::from_fn(80, 60, |u, v| {
//!     if (u as f64 - x).hypot(v as f64 - 30.0) < 6.0 { Rgb([240, 16, 16]) } else { Rgb([120, 120, 120]) }
//! });
//! let mut t = MeanShift::new(&frame(30.0), [30.0, 30.0], &TrackerOptions::default())?;
//! let seen = Tracker::track(&mut t, &frame(33.0)).position.ok_or("lost")?;
//! assert!((seen[0] - 33.0).abs() < 1.0);
//! # Ok(())
//! # }
//! ```
#![deny(missing_docs)]
// Index loops over several parallel arrays read better than zipped iterators in numeric code.
#![allow(clippy::needless_range_loop)]

pub mod error;
pub mod pose;
pub mod render;
pub mod tracker;

pub use error::VisionError;
