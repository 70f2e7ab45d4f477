//! Eq. 6: the rows of the pairs matched on the path accumulated, with warm-started eigen solves certified by the Kato–Temple bound.
#[allow(unused_imports)]
use super::*;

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
pub(super) const FLOOR_SLACK: f64 = 4.0;
/// Multiples of the certificate's tolerance taken off the start's second-smallest eigenvalue:
/// the eigensolver computes it to a few rounding errors of the matrix's scale, far inside this.
pub(super) const SECOND_SLACK: f64 = 4.0;
/// A state's bound on λ₂ is lifted when its smallest eigenvalue passes this fraction of it:
/// the next cells' costs grow a little from there, and must stay clear of the bound.
pub(super) const SECOND_MARGIN: f64 = 1.5;
/// How far above the smallest eigenvalue a lifted bound on λ₂ is tried, in turn: far enough
/// that it is seldom lifted again (one factorisation per ~2.7× growth of the cost along a
/// path), then nearer, where λ₂ of a path's matrix is more often above it.
pub(super) const SECOND_REACH: [f64; 2] = [4.0, 2.0];
/// After a failed lift, the growth of the cost before the next try.
pub(super) const SECOND_RETRY: f64 = 1.25;
/// Rayleigh-quotient steps before falling back to the exact solve.
pub(super) const WARM_MAX_STEPS: usize = 4;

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

pub(super) fn exact_smallest(a: &Matrix9) -> (f64, [f64; 9]) {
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
pub(super) fn warm_cost_body(k: &WarmRankCost<'_>, state: &WarmState, i: usize, j: usize) -> f64 {
    let mut m = state.m;
    add_frame_rows(&mut m, k.inner.a, k.inner.b, i, j);
    k.smallest(&m, state).max(0.0).sqrt()
}
