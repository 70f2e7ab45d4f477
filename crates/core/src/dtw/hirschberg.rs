//! Linear-memory DTW (Hirschberg's divide and conquer) for problems beyond memory.
#[allow(unused_imports)]
use super::*;

/// Above this many cells a full-window [`dtw`] recovers its path in linear memory
/// ([`dtw_linear_memory`]) instead of keeping a back-pointer byte per cell: 2 GiB of
/// back-pointers is where a 24 GiB machine running several jobs starts to swap.
pub const MAX_BACKPOINTER_CELLS: usize = 1 << 31;

/// Sub-problems of [`dtw_linear_memory`] at most this many cells are solved directly.
pub(crate) const LINEAR_MEMORY_BASE_CELLS: usize = 1 << 20;

/// The cost of the sub-rectangle `[r0, r1] × [c0, c1]` of `cost`, as a problem of its own.
pub(super) struct Sub<'c, C: ?Sized> {
    cost: &'c C,
    r0: usize,
    c0: usize,
    n: usize,
    m: usize,
}

impl<C: LocalCost + ?Sized> LocalCost for Sub<'_, C> {
    fn shape(&self) -> (usize, usize) {
        (self.n, self.m)
    }
    fn cost(&self, i: usize, j: usize) -> f64 {
        self.cost.cost(self.r0 + i, self.c0 + j)
    }
    fn row(&self, i: usize, lo: usize, out: &mut [f64]) {
        self.cost.row(self.r0 + i, self.c0 + lo, out)
    }
}

/// DTW over the full window with fixed ends, its path recovered in `O(n + m)` memory
/// (Hirschberg's divide and conquer, for DTW): the forward costs `E` of the middle row `h` from
/// the start, and the costs `H` of the rest of the path from each cell of row `h + 1` to the end,
/// give the cell where the optimal path leaves row `h`,
///
/// ```text
///   j* = argmin_j  E(h, j) + min( w_d·c(h+1, j+1) + H(h+1, j+1),  w_a·c(h+1, j) + ρ + H(h+1, j) ),
/// ```
///
/// and the two halves are solved the same way (an optimal path is optimal between any two of its
/// cells). About twice the arithmetic of [`dtw`]; the same total cost (the path may differ
/// where several paths tie).
pub fn dtw_linear_memory<C: LocalCost + ?Sized>(cost: &C, weights: StepWeights) -> Result<Alignment, CoreError> {
    dtw_linear_memory_with(cost, weights, LINEAR_MEMORY_BASE_CELLS)
}

/// [`dtw_linear_memory`] with sub-problems of at most `base_cells` solved directly (small in
/// tests, so that the recursion is exercised).
pub fn dtw_linear_memory_with<C: LocalCost + ?Sized>(
    cost: &C,
    weights: StepWeights,
    base_cells: usize,
) -> Result<Alignment, CoreError> {
    weights.validate()?;
    let (n, m) = cost.shape();
    if n == 0 || m == 0 {
        return Err(CoreError::InvalidWindow("empty sequence".into()));
    }
    let mut path = Vec::with_capacity(n + m);
    split(cost, weights, (0, 0), (n - 1, m - 1), base_cells.max(4), &mut path)?;
    let (wd, wa, wb, rho) = weights.parts();
    let costs: Vec<f64> = path.iter().map(|&(i, j)| cost.cost(i, j)).collect();
    let mut total = costs[0];
    for k in 1..path.len() {
        let (di, dj) = (path[k].0 - path[k - 1].0, path[k].1 - path[k - 1].1);
        total += match (di, dj) {
            (1, 1) => wd * costs[k],
            (1, 0) => wa * costs[k] + rho,
            _ => wb * costs[k] + rho,
        };
    }
    Ok(Alignment { path, costs, total })
}

/// Appends the optimal path from `s` to `e` (both inclusive) to `out`.
pub(super) fn split<C: LocalCost + ?Sized>(
    cost: &C,
    weights: StepWeights,
    s: (usize, usize),
    e: (usize, usize),
    base: usize,
    out: &mut Vec<(usize, usize)>,
) -> Result<(), CoreError> {
    let (rows, cols) = (e.0 - s.0 + 1, e.1 - s.1 + 1);
    if rows * cols <= base || rows < 2 {
        let sub = Sub {
            cost,
            r0: s.0,
            c0: s.1,
            n: rows,
            m: cols,
        };
        let al = dtw_blocks(
            &sub,
            &DtwOptions {
                window: Window::full(rows, cols)?,
                weights,
                ends: Ends::Fixed,
            },
            INTERLEAVE,
            false,
        )?;
        out.extend(al.path.iter().map(|&(i, j)| (s.0 + i, s.1 + j)));
        return Ok(());
    }
    let (wd, wa, wb, rho) = weights.parts();
    let h = s.0 + (rows - 1) / 2;
    let inf = f64::INFINITY;
    // Forward: E over rows s.0..=h, from E(s) = 0.
    let mut e_row = vec![inf; cols];
    let mut c_row = vec![0.0; cols];
    forward_rows(cost, weights, s, h, cols, &mut e_row, &mut c_row);
    // Backward: H over rows h+1..=e.0, from H(e) = 0; keep row h+1.
    let mut h_row = vec![inf; cols];
    let mut new_h = vec![inf; cols];
    let mut c_next = vec![0.0; cols];
    let mut above_costs = vec![0.0; cols];
    for i in (h + 1..=e.0).rev() {
        // Costs of row i + 1 (the successors' entering costs) are in `c_next` from the last pass.
        cost.row(i, s.1, &mut above_costs);
        let mut right = inf;
        for q in (0..cols).rev() {
            let v = if i == e.0 && q == cols - 1 {
                0.0
            } else {
                let d = if i < e.0 && q + 1 < cols {
                    wd * c_next[q + 1] + h_row[q + 1]
                } else {
                    inf
                };
                let a = if i < e.0 { wa * c_next[q] + rho + h_row[q] } else { inf };
                let b = if q + 1 < cols {
                    wb * above_costs[q + 1] + rho + right
                } else {
                    inf
                };
                d.min(a).min(b)
            };
            new_h[q] = v;
            right = v;
        }
        std::mem::swap(&mut h_row, &mut new_h);
        std::mem::swap(&mut c_next, &mut above_costs);
    }
    // Now h_row = H(h+1, ·) and c_next = c(h+1, ·).
    let mut best = (inf, 0usize, false);
    for q in 0..cols {
        let down = e_row[q] + wa * c_next[q] + rho + h_row[q];
        let diag = if q + 1 < cols {
            e_row[q] + wd * c_next[q + 1] + h_row[q + 1]
        } else {
            inf
        };
        if diag <= best.0 && diag < down {
            best = (diag, q, true);
        } else if down <= best.0 {
            best = (down, q, false);
        }
    }
    if !best.0.is_finite() {
        return Err(CoreError::InvalidOption(
            "no finite path (non-finite local costs)".into(),
        ));
    }
    let (q, diagonal) = (best.1, best.2);
    split(cost, weights, s, (h, s.1 + q), base, out)?;
    let next = (h + 1, s.1 + q + diagonal as usize);
    split(cost, weights, next, e, base, out)
}

/// `E` of row `h` over columns `s.1 ..` of width `cols`, from `E(s) = 0`, one row at a time.
pub(super) fn forward_rows<C: LocalCost + ?Sized>(
    cost: &C,
    weights: StepWeights,
    s: (usize, usize),
    h: usize,
    cols: usize,
    e_row: &mut [f64],
    c_row: &mut [f64],
) {
    let (wd, wa, wb, rho) = weights.parts();
    let inf = f64::INFINITY;
    e_row.iter_mut().for_each(|v| *v = inf);
    for i in s.0..=h {
        cost.row(i, s.1, c_row);
        let mut left = inf;
        let mut diag_prev = inf; // E(i−1, q−1)
        for q in 0..cols {
            let c = c_row[q];
            let above = e_row[q]; // E(i−1, q) before it is overwritten
            let v = if i == s.0 {
                if q == 0 {
                    0.0
                } else {
                    left + wb * c + rho
                }
            } else {
                (diag_prev + wd * c).min(above + wa * c + rho).min(left + wb * c + rho)
            };
            diag_prev = above;
            e_row[q] = v;
            left = v;
        }
    }
}
