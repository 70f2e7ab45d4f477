//! The row-by-row engine (rows interleaved for the cost kernels) and the skewed inner loop.
#[allow(unused_imports)]
use super::*;

/// Rows whose recursions [`dtw`] interleaves: each row's cells depend on their left neighbour,
/// a chain of dependent additions and comparisons that leaves the processor idle between
/// steps; four rows offset by one cell each are four independent chains.
pub(crate) const INTERLEAVE: usize = 4;

/// The recursion over [`INTERLEAVE`] consecutive full rows (`0..m` each) below `prev`
/// (offset by one: `prev[j + 1]` is column `j`, `prev[0]` = ∞), wavefront-skewed so that row
/// `k` is one column behind row `k − 1`. Writes `out[k]` the same way, and the back-pointers.
#[inline(never)]
pub(super) fn rows_interleaved(
    prev: &[f64],
    out: &mut [Vec<f64>],
    cost: impl Fn(usize, usize) -> f64,
    backs: &mut [u8],
    m: usize,
    (wd, wa, wb, rho): (f64, f64, f64, f64),
) {
    let [o0, o1, o2, o3] = out else {
        unreachable!("INTERLEAVE rows of scratch")
    };
    for o in [&mut *o0, &mut *o1, &mut *o2, &mut *o3] {
        o[0] = f64::INFINITY;
    }
    let (b0, rest) = backs.split_at_mut(m);
    let (b1, rest) = rest.split_at_mut(m);
    let (b2, b3) = rest.split_at_mut(m);
    // Lengths stated once, so the indexing below needs no checks in the loop.
    assert!(prev.len() > m && o0.len() > m && o1.len() > m && o2.len() > m && o3.len() > m);
    assert!(b0.len() == m && b1.len() == m && b2.len() == m && b3.len() == m);
    let unit = (wd, wa, wb, rho) == (1.0, 1.0, 1.0, 0.0);
    if unit {
        skewed::<true>(prev, [o0, o1, o2, o3], &cost, [b0, b1, b2, b3], m, (wd, wa, wb, rho));
    } else {
        skewed::<false>(prev, [o0, o1, o2, o3], &cost, [b0, b1, b2, b3], m, (wd, wa, wb, rho));
    }
}

/// The skewed loop of [`rows_interleaved`]; `UNIT` = unit weights and no penalty, where the
/// candidates are plain sums (the same values the general formula gives: `1·c` and `+ 0` are
/// exact), so the decisions and the result are identical.
#[inline(always)]
pub(super) fn skewed<const UNIT: bool>(
    prev: &[f64],
    [o0, o1, o2, o3]: [&mut Vec<f64>; 4],
    cost: &impl Fn(usize, usize) -> f64,
    [b0, b1, b2, b3]: [&mut [u8]; 4],
    m: usize,
    (wd, wa, wb, rho): (f64, f64, f64, f64),
) {
    const K: usize = INTERLEAVE;
    #[inline(always)]
    fn cell<const UNIT: bool>(above: &[f64], row: &mut [f64], x: f64, b: &mut [u8], j: usize, w: (f64, f64, f64, f64)) {
        let (d, a, l) = if UNIT {
            (above[j] + x, above[j + 1] + x, row[j] + x)
        } else {
            (above[j] + w.0 * x, above[j + 1] + w.1 * x + w.3, row[j] + w.2 * x + w.3)
        };
        let (e, dir) = best_step(d, a, l);
        row[j + 1] = e;
        b[j] = dir;
    }
    let w = (wd, wa, wb, rho);
    // Row k computes column t − k at step t. The first and last K − 1 steps leave some rows
    // idle (columns outside 0..m); the steady state in between runs all four unchecked.
    let ramp = |t: usize, o0: &mut [f64], o1: &mut [f64], o2: &mut [f64], o3: &mut [f64], b: [&mut [u8]; 4]| {
        let [b0, b1, b2, b3] = b;
        if t < m {
            cell::<UNIT>(prev, o0, cost(0, t), b0, t, w);
        }
        if t >= 1 && t - 1 < m {
            cell::<UNIT>(o0, o1, cost(1, t - 1), b1, t - 1, w);
        }
        if t >= 2 && t - 2 < m {
            cell::<UNIT>(o1, o2, cost(2, t - 2), b2, t - 2, w);
        }
        if t >= 3 && t - 3 < m {
            cell::<UNIT>(o2, o3, cost(3, t - 3), b3, t - 3, w);
        }
    };
    let steady = (K - 1)..m.max(K - 1);
    for t in 0..steady.start {
        ramp(t, o0, o1, o2, o3, [&mut *b0, &mut *b1, &mut *b2, &mut *b3]);
    }
    for t in steady.clone() {
        cell::<UNIT>(prev, o0, cost(0, t), b0, t, w);
        cell::<UNIT>(o0, o1, cost(1, t - 1), b1, t - 1, w);
        cell::<UNIT>(o1, o2, cost(2, t - 2), b2, t - 2, w);
        cell::<UNIT>(o2, o3, cost(3, t - 3), b3, t - 3, w);
    }
    for t in steady.end..m + K - 1 {
        ramp(t, o0, o1, o2, o3, [&mut *b0, &mut *b1, &mut *b2, &mut *b3]);
    }
}

/// DTW with a path-independent cost over `opts.window`.
///
/// `E(i, j) = min(E(i−1, j−1) + w_d·c, E(i−1, j) + w_a·c + ρ, E(i, j−1) + w_b·c + ρ)` with
/// `c = dist(i, j)`, ties going to the diagonal, then to the step in A. A full window with
/// fixed ends and a cost that evaluates anti-diagonals ([`LocalCost::antidiagonal`]) runs by
/// anti-diagonals, whose cells are independent and fill SIMD lanes; everything else runs by
/// rows, several interleaved. Both give the same accumulated costs and the same path.
pub fn dtw(cost: &impl LocalCost, opts: &DtwOptions) -> Result<Alignment, CoreError> {
    if let Some(r) = beyond_memory(cost, opts) {
        return r;
    }
    if let Some(r) = dtw_wavefront(cost, opts) {
        return r;
    }
    dtw_blocks(cost, opts, INTERLEAVE, false)
}
