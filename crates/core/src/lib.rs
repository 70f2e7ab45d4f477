//! # viewsync-core
//!
//! The pure numeric core of viewsync: no I/O, no system libraries, and no panics on user data.
//!
//! It implements the view-invariant alignment of Rao, Gritai, Shah & Syeda-Mahmood
//! (*View-invariant Alignment and Matching of Video Sequences*, ICCV 2003):
//!
//! * [`geometry`]: Hartley normalisation, the normalised eight-point fundamental matrix,
//!   the Sampson distance and homographies.
//! * [`rank`]: the rank-constraint cost. For anchors `(x'_k, y'_k) ↔ (x_k, y_k)` and a candidate
//!   pair `(u'_i, v'_i) ↔ (u_j, v_j)` the observation matrix `M_O` (eq. 5) has one row
//!   `[x'x, x'y, x', y'x, y'y, y', x, y, 1]` per correspondence; two views of one rigid scene
//!   make `M_O f = 0` solvable (`f` = the fundamental matrix), so the cost
//!   `dist(i, j) = σ₉(M_O)` is ~0 exactly for true correspondences. The path-accumulated form
//!   (eq. 6) stacks the rows of every pair matched so far on the warping path.
//! * [`cost`]: the [`cost::LocalCost`] and [`cost::PathCost`] traits DTW is generic over, and
//!   the Euclidean and Sampson baselines.
//! * [`dtw`]: dynamic time warping over a [`dtw::Window`] (full, Sakoe–Chiba band, or the
//!   neighbourhood of a coarser path) for path-independent and path-dependent costs, each with a
//!   plain reference implementation beside it.
//! * [`pyramid`]: spline subsampling and the coarse-to-fine refinement of sec. 2.3.
//! * [`linear`]: the exhaustive linear warp `C(i) = a·i + b` baseline.
//! * [`warp`]: smooth warps by dynamic programming under a second-order (tempo-change) prior.
//! * [`epipolar`]: the default method whole, beyond the paper — cleaning (`clean`), the
//!   geometry search (`search`), the path/F alternation (`refine`), the smooth warp
//!   (`warp_refine`), sub-frame timing (`subframe`), and the entry point
//!   [`epipolar::align_epipolar`].
//! * [`seq`]: the sequences every cost reads (points per frame, confidences as weights).
//! * [`small`]: small fixed-size linear algebra the kernels share.
//! * [`optim`]: the derivative-free minimisers the methods share (golden section, a grid then
//!   golden section, Nelder–Mead).
//! * [`stats`]: order statistics (median, upper median, quantile) with one policy for `NaN` and
//!   empty input.
//! * [`units`]: each view's units taken out (working pixels), so the default method's pixel
//!   scales hold for coordinates in any units.
//! * [`par`]: explicit parallelism ([`par::Par`]); [`progress`]: reports and cancellation.
//! * [`error`]: the typed [`CoreError`].
//!
//! ```
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! use viewsync_core::{cost::Euclidean, dtw::{dtw, DtwOptions}, seq::Sequence};
//! let a = Sequence::single_point(&[[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]]);
//! let b = Sequence::single_point(&[[0.0, 0.0], [1.0, 0.0], [1.0, 0.0], [2.0, 0.0]]);
//! let cost = Euclidean::new(&a, &b)?;
//! let al = dtw(&cost, &DtwOptions::full(3, 4))?;
//! assert_eq!(al.path.first(), Some(&(0, 0)));
//! assert_eq!(al.path.last(), Some(&(2, 3)));
//! assert!(al.total < 1e-12);
//! # Ok(())
//! # }
//! ```
#![deny(missing_docs)]
// Index loops over several parallel arrays read better than zipped iterators in numeric code.
#![allow(clippy::needless_range_loop)]

pub mod cost;
pub mod dtw;
pub mod epipolar;
pub mod error;
pub mod geometry;
pub mod linear;
pub mod optim;
pub mod par;
pub mod progress;
pub mod pyramid;
pub mod rank;
pub mod seq;
mod simd;
pub mod small;
pub mod stats;
pub mod units;
pub mod warp;

pub use error::CoreError;
