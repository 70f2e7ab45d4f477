//! Dynamic time warping over a window, for path-independent and path-dependent costs.
//!
//! The accumulated cost is (sec. 2.2 of the paper, with optional step weights `w` and an
//! additive penalty `ρ` on non-diagonal steps, both 1 and 0 in the paper):
//!
//! ```text
//! E(0, 0) = d(0, 0)
//! E(i, j) = min{ E(i−1, j−1) + w_d·d(i, j),
//!                E(i−1, j)   + w_a·d(i, j) + ρ,     (A advances, B waits)
//!                E(i, j−1)   + w_b·d(i, j) + ρ }    (B advances, A waits)
//! ```
//!
//! and the path is traced back from `(n−1, m−1)`. Ties prefer the diagonal step, so a sequence
//! aligned with itself gives the diagonal. Only cells inside a [`Window`] are evaluated; time and
//! memory are O(cells in the window).
use crate::cost::{LocalCost, PathCost};
use crate::CoreError;

/// Per-row inclusive column ranges `[lo_i, hi_i]` of the cells DTW may visit.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Window {
    m: usize,
    lo: Vec<usize>,
    hi: Vec<usize>,
    offsets: Vec<usize>,
}

impl Window {
    /// A window from per-row ranges; checked so that a monotone path from `(0, 0)` to
    /// `(n−1, m−1)` exists.
    pub fn new(m: usize, lo: Vec<usize>, hi: Vec<usize>) -> Result<Self, CoreError> {
        let n = lo.len();
        if n == 0 || m == 0 || hi.len() != n {
            return Err(CoreError::InvalidWindow("empty window".into()));
        }
        if lo[0] != 0 || hi[n - 1] != m - 1 {
            return Err(CoreError::InvalidWindow(
                "the window must contain both (0, 0) and (n-1, m-1)".into(),
            ));
        }
        for i in 0..n {
            if lo[i] > hi[i] || hi[i] >= m {
                return Err(CoreError::InvalidWindow(format!(
                    "row {i} has range {}..={}",
                    lo[i], hi[i]
                )));
            }
            if i > 0 && (lo[i] > hi[i - 1] + 1 || hi[i] < lo[i - 1] || lo[i] < lo[i - 1] || hi[i] < hi[i - 1]) {
                return Err(CoreError::InvalidWindow(format!(
                    "rows {} and {i} are not connected monotonically",
                    i - 1
                )));
            }
        }
        let mut offsets = Vec::with_capacity(n + 1);
        let mut acc = 0;
        offsets.push(0);
        for i in 0..n {
            acc += hi[i] - lo[i] + 1;
            offsets.push(acc);
        }
        Ok(Self { m, lo, hi, offsets })
    }

    /// Makes arbitrary (clamped) ranges valid: monotone bounds, connected rows, both corners.
    fn repaired(n: usize, m: usize, mut lo: Vec<isize>, mut hi: Vec<isize>) -> Self {
        let top = m as isize - 1;
        for i in 0..n {
            lo[i] = lo[i].clamp(0, top);
            hi[i] = hi[i].clamp(0, top);
        }
        lo[0] = 0;
        hi[n - 1] = top;
        // Monotone lower bounds from the end, upper bounds from the start.
        for i in (0..n.saturating_sub(1)).rev() {
            lo[i] = lo[i].min(lo[i + 1]);
        }
        for i in 1..n {
            hi[i] = hi[i].max(hi[i - 1]);
        }
        for i in 0..n {
            if lo[i] > hi[i] {
                hi[i] = lo[i];
            }
        }
        for i in 1..n {
            hi[i] = hi[i].max(hi[i - 1]);
        }
        // Connectivity: row i must start at most one column after row i−1 ends.
        for i in (1..n).rev() {
            if lo[i] > hi[i - 1] + 1 {
                lo[i] = hi[i - 1] + 1;
            }
            lo[i - 1] = lo[i - 1].min(lo[i]);
        }
        let lo = lo.into_iter().map(|v| v as usize).collect();
        let hi = hi.into_iter().map(|v| v as usize).collect();
        Self::new(m, lo, hi).expect("repaired window is valid")
    }

    /// Every cell.
    pub fn full(n: usize, m: usize) -> Result<Self, CoreError> {
        if n == 0 || m == 0 {
            return Err(CoreError::InvalidWindow("empty sequence".into()));
        }
        Self::new(m, vec![0; n], vec![m - 1; n])
    }

    /// A Sakoe–Chiba band for unequal lengths: cells within `radius` columns of the straight line
    /// from `(0, 0)` to `(n−1, m−1)`, widened where needed to keep rows connected.
    pub fn sakoe_chiba(n: usize, m: usize, radius: f64) -> Result<Self, CoreError> {
        if n == 0 || m == 0 {
            return Err(CoreError::InvalidWindow("empty sequence".into()));
        }
        if radius.is_nan() || radius < 0.0 {
            return Err(CoreError::InvalidOption(format!(
                "band radius must be >= 0, got {radius}"
            )));
        }
        let slope = if n > 1 { (m - 1) as f64 / (n - 1) as f64 } else { 0.0 };
        let lo = (0..n).map(|i| (i as f64 * slope - radius).floor() as isize).collect();
        let hi = (0..n).map(|i| (i as f64 * slope + radius).ceil() as isize).collect();
        Ok(Self::repaired(n, m, lo, hi))
    }

    /// The cells within `radius` of a coarse path projected onto an `n × m` grid (the pyramid's
    /// constraint on a finer level). `coarse_shape` is the coarse grid `(n_c, m_c)`.
    pub fn around_path(
        path: &[(usize, usize)],
        coarse_shape: (usize, usize),
        n: usize,
        m: usize,
        radius: usize,
    ) -> Result<Self, CoreError> {
        let (nc, mc) = coarse_shape;
        if n == 0 || m == 0 || nc == 0 || mc == 0 || path.is_empty() {
            return Err(CoreError::InvalidWindow("empty path or grid".into()));
        }
        let mut cmin = vec![usize::MAX; nc];
        let mut cmax = vec![0usize; nc];
        for &(i, j) in path {
            if i >= nc || j >= mc {
                return Err(CoreError::InvalidWindow(format!(
                    "path cell ({i}, {j}) outside the coarse grid"
                )));
            }
            cmin[i] = cmin[i].min(j);
            cmax[i] = cmax[i].max(j);
        }
        let sa = if n > 1 { (nc - 1) as f64 / (n - 1) as f64 } else { 0.0 };
        let sb = if mc > 1 { (m - 1) as f64 / (mc - 1) as f64 } else { 0.0 };
        let r = radius as isize;
        let mut lo = Vec::with_capacity(n);
        let mut hi = Vec::with_capacity(n);
        for i in 0..n {
            let ci = i as f64 * sa;
            let (c0, c1) = (ci.floor() as usize, (ci.ceil() as usize).min(nc - 1));
            let jmin = cmin[c0].min(cmin[c1]);
            let jmax = cmax[c0].max(cmax[c1]);
            let jmin = if jmin == usize::MAX { 0 } else { jmin };
            lo.push((jmin as f64 * sb).floor() as isize - r);
            hi.push((jmax as f64 * sb).ceil() as isize + r);
        }
        Ok(Self::repaired(n, m, lo, hi))
    }

    /// Rows.
    pub fn n(&self) -> usize {
        self.lo.len()
    }

    /// Columns.
    pub fn m(&self) -> usize {
        self.m
    }

    /// The inclusive column range of row `i`.
    pub fn range(&self, i: usize) -> (usize, usize) {
        (self.lo[i], self.hi[i])
    }

    /// Whether `(i, j)` is inside.
    pub fn contains(&self, i: usize, j: usize) -> bool {
        i < self.n() && j >= self.lo[i] && j <= self.hi[i]
    }

    /// Cells in the window.
    pub fn cells(&self) -> usize {
        self.offsets[self.n()]
    }

    #[inline]
    fn index(&self, i: usize, j: usize) -> usize {
        self.offsets[i] + (j - self.lo[i])
    }
}

/// Step weights and the temporal prior.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepWeights {
    /// Weight of the local cost on a diagonal step (1, 1).
    pub diagonal: f64,
    /// Weight on a step (1, 0): A advances while B waits.
    pub a_step: f64,
    /// Weight on a step (0, 1): B advances while A waits.
    pub b_step: f64,
    /// Additive penalty on each non-diagonal step.
    pub penalty: f64,
}

impl Default for StepWeights {
    /// The paper's DTW: all weights 1, no penalty.
    fn default() -> Self {
        Self {
            diagonal: 1.0,
            a_step: 1.0,
            b_step: 1.0,
            penalty: 0.0,
        }
    }
}

impl StepWeights {
    /// `(diagonal, a_step, b_step, penalty)`, for the recursions.
    pub fn parts(&self) -> (f64, f64, f64, f64) {
        (self.diagonal, self.a_step, self.b_step, self.penalty)
    }

    fn validate(&self) -> Result<(), CoreError> {
        for (name, v) in [
            ("diagonal", self.diagonal),
            ("a_step", self.a_step),
            ("b_step", self.b_step),
            ("penalty", self.penalty),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(CoreError::InvalidOption(format!(
                    "step weight {name} must be finite and >= 0, got {v}"
                )));
            }
        }
        Ok(())
    }
}

/// Where a path may start and end.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Ends {
    /// From `(0, 0)` to `(n−1, m−1)`: both sequences cover the same motion.
    #[default]
    Fixed,
    /// B is an excerpt of A (subsequence DTW): from `(i₀, 0)` to `(i₁, m−1)` for any `i₀ ≤ i₁`.
    BExcerpt,
    /// A is an excerpt of B: from `(0, j₀)` to `(n−1, j₁)`.
    AExcerpt,
}

/// DTW options: where to look and how steps are weighted.
#[derive(Debug, Clone, PartialEq)]
pub struct DtwOptions {
    /// The cells DTW may visit.
    pub window: Window,
    /// Step weights.
    pub weights: StepWeights,
    /// Where paths start and end.
    pub ends: Ends,
}

impl DtwOptions {
    /// Unconstrained DTW with the paper's weights.
    ///
    /// # Panics
    /// When `n` or `m` is 0 (a programming error: sequences are checked non-empty before).
    pub fn full(n: usize, m: usize) -> Self {
        Self {
            window: Window::full(n, m).expect("non-empty sequences"),
            weights: StepWeights::default(),
            ends: Ends::Fixed,
        }
    }
}

/// A warping path with its costs.
#[derive(Debug, Clone, PartialEq)]
pub struct Alignment {
    /// Cells `(i, j)`, from `(0, 0)` to `(n−1, m−1)`, each step (1,0), (0,1) or (1,1).
    pub path: Vec<(usize, usize)>,
    /// The local cost of each path cell (for a path-dependent cost, given the path before it).
    pub costs: Vec<f64>,
    /// The accumulated cost `E(n−1, m−1)`.
    pub total: f64,
}

const FROM_START: u8 = 0;
const FROM_DIAG: u8 = 1;
const FROM_A: u8 = 2; // from (i-1, j)
const FROM_B: u8 = 3; // from (i, j-1)

fn check_shape(shape: (usize, usize), window: &Window) -> Result<(), CoreError> {
    if shape != (window.n(), window.m()) {
        return Err(CoreError::InvalidWindow(format!(
            "window is {}x{} but the cost is {}x{}",
            window.n(),
            window.m(),
            shape.0,
            shape.1
        )));
    }
    Ok(())
}

/// Picks the best predecessor: `(accumulated, direction)`, preferring the diagonal on ties.
#[inline]
fn best_step(diag: f64, from_a: f64, from_b: f64) -> (f64, u8) {
    let mut best = (diag, FROM_DIAG);
    if from_a < best.0 {
        best = (from_a, FROM_A);
    }
    if from_b < best.0 {
        best = (from_b, FROM_B);
    }
    best
}

fn backtrack(window: &Window, back: &[u8], end: (usize, usize)) -> Vec<(usize, usize)> {
    backtrack_by(|i, j| window.index(i, j), back, end)
}

/// The path into `end` following the back-pointers, `index` placing cell `(i, j)` in `back`.
fn backtrack_by(index: impl Fn(usize, usize) -> usize, back: &[u8], end: (usize, usize)) -> Vec<(usize, usize)> {
    let (mut i, mut j) = end;
    let mut path = vec![(i, j)];
    loop {
        match back[index(i, j)] {
            FROM_DIAG => {
                i -= 1;
                j -= 1;
            }
            FROM_A => i -= 1,
            FROM_B => j -= 1,
            _ => break,
        }
        path.push((i, j));
    }
    path.reverse();
    path
}

/// Rows whose recursions [`dtw`] interleaves: each row's cells depend on their left neighbour,
/// a chain of dependent additions and comparisons that leaves the processor idle between
/// steps; four rows offset by one cell each are four independent chains.
pub const INTERLEAVE: usize = 4;

/// The recursion over [`INTERLEAVE`] consecutive full rows (`0..m` each) below `prev`
/// (offset by one: `prev[j + 1]` is column `j`, `prev[0]` = ∞), wavefront-skewed so that row
/// `k` is one column behind row `k − 1`. Writes `out[k]` the same way, and the back-pointers.
#[inline(never)]
fn rows_interleaved(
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
fn skewed<const UNIT: bool>(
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

/// The anti-diagonal recursion of [`dtw`] (`None` when it does not apply: a band, open ends,
/// or a cost without anti-diagonals).
///
/// Three buffers hold the last two anti-diagonals and the new one, indexed by A's frame plus
/// one. Each keeps ∞ just outside its cells (index `lo` and `hi + 2`), which is every cell the
/// next two anti-diagonals read outside the window, so the loop needs no edge cases.
fn dtw_wavefront<C: LocalCost + ?Sized>(cost: &C, opts: &DtwOptions) -> Option<Result<Alignment, CoreError>> {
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
fn antidiagonal_range(k: usize, n: usize, m: usize) -> (usize, usize) {
    (k.saturating_sub(m - 1), k.min(n - 1))
}

crate::simd::dispatch! {
    /// One anti-diagonal: `out[q]` = cell `(lo + q, k − lo − q)` from `d2[q]` (its diagonal
    /// predecessor), `d1[q]` (from A) and `d1[q + 1]` (from B).
    fn wave_step(d2: &[f64], d1: &[f64], out: &mut [f64], c: &[f64], back: &mut [u8], w: (f64, f64, f64, f64)) => wave_step_body
}

#[inline(always)]
fn wave_step_body(d2: &[f64], d1: &[f64], out: &mut [f64], c: &[f64], back: &mut [u8], w: (f64, f64, f64, f64)) {
    if w == (1.0, 1.0, 1.0, 0.0) {
        wave_cells::<true>(d2, d1, out, c, back, w);
    } else {
        wave_cells::<false>(d2, d1, out, c, back, w);
    }
}

/// The cells of [`wave_step`], branch-free so that they vectorise; the same candidates and
/// tie-breaking as [`best_step`] (`UNIT`: see [`skewed`]).
#[inline(always)]
fn wave_cells<const UNIT: bool>(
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
fn beyond_memory<C: LocalCost + ?Sized>(cost: &C, opts: &DtwOptions) -> Option<Result<Alignment, CoreError>> {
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

/// Rows whose costs [`dtw_parallel`] evaluates at once: enough work per task to keep the
/// threads busy, and a bounded buffer (rows × window width) whatever the problem size.
pub const PARALLEL_BLOCK_ROWS: usize = 64;

/// [`dtw`] with the local costs of each block of rows evaluated in parallel (rayon's pool; set
/// its size with `RAYON_NUM_THREADS` or a global pool). The recursion itself is sequential; the
/// result is identical to [`dtw`].
pub fn dtw_parallel(cost: &impl LocalCost, opts: &DtwOptions) -> Result<Alignment, CoreError> {
    if let Some(r) = beyond_memory(cost, opts) {
        return r;
    }
    if let Some(r) = dtw_wavefront(cost, opts) {
        return r;
    }
    dtw_blocks(cost, opts, PARALLEL_BLOCK_ROWS, true)
}

/// The recursion over `opts.window`, with the costs of `block` rows evaluated at a time (in
/// parallel when `block > 1`).
fn dtw_blocks<C: LocalCost + ?Sized>(
    cost: &C,
    opts: &DtwOptions,
    block: usize,
    parallel: bool,
) -> Result<Alignment, CoreError> {
    let fill = |i: usize, out: &mut [f64]| cost.row(i, opts.window.range(i).0, out);
    use rayon::prelude::*;
    let w = &opts.window;
    check_shape(cost.shape(), w)?;
    opts.weights.validate()?;
    let (wd, wa, wb, rho) = opts.weights.parts();
    if opts.ends != Ends::Fixed && w.cells() != w.n() * w.m() {
        return Err(CoreError::InvalidOption(
            "an excerpt search needs the full DTW window (no band)".into(),
        ));
    }

    let (n, m) = (w.n(), w.m());
    // Two rows of accumulated cost, full width and offset by one (index j + 1; index 0 is the
    // column before the first, always ∞), so the recursion reads its predecessors without
    // range checks; only the back-pointers are kept for every cell.
    let mut prev = vec![f64::INFINITY; m + 1];
    let mut cur = vec![f64::INFINITY; m + 1];
    // The range each buffer last held, to reset what the new row does not overwrite.
    let mut cur_held = (1usize, 0usize);
    let mut prev_held = (1usize, 0usize);
    let mut last_col = vec![f64::INFINITY; if opts.ends == Ends::BExcerpt { n } else { 0 }];
    let mut back = vec![FROM_START; w.cells()];
    let mut scratch: Vec<Vec<f64>> = (0..INTERLEAVE).map(|_| vec![f64::INFINITY; m + 1]).collect();
    let mut buf: Vec<f64> = Vec::new();
    let mut r0 = 0;
    while r0 < n {
        let r1 = (r0 + block.max(1)).min(n);
        let (base, len) = (w.offsets[r0], w.offsets[r1] - w.offsets[r0]);
        buf.clear();
        buf.resize(len, 0.0);
        // Split the block's buffer into its rows and fill them.
        let mut rows: Vec<(usize, &mut [f64])> = Vec::with_capacity(r1 - r0);
        let mut rest = &mut buf[..];
        for i in r0..r1 {
            let (row, tail) = rest.split_at_mut(w.offsets[i + 1] - w.offsets[i]);
            rows.push((i, row));
            rest = tail;
        }
        if parallel {
            rows.into_par_iter().for_each(|(i, row)| fill(i, row));
        } else {
            rows.into_iter().for_each(|(i, row)| fill(i, row));
        }
        let mut i = r0;
        while i < r1 {
            // Full rows, several at a time: their recursions run interleaved (see `rows_interleaved`).
            if i >= 1
                && i + INTERLEAVE <= r1
                && opts.ends != Ends::BExcerpt
                && (i..i + INTERLEAVE).all(|r| w.range(r) == (0, m - 1))
            {
                let cbase = w.offsets[i];
                let backs = &mut back[cbase..cbase + INTERLEAVE * m];
                let costs = &buf[cbase - base..cbase - base + INTERLEAVE * m];
                rows_interleaved(
                    &prev,
                    &mut scratch,
                    |k, j| costs[k * m + j],
                    backs,
                    m,
                    (wd, wa, wb, rho),
                );
                // The last of them becomes the previous row; the other buffer may hold anything.
                std::mem::swap(&mut prev, &mut scratch[INTERLEAVE - 1]);
                prev_held = (0, m - 1);
                cur_held = (0, m - 1);
                if !last_col.is_empty() {
                    for (k, s) in scratch[..INTERLEAVE - 1].iter().enumerate() {
                        last_col[i + k] = s[m];
                    }
                    last_col[i + INTERLEAVE - 1] = prev[m];
                }
                i += INTERLEAVE;
                continue;
            }
            let (lo, hi) = w.range(i);
            let cbase = w.offsets[i];
            let row = &buf[cbase - base..cbase - base + (hi - lo + 1)];
            let backs = &mut back[cbase..cbase + row.len()];
            // Clear what this buffer held two rows ago outside the new range, and the cell
            // before the range (read as the left neighbour of the first cell).
            for j in cur_held.0..=cur_held.1 {
                if j < lo || j > hi {
                    cur[j + 1] = f64::INFINITY;
                }
            }
            cur[lo] = f64::INFINITY;
            let fresh_row = i == 0 && opts.ends != Ends::BExcerpt;
            if fresh_row {
                // Row 0: (0, 0) starts the path (or, for an A excerpt, every cell may).
                let mut left = f64::INFINITY;
                for (q, &c) in row.iter().enumerate() {
                    let j = lo + q;
                    let e = if j == 0 || opts.ends == Ends::AExcerpt {
                        backs[q] = FROM_START;
                        c
                    } else {
                        backs[q] = FROM_B;
                        left + wb * c + rho
                    };
                    cur[j + 1] = e;
                    left = e;
                }
            } else {
                let mut left = f64::INFINITY;
                let mut start = 0;
                if lo == 0 && opts.ends == Ends::BExcerpt {
                    // A B excerpt may start at any frame of A.
                    cur[1] = row[0];
                    backs[0] = FROM_START;
                    left = row[0];
                    start = 1;
                }
                // The hot loop: predecessors prev[j] (diagonal) and prev[j + 1] (from A).
                let p = &prev[lo + start..=hi + 1];
                let out = &mut cur[lo + start + 1..=hi + 1];
                for (((pp, o), &c), bk) in p
                    .windows(2)
                    .zip(out.iter_mut())
                    .zip(&row[start..])
                    .zip(&mut backs[start..])
                {
                    let (e, dir) = best_step(pp[0] + wd * c, pp[1] + wa * c + rho, left + wb * c + rho);
                    *o = e;
                    *bk = dir;
                    left = e;
                }
            }
            if !last_col.is_empty() && hi == m - 1 {
                last_col[i] = cur[m];
            }
            cur_held = (lo, hi);
            std::mem::swap(&mut prev, &mut cur);
            std::mem::swap(&mut prev_held, &mut cur_held);
            i += 1;
        }
        r0 = r1;
    }
    // `prev` now holds the last row.
    let end = match opts.ends {
        Ends::Fixed => (n - 1, m - 1),
        Ends::BExcerpt => (
            (0..n)
                .min_by(|&x, &y| last_col[x].total_cmp(&last_col[y]))
                .unwrap_or(n - 1),
            m - 1,
        ),
        Ends::AExcerpt => (
            n - 1,
            (0..m)
                .min_by(|&x, &y| prev[x + 1].total_cmp(&prev[y + 1]))
                .unwrap_or(m - 1),
        ),
    };
    let total = match opts.ends {
        Ends::BExcerpt => last_col[end.0],
        _ => prev[end.1 + 1],
    };
    let path = backtrack(w, &back, end);
    let costs = path.iter().map(|&(i, j)| cost.cost(i, j)).collect();
    Ok(Alignment { path, costs, total })
}

/// DTW with a path-dependent cost over `opts.window`.
///
/// For each cell and each of its three predecessors `p`, the candidate is
/// `E(p) + w·cost(state_p, i, j) (+ ρ)`; the cell keeps the best one and the state
/// `extend(state_p, i, j)`. States are kept for two rows only.
pub fn dtw_path_dependent<C: PathCost>(cost: &C, opts: &DtwOptions) -> Result<Alignment, CoreError> {
    let w = &opts.window;
    check_shape(cost.shape(), w)?;
    opts.weights.validate()?;
    let (wd, wa, wb, rho) = opts.weights.parts();
    let mut acc = vec![f64::INFINITY; w.cells()];
    let mut back = vec![FROM_START; w.cells()];
    let mut prev_states: Vec<Option<C::State>> = Vec::new();
    let mut prev_range = (1usize, 0usize);
    for i in 0..w.n() {
        let (lo, hi) = w.range(i);
        let mut states: Vec<Option<C::State>> = Vec::with_capacity(hi - lo + 1);
        for j in lo..=hi {
            let k = w.index(i, j);
            if i == 0 && j == 0 {
                let s0 = cost.initial();
                acc[k] = cost.cost(&s0, 0, 0);
                states.push(Some(cost.extend(&s0, 0, 0)));
                continue;
            }
            let (plo, phi) = prev_range;
            let prev = |jj: usize| -> Option<(f64, &C::State)> {
                if i > 0 && jj >= plo && jj <= phi {
                    let e = acc[w.index(i - 1, jj)];
                    prev_states[jj - plo].as_ref().filter(|_| e.is_finite()).map(|s| (e, s))
                } else {
                    None
                }
            };
            // The candidates (accumulated cost, step weight, penalty, direction, state); the
            // direction is also the tie-break rank (diagonal, then A, then B).
            let left = if j > lo {
                states[j - 1 - lo].as_ref().map(|s| (acc[k - 1], s))
            } else {
                None
            };
            let cands = [
                (if j > 0 { prev(j - 1) } else { None }, wd, 0.0, FROM_DIAG),
                (prev(j), wa, rho, FROM_A),
                (left, wb, rho, FROM_B),
            ];
            // Each candidate's least possible total, from the cost's floor; evaluating the most
            // promising first lets the others be skipped when even their floor cannot beat
            // (or, ranked after, tie) the best so far. The winner is the one the plain
            // recursion picks: least total, ties to the lower rank.
            let mut order: [(f64, usize); 3] = [(f64::INFINITY, 0), (f64::INFINITY, 1), (f64::INFINITY, 2)];
            for (q, (cand, weight, extra, _)) in cands.iter().enumerate() {
                if let Some((e, s)) = cand {
                    order[q] = (e + weight * cost.floor(s) + extra, q);
                }
            }
            order.sort_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)));
            // (total, direction, candidate): the winner's state is extended as it is, right
            // after its own evaluation (which a warm-started cost refines in place).
            let mut best: Option<(f64, u8, usize)> = None;
            for &(bound, q) in &order {
                let (cand, weight, extra, dir) = &cands[q];
                let Some((e, s)) = cand else { continue };
                if let Some(b) = &best {
                    if bound > b.0 || (bound == b.0 && *dir > b.1) {
                        continue;
                    }
                }
                let total = e + weight * cost.cost(s, i, j) + extra;
                let wins = best
                    .as_ref()
                    .is_none_or(|b| total < b.0 || (total == b.0 && *dir < b.1));
                if wins {
                    best = Some((total, *dir, q));
                }
            }
            let best = best.and_then(|(e, dir, q)| cands[q].0.map(|(_, s)| (e, dir, s)));
            match best {
                Some((e, dir, s)) => {
                    acc[k] = e;
                    back[k] = dir;
                    let next = cost.extend(s, i, j);
                    states.push(Some(next));
                }
                None => states.push(None),
            }
        }
        prev_states = states;
        prev_range = (lo, hi);
    }
    if opts.ends != Ends::Fixed {
        return Err(CoreError::InvalidOption(
            "excerpt search is not available for path-dependent costs".into(),
        ));
    }
    let path = backtrack(w, &back, (w.n() - 1, w.m() - 1));
    let mut costs = Vec::with_capacity(path.len());
    let mut s = cost.initial();
    for &(i, j) in &path {
        costs.push(cost.cost(&s, i, j));
        s = cost.extend(&s, i, j);
    }
    Ok(Alignment {
        path,
        costs,
        total: acc[w.cells() - 1],
    })
}

/// Plain reference DTW on a full cost matrix (`d[i][j]`), with `INFINITY` meaning "outside".
/// Returns `(E(n−1, m−1), path)`.
pub fn dtw_reference(d: &[Vec<f64>], weights: StepWeights) -> (f64, Vec<(usize, usize)>) {
    let n = d.len();
    let m = d[0].len();
    let mut e = vec![vec![f64::INFINITY; m]; n];
    let mut from = vec![vec![(usize::MAX, usize::MAX); m]; n];
    for i in 0..n {
        for j in 0..m {
            if i == 0 && j == 0 {
                e[0][0] = d[0][0];
                continue;
            }
            let c = d[i][j];
            let mut cands = Vec::new();
            if i > 0 && j > 0 {
                cands.push((e[i - 1][j - 1] + weights.diagonal * c, (i - 1, j - 1)));
            }
            if i > 0 {
                cands.push((e[i - 1][j] + weights.a_step * c + weights.penalty, (i - 1, j)));
            }
            if j > 0 {
                cands.push((e[i][j - 1] + weights.b_step * c + weights.penalty, (i, j - 1)));
            }
            for (v, p) in cands {
                if v < e[i][j] {
                    e[i][j] = v;
                    from[i][j] = p;
                }
            }
        }
    }
    let mut path = vec![(n - 1, m - 1)];
    let (mut i, mut j) = (n - 1, m - 1);
    while (i, j) != (0, 0) {
        (i, j) = from[i][j];
        if i == usize::MAX {
            break;
        }
        path.push((i, j));
    }
    path.reverse();
    (e[n - 1][m - 1], path)
}

/// Checks that `path` is a valid warping path for an `n × m` problem.
pub fn validate_path(path: &[(usize, usize)], n: usize, m: usize) -> Result<(), String> {
    match (path.first(), path.last()) {
        (Some(&(0, 0)), Some(&(a, b))) if a + 1 == n && b + 1 == m => {}
        (Some(f), Some(l)) => {
            return Err(format!(
                "path runs from {f:?} to {l:?}, not from (0, 0) to ({}, {})",
                n - 1,
                m - 1
            ))
        }
        _ => return Err("empty path".into()),
    }
    for (k, w) in path.windows(2).enumerate() {
        let (di, dj) = (w[1].0 as isize - w[0].0 as isize, w[1].1 as isize - w[0].1 as isize);
        if !matches!((di, dj), (1, 0) | (0, 1) | (1, 1)) {
            return Err(format!(
                "step {} from {:?} to {:?} is not (1,0), (0,1) or (1,1)",
                k + 1,
                w[0],
                w[1]
            ));
        }
    }
    Ok(())
}

/// Above this many cells a full-window [`dtw`] recovers its path in linear memory
/// ([`dtw_linear_memory`]) instead of keeping a back-pointer byte per cell: 2 GiB of
/// back-pointers is where a 24 GiB machine running several jobs starts to swap.
pub const MAX_BACKPOINTER_CELLS: usize = 1 << 31;

/// Sub-problems of [`dtw_linear_memory`] at most this many cells are solved directly.
pub const LINEAR_MEMORY_BASE_CELLS: usize = 1 << 20;

/// The cost of the sub-rectangle `[r0, r1] × [c0, c1]` of `cost`, as a problem of its own.
struct Sub<'c, C: ?Sized> {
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
fn split<C: LocalCost + ?Sized>(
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
fn forward_rows<C: LocalCost + ?Sized>(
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
