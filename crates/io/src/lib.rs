//! # viewsync-io
//!
//! The interchange formats of `FORMATS.md`, read strictly and written atomically:
//!
//! * track CSV, long form `frame,point,x,y[,confidence]` or short form `frame,x,y`;
//! * anchors CSV `xa,ya,xb,yb`;
//! * alignment CSV `frame_a,frame_b,cost`;
//! * ground-truth CSV `frame_a,frame_b_true` and sub-frame mapping CSV `frame_a,frame_b`;
//! * 3-D motion CSV `frame,point,X,Y,Z` ([`motion`]);
//! * pose-estimator outputs: OpenPose folders, COCO JSON, DeepLabCut CSV ([`pose`]);
//! * videos through ffmpeg pipes, and folders of PNG/JPEG frames ([`video`], feature `video`).
//!
//! Modules: [`anchors`], [`atomic`] (temporary-and-rename writes), [`error`], [`library`], [`motion`],
//! [`path`], [`pose`], [`sync`], [`track`], [`video`]. The values themselves live in `viewsync-types`;
//! this crate only parses and writes them.
//!
//! Every error names the file and, where there is one, the line. Outputs go to a temporary file
//! beside the target and are renamed into place, so a failure never leaves half a file.
//!
//! ```
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! let csv = "frame,point,x,y\n0,hand,1,2\n1,hand,3,4\n";
//! let t = viewsync_io::track::parse_track(csv.as_bytes(), "t.csv", &Default::default())?;
//! assert_eq!(t.track.frames, vec![0, 1]);
//! assert_eq!(t.track.points, vec!["hand".to_string()]);
//! # Ok(())
//! # }
//! ```
#![deny(missing_docs)]
// Index loops over several parallel arrays read better than zipped iterators in numeric code.
#![allow(clippy::needless_range_loop)]

pub mod anchors;
pub mod atomic;
pub mod error;
pub mod library;
pub mod motion;
pub mod path;
pub mod pose;
pub mod sync;
pub mod track;
#[cfg(feature = "video")]
pub mod video;

pub use error::IoError;
