//! The rank-constraint cost of eq. 5 and its path-accumulated form, eq. 6.
//!
//! For eight anchors `(x'_k, y'_k) ↔ (x_k, y_k)` and a candidate pair `a = (u'_i, v'_i)` (frame
//! `i` of A), `b = (u_j, v_j)` (frame `j` of B), the observation matrix `M_O` stacks the rows
//! `r = [x'x, x'y, x', y'x, y'y, y', x, y, 1]` of all nine correspondences. If they are views of
//! one rigid scene there is a fundamental matrix `f` with `M_O f = 0`, so `rank(M_O) ≤ 8` and
//!
//! ```text
//! dist(i, j) = σ₉(M_O) = √λ_min(M_Oᵀ M_O)
//! ```
//!
//! vanishes. With several points per frame `M_O` has one row per point present in both frames.
//! Eq. 6 stacks, above `M_O`, the rows `M_P` of every pair already matched on the warping path:
//! `dist(i, j | path) = σ_min([M_P; M_O])`.
//!
//! The fast kernel works on the moment matrix: the anchor part `A = Σ_k r_k r_kᵀ` is fixed, so a
//! cell costs one rank-k update and one 9×9 symmetric eigenvalue solve. The plain reference
//! ([`rank_cost_reference`]) stacks the rows and takes singular values; tests compare the two.
//!
//! ```
//! use viewsync_core::{rank::RankCost, seq::Sequence, cost::LocalCost};
//! // Eight anchors and two frames where frame 0 of A truly matches frame 0 of B.
//! let anchors_a: Vec<[f64; 2]> = (0..8).map(|k| { let t = k as f64; [t.sin() * 100.0 + 300.0, (t * 1.7).cos() * 80.0 + 200.0] }).collect();
//! // View B is view A through an affine map composed with a non-planar shift (a toy epipolar pair).
//! let to_b = |p: [f64; 2]| [0.9 * p[0] + 0.1 * p[1] + 20.0, p[1]];
//! let anchors_b: Vec<[f64; 2]> = anchors_a.iter().map(|&p| to_b(p)).collect();
//! let a = Sequence::single_point(&[[310.0, 190.0]]);
//! let b = Sequence::single_point(&[to_b([310.0, 190.0])]);
//! let cost = RankCost::new(&a, &b, &anchors_a, &anchors_b).unwrap();
//! assert!(cost.cost(0, 0) < 1e-6);
//! ```
use crate::cost::{check_sequences, LocalCost, PathCost};
use crate::geometry::{add_outer, epipolar_row, moment_matrix, Matrix9};
use crate::seq::Sequence;
use crate::simd::Lanes;
use crate::CoreError;
use nalgebra::DMatrix;

/// `σ_min` of a matrix given its moment matrix `MᵀM`: `√λ_min`, clamped at 0 against rounding.
#[inline]
pub fn sigma_min(m: &Matrix9) -> f64 {
    m.symmetric_eigenvalues().min().max(0.0).sqrt()
}

/// Adds the rows of every point present in frame `i` of A and frame `j` of B, weighted by the
/// product of the points' weights.
#[inline]
pub fn add_frame_rows(m: &mut Matrix9, a: &Sequence, b: &Sequence, i: usize, j: usize) {
    Sequence::for_each_shared(a, b, i, j, |p, q, w| add_outer(m, &epipolar_row(p, q), w));
}

/// Plain reference: stack the rows (anchors, then each `(a, b, weight)` row scaled by √weight)
/// and return the smallest singular value of the stacked matrix (0 rows beyond 9 are padded).
pub fn rank_cost_reference(anchors: &[([f64; 2], [f64; 2])], rows: &[([f64; 2], [f64; 2], f64)]) -> f64 {
    let n = (anchors.len() + rows.len()).max(9);
    let mut m = DMatrix::<f64>::zeros(n, 9);
    let all = anchors.iter().map(|&(a, b)| (a, b, 1.0)).chain(rows.iter().copied());
    for (r, (a, b, w)) in all.enumerate() {
        let row = epipolar_row(a, b);
        for c in 0..9 {
            m[(r, c)] = row[c] * w.sqrt();
        }
    }
    m.singular_values().min()
}

/// The moment matrix of the rows of the matched pairs on `path`.
pub fn path_moments(a: &Sequence, b: &Sequence, path: &[(usize, usize)]) -> Matrix9 {
    let mut m = Matrix9::zeros();
    for &(i, j) in path {
        add_frame_rows(&mut m, a, b, i, j);
    }
    m
}

/// A two-view problem in normalised coordinates.
#[derive(Debug, Clone)]
pub struct NormalizedProblem {
    /// Sequence A, normalised.
    pub a: Sequence,
    /// Sequence B, normalised.
    pub b: Sequence,
    /// Anchors in view A, normalised.
    pub anchors_a: Vec<[f64; 2]>,
    /// Anchors in view B, normalised.
    pub anchors_b: Vec<[f64; 2]>,
    /// The transform applied to view A.
    pub norm_a: crate::geometry::Normalizer,
    /// The transform applied to view B.
    pub norm_b: crate::geometry::Normalizer,
}

/// Hartley-normalises each view (track points and anchors together: zero mean, mean distance √2)
/// or, with `enabled = false`, keeps pixel coordinates (the paper, literally).
pub fn normalize_problem(
    a: &Sequence,
    b: &Sequence,
    anchors_a: &[[f64; 2]],
    anchors_b: &[[f64; 2]],
    enabled: bool,
) -> NormalizedProblem {
    use crate::geometry::Normalizer;
    let (norm_a, norm_b) = if enabled {
        (
            Normalizer::hartley(a.coords().iter().chain(anchors_a)),
            Normalizer::hartley(b.coords().iter().chain(anchors_b)),
        )
    } else {
        (Normalizer::identity(), Normalizer::identity())
    };
    NormalizedProblem {
        a: a.map_coords(|p| norm_a.apply(p)),
        b: b.map_coords(|p| norm_b.apply(p)),
        anchors_a: anchors_a.iter().map(|&p| norm_a.apply(p)).collect(),
        anchors_b: anchors_b.iter().map(|&p| norm_b.apply(p)).collect(),
        norm_a,
        norm_b,
    }
}

mod eq5;
pub use eq5::*;
mod eq6;
pub use eq6::*;
mod affine;
pub use affine::*;
mod secular;
pub use secular::*;
