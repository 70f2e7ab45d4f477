//! The cells DTW may visit: full grid, Sakoe–Chiba band, or a coarser path's neighbourhood.
#[allow(unused_imports)]
use super::*;

/// Per-row inclusive column ranges `[lo_i, hi_i]` of the cells DTW may visit.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Window {
    m: usize,
    lo: Vec<usize>,
    hi: Vec<usize>,
    pub(super) offsets: Vec<usize>,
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
    pub(super) fn index(&self, i: usize, j: usize) -> usize {
        self.offsets[i] + (j - self.lo[i])
    }
}
