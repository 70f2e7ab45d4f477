//! # viewsync-types
//!
//! The values every viewsync crate passes around, with checked constructors and nothing else:
//! no I/O, no numerics beyond what a constructor checks.
//!
//! * [`track`]: [`Track`], 2-D points over frames (`NaN` = missing), with confidences;
//! * [`anchors`]: [`Anchors`], static correspondences between two views (the one shape);
//! * [`path`]: [`PathRow`] (a warping path's step) and [`Mapping`] (A's frames → B's times);
//! * [`motion`]: [`Motion`], 3-D points over frames (motion capture, for generated cases);
//! * [`error`]: [`TypesError`], what a constructor refused;
//! * [`name`]: the names of choices ([`UnknownName`], what a `FromStr` of a choice refuses).
//!
//! ```
//! use viewsync_types::{Mapping, PathRow};
//! let rows = [PathRow { frame_a: 0, frame_b: 0, cost: 0.0 }, PathRow { frame_a: 0, frame_b: 1, cost: 0.0 }];
//! assert_eq!(Mapping::from_rows(&rows).frame_b, vec![0.5]);
//! ```
#![deny(missing_docs)]

pub mod anchors;
pub mod error;
pub mod motion;
pub mod name;
pub mod path;
pub mod track;

pub use anchors::Anchors;
pub use error::TypesError;
pub use motion::Motion;
pub use name::UnknownName;
pub use path::{Mapping, PathRow};
pub use track::{TimeBase, Track};
