//! The anti-diagonal (wavefront) engine for small windows, and the switch to linear memory.
#[allow(unused_imports)]
use super::*;

/// The anti-diagonal recursion of [`dtw`] (`None` when it does not apply: a band, open ends,
/// or a cost without anti-diagonals).
///
/// Three buffers hold the last two anti-diagonals and the new one, indexed by A's frame plus
/// one. Each keeps ∞ just outside its cells (index `lo` and `hi + 2`), which is every cell the
/// next two anti-diagonals read outside the window, so the loop needs no edge cases.
pub(super) fn dtw_wavefront<C: LocalCost + ?Sized>(
    cost: &C,
    opts: &DtwOptions,
) -> Option<Result<Alignment, CoreError>> {
    let w = &opts.window;
    let (n, m) = (w.n(), w.m());
    if opts.ends != Ends::Fixed
        || w.cells() != n * m
        || check_shape(cost.shape(), w).is_err()
        || opts.weights.validate().is_err()
    {
        // The row recursion reports the errors.
        return None;
    }
    let mut c = vec![0.0; n.min(m)];
    if !cost.antidiagonal(0, 0, &mut c[..1]) {
        return None;
    }
    let weights = opts.weights.parts();
    let mut back = vec![FROM_START; n * m];
    // Where each anti-diagonal's back-pointers start.
    let mut starts = Vec::with_capacity(n + m - 1);
    starts.push(0);
    let (mut d2, mut d1, mut d0) = (
        vec![f64::INFINITY; n + 2],
        vec![f64::INFINITY; n + 2],
        vec![f64::INFINITY; n + 2],
    );
    d1[1] = c[0];
    let mut off = 1;
    for k in 1..n + m - 1 {
        let (lo, hi) = antidiagonal_range(k, n, m);
        let len = hi - lo + 1;
        cost.antidiagonal(lo, k - lo, &mut c[..len]);
        starts.push(off);
        wave_step(
            &d2[lo..lo + len],
            &d1[lo..lo + len + 1],
            &mut d0[lo + 1..lo + 1 + len],
            &c[..len],
            &mut back[off..off + len],
            weights,
        );
        d0[lo] = f64::INFINITY;
        d0[hi + 2] = f64::INFINITY;
        off += len;
        std::mem::swap(&mut d2, &mut d1);
        std::mem::swap(&mut d1, &mut d0);
    }
    let total = d1[n];
    let index = |i: usize, j: usize| starts[i + j] + i - antidiagonal_range(i + j, n, m).0;
    let path = backtrack_by(index, &back, (n - 1, m - 1));
    let costs = path.iter().map(|&(i, j)| cost.cost(i, j)).collect();
    Some(Ok(Alignment { path, costs, total }))
}

/// A's frames `lo..=hi` on anti-diagonal `k` (cells `(i, k − i)`) of an `n × m` matrix.
#[inline]
pub(super) fn antidiagonal_range(k: usize, n: usize, m: usize) -> (usize, usize) {
    (k.saturating_sub(m - 1), k.min(n - 1))
}

crate::simd::dispatch! {
    /// One anti-diagonal: `out[q]` = cell `(lo + q, k − lo − q)` from `d2[q]` (its diagonal
    /// predecessor), `d1[q]` (from A) and `d1[q + 1]` (from B).
    fn wave_step(d2: &[f64], d1: &[f64], out: &mut [f64], c: &[f64], back: &mut [u8], w: (f64, f64, f64, f64)) => wave_step_body
}

#[inline(always)]
pub(super) fn wave_step_body(
    d2: &[f64],
    d1: &[f64],
    out: &mut [f64],
    c: &[f64],
    back: &mut [u8],
    w: (f64, f64, f64, f64),
) {
    if w == (1.0, 1.0, 1.0, 0.0) {
        wave_cells::<true>(d2, d1, out, c, back, w);
    } else {
        wave_cells::<false>(d2, d1, out, c, back, w);
    }
}

/// The cells of [`wave_step`], branch-free so that they vectorise; the same candidates and
/// tie-breaking as [`best_step`] (`UNIT`: see [`skewed`]).
#[inline(always)]
pub(super) fn wave_cells<const UNIT: bool>(
    d2: &[f64],
    d1: &[f64],
    out: &mut [f64],
    c: &[f64],
    back: &mut [u8],
    (wd, wa, wb, rho): (f64, f64, f64, f64),
) {
    let len = out.len();
    let (d2, d1a, d1b, c, back) = (&d2[..len], &d1[..len], &d1[1..len + 1], &c[..len], &mut back[..len]);
    for q in 0..len {
        let x = c[q];
        let (dd, da, db) = if UNIT {
            (d2[q] + x, d1a[q] + x, d1b[q] + x)
        } else {
            (d2[q] + wd * x, d1a[q] + wa * x + rho, d1b[q] + wb * x + rho)
        };
        let (b1, r1) = if da < dd { (da, FROM_A) } else { (dd, FROM_DIAG) };
        let (e, r) = if db < b1 { (db, FROM_B) } else { (b1, r1) };
        out[q] = e;
        back[q] = r;
    }
}

/// Windows too large for a back-pointer per cell: the linear-memory DTW for a full window with
/// fixed ends, an error otherwise.
pub(super) fn beyond_memory<C: LocalCost + ?Sized>(
    cost: &C,
    opts: &DtwOptions,
) -> Option<Result<Alignment, CoreError>> {
    let w = &opts.window;
    if w.cells() <= MAX_BACKPOINTER_CELLS {
        return None;
    }
    if let Err(e) = check_shape(cost.shape(), w) {
        return Some(Err(e));
    }
    if w.cells() == w.n() * w.m() && opts.ends == Ends::Fixed {
        return Some(dtw_linear_memory(cost, opts.weights));
    }
    Some(Err(CoreError::InvalidOption(format!(
        "a {}×{} alignment with this window has {:.1e} cells, more than fit in memory: use a band or the pyramid",
        w.n(),
        w.m(),
        w.cells() as f64
    ))))
}
