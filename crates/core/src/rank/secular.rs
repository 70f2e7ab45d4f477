//! The secular-equation kernel for one point per frame (~50x the eigen solve), lanes written once for f64 and AVX2.
#[allow(unused_imports)]
use super::*;

/// Newton iterations of [`FastRankCost`] at most; it converges in 3–5 from the left end.
pub(super) const SECULAR_MAX_ITER: usize = 30;
/// Relative change of μ below which the secular iteration stops.
pub(super) const SECULAR_TOL: f64 = 1e-11;
/// Eigenvalue gaps and magnitudes between which [`reciprocals`]' products of four
/// denominators cannot underflow or overflow (10⁻⁶⁰·⁴ and 10⁶⁰·⁴ are well inside f64).
pub(super) const PRODUCT_RANGE: (f64, f64) = (1e-60, 1e60);
/// Two successive Newton steps shrinking by at least this factor show the quadratic phase, where
/// the next error can be predicted from them.
pub(super) const QUADRATIC_RATIO: f64 = 0.01;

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
pub(super) fn reciprocals<V: Lanes>(den: &[V; 8]) -> [V; 8] {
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
pub(super) fn tree_sum<V: Lanes>(v: &[V; 8]) -> V {
    (v[0].add(v[1]).add(v[2].add(v[3]))).add(v[4].add(v[5]).add(v[6].add(v[7])))
}

/// Cells [`FastRankCost`] solves at once in a row: AVX2's four `f64` lanes. (Eight lanes, in
/// two registers or AVX-512, measured slower: the slowest of more lanes sets the iteration
/// count, and the registers spill.)
pub(super) const ROW_LANES: usize = 4;

crate::simd::dispatch! {
    fn fast_rank_row(k: &FastRankCost<'_>, i: usize, lo: usize, out: &mut [f64]) -> () => fma fast_rank_row_body
}

/// With AVX2 and FMA (`F`), four cells at a time; otherwise one at a time without fusing.
#[inline(always)]
pub(super) fn fast_rank_row_body<const F: bool>(k: &FastRankCost<'_>, i: usize, lo: usize, out: &mut [f64]) {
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
pub(super) fn fast_rank_cell_body<const F: bool>(k: &FastRankCost<'_>, i: usize, j: usize) -> f64 {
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
