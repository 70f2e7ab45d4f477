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

/// A path's state for [`WarmRankCost`]: the moment matrix of the anchors and its matched pairs
/// (the anchors added once, not at every evaluation), and the
/// smallest eigenvector of `anchors + M_P` last found (refined in place by each cost evaluation,
/// hence the cell: the next evaluation from the same state starts from the better vector).
#[derive(Debug, Clone)]
pub struct WarmState {
    m: Matrix9,
    v: std::cell::Cell<[f64; 9]>,
    /// The smallest eigenvalue found with `v` (of the matrix the last evaluation solved).
    mu: std::cell::Cell<f64>,
    /// A lower bound on the cost of any cell reached from this state: the smallest
    /// eigenvalue of its own matrix, less its certificate's tolerance (see [`PathCost::floor`]).
    floor: f64,
    /// A lower bound on the second-smallest eigenvalue of every matrix reached from this state:
    /// that of the initial state's matrix (rows only add, and by interlacing adding a row never
    /// lowers an eigenvalue).
    second: f64,
    /// No lift of `second` is tried until the smallest eigenvalue exceeds this.
    retry: f64,
}

/// Eq. 6 with an incremental eigenbasis: the same cost as [`AccumulatedRankCost`], the smallest
/// eigenpair of each cell's moment matrix found by Rayleigh-quotient iteration from the path's
/// previous eigenvector (the matrix changes by a few rank-one terms from cell to cell, so one
/// or two steps converge) instead of a full eigen-decomposition.
///
/// Each result is certified: the residual `r = ‖A v − μ v‖` puts an eigenvalue within `r` of `μ`,
/// and an LDLᵀ factorisation of `A − (μ − δ) I` with positive pivots proves none lies below
/// `μ − δ`; with `r ≤ δ` the smallest eigenvalue is `μ` to within `δ` ([`WARM_RELATIVE_TOL`] of
/// the matrix's scale). Most cells are certified sooner, by the Kato–Temple bound
/// `μ − r²/(λ₂⁻ − μ) ≤ λ₁ ≤ μ` (`λ₂⁻` a lower bound on the second-smallest eigenvalue, above
/// `μ`): its error is second order in the residual, so one Rayleigh step is usually enough.
/// Otherwise, cells need no factorisation for the second half when
/// `μ + r + δ < λ₂⁻`, a lower bound on the second-smallest eigenvalue, the eigenvalue within `r`
/// of `μ` can only be the smallest. Rows only add to the path's matrix and, by interlacing,
/// adding `r rᵀ` never lowers an eigenvalue (`λ_k(A) ≤ λ_k(A + r rᵀ)`), so the start's `λ₂`
/// bounds every matrix of every path. Otherwise (the path's eigenvector far from the new one, or close
/// eigenvalues) the exact solve is used.
///
/// Rows only add to a path's moment matrix, so a path's cost never falls: each state carries
/// its own smallest eigenvalue as a floor ([`PathCost::floor`]), and DTW skips the predecessors
/// whose floor already loses (about two thirds of them).
#[derive(Debug, Clone)]
pub struct WarmRankCost<'a> {
    inner: AccumulatedRankCost<'a>,
}

/// Tolerance of [`WarmRankCost`]'s certificate, relative to the matrix's mean diagonal.
pub const WARM_RELATIVE_TOL: f64 = 1e-11;
/// Multiples of the certificate's tolerance taken off a state's eigenvalue for its cost floor:
/// the floor must hold for the later cells' computed costs, each within its own tolerance.
const FLOOR_SLACK: f64 = 4.0;
/// Multiples of the certificate's tolerance taken off the start's second-smallest eigenvalue:
/// the eigensolver computes it to a few rounding errors of the matrix's scale, far inside this.
const SECOND_SLACK: f64 = 4.0;
/// A state's bound on λ₂ is lifted when its smallest eigenvalue passes this fraction of it:
/// the next cells' costs grow a little from there, and must stay clear of the bound.
const SECOND_MARGIN: f64 = 1.5;
/// How far above the smallest eigenvalue a lifted bound on λ₂ is tried, in turn: far enough
/// that it is seldom lifted again (one factorisation per ~2.7× growth of the cost along a
/// path), then nearer, where λ₂ of a path's matrix is more often above it.
const SECOND_REACH: [f64; 2] = [4.0, 2.0];
/// After a failed lift, the growth of the cost before the next try.
const SECOND_RETRY: f64 = 1.25;
/// Rayleigh-quotient steps before falling back to the exact solve.
const WARM_MAX_STEPS: usize = 4;

impl<'a> WarmRankCost<'a> {
    /// The fast kernel for `cost` (same anchors and seed).
    pub fn new(cost: AccumulatedRankCost<'a>) -> Self {
        Self { inner: cost }
    }
}

/// The smallest eigenpair of a symmetric positive semi-definite `a`, from a start vector `v0`;
/// `None` when the certificate fails (see [`WarmRankCost`]).
pub fn warm_smallest_eigen(a: &Matrix9, v0: &[f64; 9]) -> Option<(f64, [f64; 9])> {
    warm_smallest_eigen_bounded(a, v0, f64::NEG_INFINITY)
}

/// [`warm_smallest_eigen`] given `second`, a lower bound on `a`'s second-smallest eigenvalue:
/// a converged `μ` clear of it needs no factorisation to be certified (see [`WarmRankCost`]).
#[inline(always)]
pub fn warm_smallest_eigen_bounded(a: &Matrix9, v0: &[f64; 9], second: f64) -> Option<(f64, [f64; 9])> {
    let scale = (a.trace() / 9.0).abs().max(f64::MIN_POSITIVE);
    let delta = WARM_RELATIVE_TOL * scale;
    let norm = v0.iter().map(|x| x * x).sum::<f64>().sqrt();
    if !(norm > 0.0 && norm.is_finite()) {
        return None;
    }
    let mut v = v0.map(|x| x / norm);
    let matvec = |v: &[f64; 9]| -> [f64; 9] { std::array::from_fn(|r| (0..9).map(|c| a[(r, c)] * v[c]).sum()) };
    let dot = |x: &[f64; 9], y: &[f64; 9]| -> f64 { (0..9).map(|k| x[k] * y[k]).sum() };
    let mut av = matvec(&v);
    let mut mu = dot(&v, &av);
    for _ in 0..WARM_MAX_STEPS {
        let r2 = (0..9).map(|k| (av[k] - mu * v[k]).powi(2)).sum::<f64>();
        // Kato–Temple: for a unit v with μ < α ≤ λ₂, λ₁ ∈ [μ − r²/(α − μ), μ]. With α the
        // bound on λ₂ this proves μ is the smallest eigenvalue to within δ while the residual
        // is still far above δ (the error is second order in r): one Rayleigh step, not two.
        if mu < second && r2 <= delta * (second - mu) {
            return Some((mu, v));
        }
        let r = r2.sqrt();
        if r <= delta {
            // An eigenvalue lies within r of μ; below the second-smallest, it is the smallest.
            if mu + r + delta < second {
                return Some((mu, v));
            }
            // No eigenvalue below μ − δ: A − (μ − δ)I is positive definite.
            return crate::small::ldlt9(a, mu - delta).map(|_| (mu, v));
        }
        // Rayleigh-quotient step y = (A − μI)⁻¹ v (cubic convergence), factorised without
        // pivoting: only the direction of y matters, and the result is certified above.
        let f = crate::small::ldlt9_indefinite(a, mu)?;
        let y = f.solve(&v);
        let ny = y.iter().map(|x| x * x).sum::<f64>().sqrt();
        if !(ny > 0.0 && ny.is_finite()) {
            return None;
        }
        v = y.map(|x| x / ny);
        av = matvec(&v);
        mu = dot(&v, &av);
    }
    None
}

fn exact_smallest(a: &Matrix9) -> (f64, [f64; 9]) {
    let e = a.symmetric_eigen();
    let k = e.eigenvalues.imin();
    let mut v = [0.0; 9];
    for r in 0..9 {
        v[r] = e.eigenvectors[(r, k)];
    }
    (e.eigenvalues[k], v)
}

impl WarmRankCost<'_> {
    #[inline(always)]
    fn smallest(&self, a: &Matrix9, state: &WarmState) -> f64 {
        let (l, v) = warm_smallest_eigen_bounded(a, &state.v.get(), state.second).unwrap_or_else(|| exact_smallest(a));
        state.v.set(v);
        state.mu.set(l);
        l
    }
}

impl PathCost for WarmRankCost<'_> {
    type State = WarmState;
    fn shape(&self) -> (usize, usize) {
        self.inner.shape()
    }
    fn initial(&self) -> WarmState {
        let m = self.inner.initial();
        let full = self.inner.anchors + m;
        let e = full.symmetric_eigen();
        let k = e.eigenvalues.imin();
        let v: [f64; 9] = std::array::from_fn(|r| e.eigenvectors[(r, k)]);
        let mu = e.eigenvalues[k];
        // The second-smallest, less the eigensolver's own error (a few δ of the scale).
        let mut sorted: Vec<f64> = e.eigenvalues.iter().copied().collect();
        sorted.sort_by(f64::total_cmp);
        let scale = (full.trace() / 9.0).abs();
        let second = sorted[1] - SECOND_SLACK * WARM_RELATIVE_TOL * scale;
        WarmState {
            v: std::cell::Cell::new(v),
            mu: std::cell::Cell::new(mu),
            floor: 0.0,
            second: if second.is_finite() { second } else { f64::NEG_INFINITY },
            retry: 0.0,
            m: full,
        }
    }
    fn cost(&self, state: &WarmState, i: usize, j: usize) -> f64 {
        warm_cost(self, state, i, j)
    }
    fn extend(&self, state: &WarmState, i: usize, j: usize) -> WarmState {
        let m = self.inner.extend(&state.m, i, j);
        // `state` comes from the evaluation of (i, j) itself, so `mu` is the smallest eigenvalue
        // of m (anchors included), certified to δ; rows only add to m from here on.
        let scale = (m.trace() / 9.0).abs();
        let floor = (state.mu.get() - FLOOR_SLACK * WARM_RELATIVE_TOL * scale)
            .max(0.0)
            .sqrt()
            * (1.0 - 1e-9);
        // Keep the bound on λ₂ ahead of the growing cost: when μ nears it, try to lift it to
        // SECOND_REACH·μ. For any v and c ≥ 0, λ₁(A + c v vᵀ) ≤ λ₂(A) (interlacing), so a
        // positive-definite A + c v vᵀ − σI (v the eigenvector just found, c lifting its
        // direction above σ) proves λ₂(A) > σ, by the stable positive-definite factorisation.
        let mu = state.mu.get();
        let (mut second, mut retry) = (state.second, state.retry);
        if SECOND_MARGIN * mu > second && mu > retry {
            let base = m;
            let v = state.v.get();
            let holds = |sigma: f64| {
                let mut lifted = base;
                crate::geometry::add_outer(&mut lifted, &v, 2.0 * sigma);
                crate::small::ldlt9(&lifted, sigma).is_some()
            };
            match SECOND_REACH.iter().map(|r| r * mu).find(|&s| holds(s)) {
                Some(sigma) => second = sigma,
                // λ₂ is close to λ₁ here: try again only once the cost has grown.
                None => retry = SECOND_RETRY * mu,
            }
        }
        WarmState {
            m,
            v: state.v.clone(),
            mu: state.mu.clone(),
            floor,
            second,
            retry,
        }
    }
    fn floor(&self, state: &WarmState) -> f64 {
        state.floor
    }
}

crate::simd::dispatch! {
    // AVX2 (wider loads and stores for the 9×9 matrices) measured 6 % faster.
    fn warm_cost(k: &WarmRankCost<'_>, state: &WarmState, i: usize, j: usize) -> f64 => warm_cost_body
}

#[inline(always)]
fn warm_cost_body(k: &WarmRankCost<'_>, state: &WarmState, i: usize, j: usize) -> f64 {
    let mut m = state.m;
    add_frame_rows(&mut m, k.inner.a, k.inner.b, i, j);
    k.smallest(&m, state).max(0.0).sqrt()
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
        Sequence::for_each_shared(self.a, self.b, i, j, |p, q, w| add_outer5(&mut m, &affine_row(p, q), w));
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

/// Newton iterations of [`FastRankCost`] at most; it converges in 3–5 from the left end.
const SECULAR_MAX_ITER: usize = 30;
/// Relative change of μ below which the secular iteration stops.
const SECULAR_TOL: f64 = 1e-11;
/// Eigenvalue gaps and magnitudes between which [`reciprocals`]' products of four
/// denominators cannot underflow or overflow (10⁻⁶⁰·⁴ and 10⁶⁰·⁴ are well inside f64).
const PRODUCT_RANGE: (f64, f64) = (1e-60, 1e60);
/// Two successive Newton steps shrinking by at least this factor show the quadratic phase, where
/// the next error can be predicted from them.
const QUADRATIC_RATIO: f64 = 0.01;

/// Eq. 5 for one point per frame without an eigensolver per cell (Golub 1973; Bunch, Nielsen &
/// Sorensen 1978).
///
/// The anchors' moment matrix is fixed: `A = V diag(d) Vᵀ`, `d` ascending, computed once. A cell
/// adds one row `r = ã ⊗ b̃`, so `MᵀM = V (diag(d) + z zᵀ) Vᵀ` with `z = Vᵀ r`, and the smallest
/// eigenvalue is `d₁ + μ` where `μ ∈ [0, d₂ − d₁)` solves the secular equation
///
/// ```text
/// h(μ) = μ · (1 + Σ_{k≥2} z_k² / (d_k − d₁ − μ)) − z₁² = 0 .
/// ```
///
/// The iteration runs from whichever end of `(d₁, d₂)` is nearer
/// the root, starts from a two-pole model with the far poles folded in at the midpoint, and
/// takes safeguarded Newton steps on the pole-free form of `h`: 2 evaluations in ~90 % of cells,
/// 3 in most others. Rows are solved four cells at a time in SIMD lanes. `z` is separable:
/// `z_k = ãᵀ W_k b̃` with `W_k` the k-th eigenvector reshaped to 3×3, so `u_k = W_kᵀ ã` is computed
/// once per frame of A and a cell costs 27 multiplications plus the iteration.
///
/// Degenerate cases: a repeated smallest eigenvalue (`d₂ − d₁` below rounding, e.g. fewer than
/// 8 independent anchors) and cells whose iteration does not converge fall back to the exact 9×9
/// solve, so the result always matches [`RankCost`] to rounding.
#[derive(Debug, Clone)]
pub struct FastRankCost<'a> {
    exact: RankCost<'a>,
    d: [f64; 9],
    /// Per frame of A: `u_k = W_kᵀ ã` for the 9 eigenvectors (27 numbers).
    u: Vec<[[f64; 3]; 9]>,
    /// Per axis, `b̃₀`, `b̃₁`, `b̃₂` of every frame of B (weighted), so a row's lanes load
    /// contiguously.
    b_axes: [Vec<f64>; 3],
    degenerate: bool,
    /// Pole offsets from d₁ and from d₂: fixed per problem.
    g1: [f64; 9],
    g2: [f64; 9],
    /// 1/(d_k − (d₁ + d₂)/2) for k ≥ 3 (0 otherwise): the far poles seen from the midpoint.
    inv_mid: [f64; 9],
    /// `inv_mid²`: the far poles' slope at the midpoint.
    inv_mid2: [f64; 9],
}

impl<'a> FastRankCost<'a> {
    /// The fast kernel; needs one point per frame (use [`RankCost`] otherwise).
    pub fn new(
        a: &'a Sequence,
        b: &'a Sequence,
        anchors_a: &[[f64; 2]],
        anchors_b: &[[f64; 2]],
    ) -> Result<Self, CoreError> {
        let exact = RankCost::new(a, b, anchors_a, anchors_b)?;
        if a.n_points() != 1 {
            return Err(CoreError::InvalidOption(
                "the fast rank kernel handles one point per frame".into(),
            ));
        }
        let eig = exact.anchors.symmetric_eigen();
        let mut order: Vec<usize> = (0..9).collect();
        order.sort_by(|&x, &y| eig.eigenvalues[x].total_cmp(&eig.eigenvalues[y]));
        let d: [f64; 9] = std::array::from_fn(|k| eig.eigenvalues[order[k]].max(0.0));
        let v: Vec<[f64; 9]> = order
            .iter()
            .map(|&c| std::array::from_fn(|r| eig.eigenvectors[(r, c)]))
            .collect();
        let scale = d[8].max(f64::MIN_POSITIVE);
        // A repeated smallest eigenvalue has no secular root to find; and the grouped
        // reciprocals of the iteration need products of four denominators (each within
        // [gap/2, d₉]) to stay far inside f64's range.
        let degenerate = d[1] - d[0] <= 1e-12 * scale || d[1] - d[0] < PRODUCT_RANGE.0 || d[8] > PRODUCT_RANGE.1;
        let u: Vec<[[f64; 3]; 9]> = a
            .coords()
            .iter()
            .map(|p| {
                let ah = [p[0], p[1], 1.0];
                // r = ã ⊗ b̃ has index 3p + q; W_k[p][q] = v_k[3p + q]; u_k[q] = Σ_p ã_p W_k[p][q].
                std::array::from_fn(|k| std::array::from_fn(|q| (0..3).map(|pp| ah[pp] * v[k][3 * pp + q]).sum()))
            })
            .collect();
        // A row weighted by w = w_a·w_b enters as √w·r: fold √w into u and b̃.
        let u = u
            .into_iter()
            .zip(a.weights())
            .map(|(uk, &w): ([[f64; 3]; 9], &f64)| uk.map(|x| x.map(|v| v * w.sqrt())))
            .collect();
        let bv: Vec<[f64; 3]> = b
            .coords()
            .iter()
            .zip(b.weights())
            .map(|(q, &w)| [q[0], q[1], 1.0].map(|v| v * w.sqrt()))
            .collect();
        let g1: [f64; 9] = std::array::from_fn(|k| d[k] - d[0]);
        let g2: [f64; 9] = std::array::from_fn(|k| d[k] - d[1]);
        let half = 0.5 * g1[1];
        let inv_mid: [f64; 9] = std::array::from_fn(|k| {
            if k < 2 || g1[k] - half <= 0.0 {
                0.0
            } else {
                1.0 / (g1[k] - half)
            }
        });
        Ok(Self {
            exact,
            d,
            u,
            b_axes: std::array::from_fn(|k| bv.iter().map(|b: &[f64; 3]| b[k]).collect()),
            degenerate,
            g1,
            g2,
            inv_mid,
            inv_mid2: inv_mid.map(|v| v * v),
        })
    }

    /// The smallest eigenvalue of `diag(d) + z zᵀ` for the vectors `z` of each lane of `V`
    /// (one cell as `f64`, four as [`F64x4`](crate::simd::F64x4)), and whether each lane
    /// converged (`false` for dead lanes and when the iteration must give up: the caller then
    /// solves exactly).
    ///
    /// The root lies in `(d₁, d₂)`. Which end it is nearer is told by the sign of a two-pole
    /// model at the midpoint; the iteration then runs in the offset from that end (`μ` from
    /// `d₁` or `ν` from `d₂`), where the multiplied-out function `x·f` is smooth and Newton with a
    /// bisection guard converges in a few steps without cancellation (the idea of LAPACK's
    /// `dlaed4`, simplified to the smallest root). Each evaluation costs three divisions for
    /// the nine poles (see [`reciprocals`]).
    ///
    /// Every step is a lane operation without branches, so four cells fill an AVX2 register;
    /// the lane operations are the same IEEE operations on one `f64`, so [`LocalCost::cost`]
    /// and the row loop give bit-identical costs. Lanes that finish early idle until the
    /// slowest one is done (nearly all take 2 or 3 evaluations).
    #[inline(always)]
    fn secular<V: Lanes, const F: bool>(&self, z: &[V; 9], live: V::Mask) -> (V, V::Mask) {
        use std::array::from_fn;
        let sp = V::splat;
        let d = &self.d;
        let w: [V; 9] = from_fn(|k| z[k].mul(z[k]));
        let gap = d[1] - d[0];
        let (g1, g2) = (&self.g1, &self.g2);
        let mid = 0.5 * gap;
        // x·f is known to within a few rounding errors of its terms: closer than that is a root.
        const ROUNDING: f64 = 32.0 * f64::EPSILON;
        // Which half of (d₁, d₂) holds the root, from the two-pole model: the far poles' terms
        // frozen at the midpoint, c = 1 + Σ_{k≥3} z_k²/(d_k − mid), the poles d₁, d₂ exact. The
        // far terms grow with λ, so the model's root lies on the same side of the midpoint as
        // the true one: a proven half, with no evaluation at the midpoint.
        let c = sp(1.0).add(tree_sum(&from_fn(|k| w[k + 1].mul(sp(self.inv_mid[k + 1])))));
        let slope = tree_sum(&from_fn(|k| w[k + 1].mul(sp(self.inv_mid2[k + 1]))));
        // The model c − z₁²/x + z₂²/(gap − x) = 0, in the offset x from d₁
        // c·x² − (c·gap + z₁² + z₂²)·x + z₁²·gap = 0, is negative at the midpoint, i.e. its
        // root lies below it, exactly when (z₁² − z₂²)/2 < c·gap/4: the half, unsolved.
        let (w0, w1) = (w[0], w[1]);
        // z₁ = 0: the smallest eigenpair is untouched (offset 0 from d₁).
        let untouched = w0.eq(sp(0.0));
        let near = V::or(sp(2.0).mul(w0.sub(w1)).lt(c.mul(sp(gap))), untouched);
        // −1 near d₁ (λ = d₁ + x), +1 near d₂ (λ = d₂ − x).
        let sgn = V::select(near, sp(-1.0), sp(1.0));
        // The bracket in the offset: the half.
        let mut lo = sp(0.0);
        let mut hi = sp(mid);
        // The start: the same model with the far poles' slope at the midpoint folded into the
        // other end's weight (the fixed-weight model, taken at the midpoint, where it costs no
        // division per pole), several times closer to the root than with the far poles
        // frozen. In the offset y from the nearer end it is a·y² + b·y + c₀ = 0 with the root
        // in (0, gap) (measured from d₂ the equation is not the mirror image of the one from
        // d₁: the pole terms' signs differ).
        let a = c.add(sgn.mul(sp(mid)).mul(slope));
        let (wp, wo) = (V::select(near, w0, w1), V::select(near, w1, w0));
        let b = sgn.mul(wp.add(wo).add(sp(mid * mid).mul(slope))).sub(a.mul(sp(gap)));
        let c0 = sgn.neg().mul(wp).mul(sp(gap));
        let disc = b.mul(b).sub(sp(4.0).mul(a).mul(c0)).max_num(sp(0.0));
        let q = sp(-0.5).mul(b.add(disc.sqrt().copysign(b)));
        // Near d₁ the smaller positive root is c₀/q; near d₂ the positive one is c₀/q or,
        // when b < 0, q/a (the forms without cancellation).
        let far_neg = V::and(sp(0.0).lt(sgn), b.lt(sp(0.0)));
        let start = V::select(far_neg, q, c0).div(V::select(far_neg, a, q));
        let mut x = V::select(V::and(sp(0.0).lt(start), start.lt(sp(mid))), start, sp(0.5 * mid));
        let mut done = V::or(untouched, V::not(live));
        let mut res = sp(0.0);
        // The pole the iteration runs from (d₁ near d₁, d₂ near d₂) is multiplied out:
        // x·z_p²/(∓x) = ∓z_p² exactly. The eight other terms are the far end of (d₁, d₂) and
        // the seven far poles, with denominators `base + sgn·x` (exactly `g1 − x` or `g2 + x`).
        let base: [V; 8] = from_fn(|k| {
            let (from_d1, from_d2) = if k == 0 { (g1[1], g2[0]) } else { (g1[k + 1], g2[k + 1]) };
            V::select(near, sp(from_d1), sp(from_d2))
        });
        let wt: [V; 8] = from_fn(|k| if k == 0 { V::select(near, w1, w0) } else { w[k + 1] });
        let pole = V::select(near, w0.neg(), w1);
        let mut prev_step = sp(0.0);
        let mut converged = done;
        for _ in 0..SECULAR_MAX_ITER {
            if V::all(done) {
                break;
            }
            // x·f and its derivative in x, with λ = d₁ + x (near d₁) or λ = d₂ − x (near d₂).
            let den: [V; 8] = from_fn(|k| V::fma::<F>(sgn, x, base[k]));
            let inv = reciprocals(&den);
            let t: [V; 8] = from_fn(|k| wt[k].mul(inv[k]));
            let s = tree_sum(&t);
            let s2 = tree_sum(&from_fn(|k| t[k].mul(inv[k])));
            // Σ|t_k|: every term but the other end's is positive (its denominator is negative
            // only near d₂).
            let mag = s.sub(sp(2.0).mul(t[0].min_num(sp(0.0))));
            // h = x·f, and d/dx (x f) = f + x·f'(λ)·dλ/dx with the pole's terms cancelled;
            // `x·(1 + mag) + z_p²` bounds the terms summed into h.
            let f = sp(1.0).add(s);
            let h = V::fma::<F>(x, f, pole);
            let dh = V::fma::<F>(sgn.neg().mul(x), s2, f);
            let at_root = h.abs().le(sp(ROUNDING).mul(x.mul(sp(1.0).add(mag)).add(pole.abs())));
            // A denominator of exactly 0 (a repeated far eigenvalue at the root) leaves no
            // sign to bisect on: the lane gives up and is solved exactly.
            let lost = V::not(V::and(h.is_finite(), dh.is_finite()));
            // Left of the root in the offset: h < 0 near d₁, h > 0 near d₂.
            let below = sp(0.0).lt(sgn.mul(h));
            lo = V::select(below, lo.max_num(x), lo);
            hi = V::select(below, hi, hi.min_num(x));
            let newton = x.sub(h.div(dh));
            let is_newton = V::and(V::and(lo.lt(newton), newton.lt(hi)), newton.is_finite());
            let next = V::select(is_newton, newton, sp(0.5).mul(lo.add(hi)));
            let step = next.sub(x).abs();
            // The cost is √λ, so the tolerance is relative to λ = d₁ + x or d₂ − x (near d₂
            // the offset is a small part of λ and needs fewer digits of its own).
            let lambda = V::select(near, sp(d[0]).add(next), sp(d[1]).sub(next));
            let tol = sp(SECULAR_TOL).mul(lambda.max_num(next).max_num(sp(f64::MIN_POSITIVE)));
            // Newton converges quadratically: the error left after a step is about K·step²
            // with K ≈ step / previous_step², so a step that predicts an error below the
            // tolerance ends the iteration without one more evaluation to confirm it.
            // (prev_step = 0 after anything but a Newton step.)
            let quadratic = V::and(is_newton, step.le(sp(QUADRATIC_RATIO).mul(prev_step)));
            // step³ / prev² ≤ tol, without a division.
            let predicted = V::and(
                quadratic,
                step.mul(step).mul(step).le(tol.mul(prev_step.mul(prev_step))),
            );
            let small = V::or(V::or(step.le(tol), predicted), hi.sub(lo).le(sp(SECULAR_TOL).mul(hi)));
            let finish = V::and(V::and(V::not(done), V::not(lost)), V::or(at_root, small));
            res = V::select(finish, V::select(at_root, x, next), res);
            converged = V::or(converged, finish);
            done = V::or(done, V::or(finish, lost));
            prev_step = V::select(is_newton, step, sp(0.0));
            x = next;
        }
        let lambda = V::select(near, sp(d[0]).add(res), sp(d[1]).sub(res));
        (lambda, V::and(converged, live))
    }

    /// `z = Vᵀ r` for the cells of frame `i` of A against `b̃ = (b0, b1, b2)`.
    #[inline(always)]
    fn z<V: Lanes, const F: bool>(&self, i: usize, b: [V; 3]) -> [V; 9] {
        let u = &self.u[i];
        let sp = V::splat;
        std::array::from_fn(|k| V::fma::<F>(sp(u[k][2]), b[2], V::fma::<F>(sp(u[k][1]), b[1], sp(u[k][0]).mul(b[0]))))
    }

    /// One cell through the lanes' arithmetic on one `f64`.
    #[inline(always)]
    fn cell<const F: bool>(&self, i: usize, j: usize) -> f64 {
        let ax = &self.b_axes;
        let b = [ax[0][j], ax[1][j], ax[2][j]];
        if self.row_is_exact(i) || !(b[0].is_finite() && b[1].is_finite()) {
            return self.exact.cost(i, j);
        }
        match self.secular::<f64, F>(&self.z::<f64, F>(i, b), true) {
            (l, true) => l.max_num(0.0).sqrt(),
            _ => self.exact.cost(i, j),
        }
    }

    /// Whether row `i` must be solved exactly throughout.
    fn row_is_exact(&self, i: usize) -> bool {
        self.degenerate || !self.u[i][0][0].is_finite()
    }

    /// The costs of frame `i` of A against B's frames `lo..lo + out.len()`, one cell at a time
    /// (the path without AVX2).
    #[inline(always)]
    fn row_cells<const F: bool>(&self, i: usize, lo: usize, out: &mut [f64]) {
        for (q, v) in out.iter_mut().enumerate() {
            *v = self.cell::<F>(i, lo + q);
        }
    }

    /// The costs of frame `i` of A against B's frames `lo..lo + out.len()`, four at a time in
    /// AVX2 lanes through [`FastRankCost::secular`]; the last few one at a time.
    #[cfg(target_arch = "x86_64")]
    #[inline(always)]
    fn row_x4(&self, i: usize, lo: usize, out: &mut [f64]) {
        use crate::simd::F64x4;
        if self.row_is_exact(i) {
            return self.row_cells::<true>(i, lo, out);
        }
        let mut chunks = out.chunks_exact_mut(ROW_LANES);
        let mut j0 = lo;
        for chunk in &mut chunks {
            let b: [F64x4; 3] = std::array::from_fn(|k| F64x4::load(&self.b_axes[k][j0..]));
            let live = F64x4::and(b[0].is_finite(), b[1].is_finite());
            let (lambda, ok) = self.secular::<F64x4, true>(&self.z::<F64x4, true>(i, b), live);
            // All lanes' roots at once; a lane that did not converge is rare and solved
            // exactly.
            lambda.max_num(F64x4::splat(0.0)).sqrt().store(chunk);
            if !F64x4::all(ok) {
                let ok = F64x4::lanes(ok);
                for l in (0..ROW_LANES).filter(|&l| !ok[l]) {
                    chunk[l] = self.exact.cost(i, j0 + l);
                }
            }
            j0 += ROW_LANES;
        }
        self.row_cells::<true>(i, j0, chunks.into_remainder());
    }
}

/// `1/den` for eight denominators per lane with two divisions: in each group of four,
/// `1/d₁ = d₂d₃d₄ · 1/(d₁d₂d₃d₄)`. Divisions are the secular iteration's bottleneck (the
/// divider takes 8 cycles for four lanes, a multiplication half a cycle), and each reciprocal is
/// still within a few rounding errors. The products stay in range because every denominator is
/// at least half the gap `d₂ − d₁` and at most `d₉` ([`FastRankCost::new`] checks both).
#[inline(always)]
fn reciprocals<V: Lanes>(den: &[V; 8]) -> [V; 8] {
    let mut out = [V::splat(0.0); 8];
    for g in [0, 4] {
        let [a, b, c, d] = [den[g], den[g + 1], den[g + 2], den[g + 3]];
        let (ab, cd) = (a.mul(b), c.mul(d));
        let r = V::splat(1.0).div(ab.mul(cd));
        let (rab, rcd) = (ab.mul(r), cd.mul(r));
        out[g] = b.mul(rcd);
        out[g + 1] = a.mul(rcd);
        out[g + 2] = d.mul(rab);
        out[g + 3] = c.mul(rab);
    }
    out
}

/// `Σ_k v[k]` per lane, pairwise: three dependent additions instead of seven, which matters
/// because the secular iteration is a chain of dependent steps.
#[inline(always)]
fn tree_sum<V: Lanes>(v: &[V; 8]) -> V {
    (v[0].add(v[1]).add(v[2].add(v[3]))).add(v[4].add(v[5]).add(v[6].add(v[7])))
}

/// Cells [`FastRankCost`] solves at once in a row: AVX2's four `f64` lanes. (Eight lanes, in
/// two registers or AVX-512, measured slower: the slowest of more lanes sets the iteration
/// count, and the registers spill.)
const ROW_LANES: usize = 4;

crate::simd::dispatch! {
    fn fast_rank_row(k: &FastRankCost<'_>, i: usize, lo: usize, out: &mut [f64]) -> () => fma fast_rank_row_body
}

/// With AVX2 and FMA (`F`), four cells at a time; otherwise one at a time without fusing.
#[inline(always)]
fn fast_rank_row_body<const F: bool>(k: &FastRankCost<'_>, i: usize, lo: usize, out: &mut [f64]) {
    #[cfg(target_arch = "x86_64")]
    if F {
        return k.row_x4(i, lo, out);
    }
    k.row_cells::<false>(i, lo, out)
}

crate::simd::dispatch! {
    fn fast_rank_cell(k: &FastRankCost<'_>, i: usize, j: usize) -> f64 => fma fast_rank_cell_body
}

#[inline(always)]
fn fast_rank_cell_body<const F: bool>(k: &FastRankCost<'_>, i: usize, j: usize) -> f64 {
    k.cell::<F>(i, j)
}

impl LocalCost for FastRankCost<'_> {
    fn shape(&self) -> (usize, usize) {
        self.exact.shape()
    }
    fn cost(&self, i: usize, j: usize) -> f64 {
        fast_rank_cell(self, i, j)
    }
    fn row(&self, i: usize, lo: usize, out: &mut [f64]) {
        fast_rank_row(self, i, lo, out)
    }
}
