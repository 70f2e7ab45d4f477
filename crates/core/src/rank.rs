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
    let (pa, pb) = (a.frame(i), b.frame(j));
    let (wa, wb) = (a.frame_weights(i), b.frame_weights(j));
    for k in 0..pa.len() {
        let (p, q) = (pa[k], pb[k]);
        if p[0].is_finite() && p[1].is_finite() && q[0].is_finite() && q[1].is_finite() {
            add_outer(m, &epipolar_row(p, q), wa[k] * wb[k]);
        }
    }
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

/// Eq. 5: `dist(i, j) = σ₉([anchor rows; rows of frame i ↔ frame j])`, path-independent.
///
/// Coordinates are used as given: normalise them first (see [`normalize_problem`]).
#[derive(Debug, Clone)]
pub struct RankCost<'a> {
    a: &'a Sequence,
    b: &'a Sequence,
    anchors: Matrix9,
}

impl<'a> RankCost<'a> {
    /// The cost with anchors `anchors_a[k] ↔ anchors_b[k]` (may be empty for many-point frames).
    pub fn new(
        a: &'a Sequence,
        b: &'a Sequence,
        anchors_a: &[[f64; 2]],
        anchors_b: &[[f64; 2]],
    ) -> Result<Self, CoreError> {
        check_sequences(a, b)?;
        Ok(Self {
            a,
            b,
            anchors: anchor_moments(anchors_a, anchors_b),
        })
    }
}

fn anchor_moments(anchors_a: &[[f64; 2]], anchors_b: &[[f64; 2]]) -> Matrix9 {
    let pairs: Vec<_> = anchors_a.iter().copied().zip(anchors_b.iter().copied()).collect();
    moment_matrix(&pairs)
}

impl LocalCost for RankCost<'_> {
    fn shape(&self) -> (usize, usize) {
        (self.a.len(), self.b.len())
    }
    fn cost(&self, i: usize, j: usize) -> f64 {
        let mut m = self.anchors;
        add_frame_rows(&mut m, self.a, self.b, i, j);
        sigma_min(&m)
    }
}

/// Eq. 6: `dist(i, j | path) = σ_min([M_P; M_O])`, where `M_P` holds the rows of the pairs
/// already matched on the path. The state is the moment matrix `M_Pᵀ M_P`.
#[derive(Debug, Clone)]
pub struct AccumulatedRankCost<'a> {
    a: &'a Sequence,
    b: &'a Sequence,
    anchors: Matrix9,
    seed: Matrix9,
}

impl<'a> AccumulatedRankCost<'a> {
    /// The cost with fixed anchors; the path starts empty.
    pub fn new(
        a: &'a Sequence,
        b: &'a Sequence,
        anchors_a: &[[f64; 2]],
        anchors_b: &[[f64; 2]],
    ) -> Result<Self, CoreError> {
        check_sequences(a, b)?;
        Ok(Self {
            a,
            b,
            anchors: anchor_moments(anchors_a, anchors_b),
            seed: Matrix9::zeros(),
        })
    }

    /// Seeds `M_P` with extra rows, as the pyramid of sec. 2.3 does with the matches of the
    /// coarser level (step 3).
    pub fn with_seed(mut self, seed: Matrix9) -> Self {
        self.seed = seed;
        self
    }
}

impl PathCost for AccumulatedRankCost<'_> {
    type State = Matrix9;
    fn shape(&self) -> (usize, usize) {
        (self.a.len(), self.b.len())
    }
    fn initial(&self) -> Matrix9 {
        self.seed
    }
    fn cost(&self, state: &Matrix9, i: usize, j: usize) -> f64 {
        let mut m = self.anchors + state;
        add_frame_rows(&mut m, self.a, self.b, i, j);
        sigma_min(&m)
    }
    fn extend(&self, state: &Matrix9, i: usize, j: usize) -> Matrix9 {
        let mut m = *state;
        add_frame_rows(&mut m, self.a, self.b, i, j);
        m
    }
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

/// 5×5 moment matrices of the affine observation rows.
pub type Matrix5 = nalgebra::SMatrix<f64, 5, 5>;

/// The affine observation row `[x', y', x, y, 1]` of `a ↔ b` (affine cameras: the constraint is
/// linear in the coordinates).
#[inline]
pub fn affine_row(a: [f64; 2], b: [f64; 2]) -> [f64; 5] {
    [a[0], a[1], b[0], b[1], 1.0]
}

/// The rank cost for affine cameras (`--camera affine`): `σ₅` of the stacked affine rows of the
/// anchors (≥ 4) and the candidate frame pair. Zero when the pair is consistent with the affine
/// epipolar geometry of the anchors.
#[derive(Debug, Clone)]
pub struct AffineRankCost<'a> {
    a: &'a Sequence,
    b: &'a Sequence,
    anchors: Matrix5,
}

fn add_outer5(m: &mut Matrix5, r: &[f64; 5], w: f64) {
    for c in 0..5 {
        for q in 0..5 {
            m[(q, c)] += w * r[c] * r[q];
        }
    }
}

impl<'a> AffineRankCost<'a> {
    /// The cost with anchors `anchors_a[k] ↔ anchors_b[k]`.
    pub fn new(
        a: &'a Sequence,
        b: &'a Sequence,
        anchors_a: &[[f64; 2]],
        anchors_b: &[[f64; 2]],
    ) -> Result<Self, CoreError> {
        check_sequences(a, b)?;
        let mut m = Matrix5::zeros();
        for (&p, &q) in anchors_a.iter().zip(anchors_b) {
            add_outer5(&mut m, &affine_row(p, q), 1.0);
        }
        Ok(Self { a, b, anchors: m })
    }
}

impl LocalCost for AffineRankCost<'_> {
    fn shape(&self) -> (usize, usize) {
        (self.a.len(), self.b.len())
    }
    fn cost(&self, i: usize, j: usize) -> f64 {
        let mut m = self.anchors;
        let (pa, pb) = (self.a.frame(i), self.b.frame(j));
        let (wa, wb) = (self.a.frame_weights(i), self.b.frame_weights(j));
        for k in 0..pa.len() {
            let (p, q) = (pa[k], pb[k]);
            if p[0].is_finite() && p[1].is_finite() && q[0].is_finite() && q[1].is_finite() {
                add_outer5(&mut m, &affine_row(p, q), wa[k] * wb[k]);
            }
        }
        m.symmetric_eigenvalues().min().max(0.0).sqrt()
    }
}

/// Plain reference of [`AffineRankCost`]: stacked rows, smallest singular value.
pub fn affine_rank_cost_reference(rows: &[([f64; 2], [f64; 2], f64)]) -> f64 {
    let n = rows.len().max(5);
    let mut m = DMatrix::<f64>::zeros(n, 5);
    for (r, &(a, b, w)) in rows.iter().enumerate() {
        let row = affine_row(a, b);
        for c in 0..5 {
            m[(r, c)] = row[c] * w.sqrt();
        }
    }
    m.singular_values().min()
}
