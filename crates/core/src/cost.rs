//! Local costs: the boundary between DTW and geometry.
//!
//! DTW knows nothing of cameras: it asks a [`LocalCost`] for `dist(i, j)` or, when the cost
//! depends on the path that reaches a cell (the paper's eq. 6), a [`PathCost`] for the cost
//! given the predecessor's state and for the state after the step.
use crate::geometry::sampson;
use crate::seq::Sequence;
use crate::CoreError;
use nalgebra::Matrix3;

/// A path-independent local cost `dist(i, j)` between frame `i` of A and frame `j` of B.
pub trait LocalCost: Sync {
    /// `(len A, len B)`.
    fn shape(&self) -> (usize, usize);
    /// The cost of matching frame `i` of A with frame `j` of B; finite and ≥ 0.
    fn cost(&self, i: usize, j: usize) -> f64;
    /// The costs of frame `i` of A against frames `lo .. lo + out.len()` of B. DTW asks for
    /// costs a row at a time: a kernel can override this with a loop the compiler vectorises.
    fn row(&self, i: usize, lo: usize, out: &mut [f64]) {
        for (k, v) in out.iter_mut().enumerate() {
            *v = self.cost(i, lo + k);
        }
    }
    /// The costs along an anti-diagonal, `out[q] = cost(i0 + q, j0 − q)`, when the kernel has a
    /// vectorised loop for them; `false` (the default, with `out` untouched) when it has not.
    ///
    /// Cells of one anti-diagonal do not depend on each other, so DTW can run the whole
    /// recursion in SIMD lanes for a cost that is cheap enough for the recursion to matter
    /// (see [`crate::dtw::dtw`]); expensive costs are better evaluated by rows, where their
    /// per-frame precomputations apply.
    fn antidiagonal(&self, i0: usize, j0: usize, out: &mut [f64]) -> bool {
        let _ = (i0, j0, out);
        false
    }
}

impl<C: LocalCost + ?Sized> LocalCost for &C {
    fn shape(&self) -> (usize, usize) {
        (**self).shape()
    }
    fn cost(&self, i: usize, j: usize) -> f64 {
        (**self).cost(i, j)
    }
    fn row(&self, i: usize, lo: usize, out: &mut [f64]) {
        (**self).row(i, lo, out)
    }
    fn antidiagonal(&self, i0: usize, j0: usize, out: &mut [f64]) -> bool {
        (**self).antidiagonal(i0, j0, out)
    }
}

/// A cost with its anti-diagonal loop hidden, so that DTW runs by rows: for comparing the two
/// recursions (tests and benchmarks); the result is the same.
#[derive(Debug, Clone, Copy)]
pub struct ByRows<C>(pub C);

impl<C: LocalCost> LocalCost for ByRows<C> {
    fn shape(&self) -> (usize, usize) {
        self.0.shape()
    }
    fn cost(&self, i: usize, j: usize) -> f64 {
        self.0.cost(i, j)
    }
    fn row(&self, i: usize, lo: usize, out: &mut [f64]) {
        self.0.row(i, lo, out)
    }
}

/// A path-dependent cost: the cost of cell `(i, j)` depends on the best path that reaches it.
///
/// DTW keeps one `State` per cell of the current and previous rows: the state of the path
/// ending at the chosen predecessor is passed to [`PathCost::cost`], and [`PathCost::extend`]
/// gives the state of the path once `(i, j)` is appended.
pub trait PathCost: Sync {
    /// What a path carries (for eq. 6, the moment matrix of the pairs matched so far).
    type State: Clone + Send;
    /// `(len A, len B)`.
    fn shape(&self) -> (usize, usize);
    /// The state of the empty path.
    fn initial(&self) -> Self::State;
    /// The cost of cell `(i, j)` when reached with `state`.
    fn cost(&self, state: &Self::State, i: usize, j: usize) -> f64;
    /// The state after appending `(i, j)` to a path with `state`.
    fn extend(&self, state: &Self::State, i: usize, j: usize) -> Self::State;
    /// A lower bound on the cost of any cell reached next from `state` (default 0: costs are
    /// never negative). DTW skips a predecessor whose candidate cannot win even at this bound.
    ///
    /// For eq. 6 the moment matrix only gains rows along a path, so its smallest eigenvalue,
    /// and hence the cost, never decreases: the state's own smallest eigenvalue is a bound.
    fn floor(&self, state: &Self::State) -> f64 {
        let _ = state;
        0.0
    }
}

/// Any [`LocalCost`] seen as a [`PathCost`] with no state (used to test that the path-dependent
/// DTW reduces to the plain one).
#[derive(Debug, Clone, Copy)]
pub struct Stateless<C>(pub C);

impl<C: LocalCost> PathCost for Stateless<C> {
    type State = ();
    fn shape(&self) -> (usize, usize) {
        self.0.shape()
    }
    fn initial(&self) {}
    fn cost(&self, _: &(), i: usize, j: usize) -> f64 {
        self.0.cost(i, j)
    }
    fn extend(&self, _: &(), _: usize, _: usize) {}
}

/// A dense precomputed cost matrix (row-major), itself a [`LocalCost`].
#[derive(Debug, Clone, PartialEq)]
pub struct CostMatrix {
    /// Rows (frames of A).
    pub n: usize,
    /// Columns (frames of B).
    pub m: usize,
    /// `n·m` costs, row-major.
    pub data: Vec<f64>,
}

impl CostMatrix {
    /// Evaluates `cost` on every cell.
    pub fn from_cost(cost: &impl LocalCost) -> Self {
        let (n, m) = cost.shape();
        let mut data = Vec::with_capacity(n * m);
        for i in 0..n {
            for j in 0..m {
                data.push(cost.cost(i, j));
            }
        }
        Self { n, m, data }
    }
}

impl LocalCost for CostMatrix {
    fn shape(&self) -> (usize, usize) {
        (self.n, self.m)
    }
    fn cost(&self, i: usize, j: usize) -> f64 {
        self.data[i * self.m + j]
    }
    fn row(&self, i: usize, lo: usize, out: &mut [f64]) {
        out.copy_from_slice(&self.data[i * self.m + lo..i * self.m + lo + out.len()]);
    }
    fn antidiagonal(&self, i0: usize, j0: usize, out: &mut [f64]) -> bool {
        // A stride of m − 1 through the matrix: a lookup per cell, which is all a stored
        // matrix costs, so the vectorised recursion is the gain.
        for (q, v) in out.iter_mut().enumerate() {
            *v = self.data[(i0 + q) * self.m + j0 - q];
        }
        true
    }
}

/// The sub-frame epipolar cost: for each point, the distance (pixels of B) from B's trajectory
/// over the half-frame interval `[j − ½, j + ½]` (a segment between interpolated positions) to
/// the epipolar line `l = Fᵀã_i` of A's point, zero when the segment crosses the line; the cell
/// cost is the weighted mean over points of its truncated square `min(d², τ²)`.
///
/// Unlike the distance at B's integer frame, this is ~0 at the true correspondence whatever the
/// fractional timing, so an F that fits the motion is not penalised for the frame rate — which is
/// what makes the cost usable to *estimate* F (see [`crate::epipolar`]).
#[derive(Debug, Clone)]
pub struct SegmentEpipolar {
    n: usize,
    m: usize,
    points: usize,
    /// Unit-normal epipolar lines in B of every (frame of A, point); NaN when missing.
    lines: Vec<[f64; 3]>,
    /// Segment ends in B of every (frame of B, point).
    segments: Vec<([f64; 2], [f64; 2])>,
    wa: Vec<f64>,
    wb: Vec<f64>,
    tau2: f64,
    /// With one point per frame, B's segment ends by axis, for [`LocalCost::row`]'s loop
    /// the compiler vectorises (long one-point inputs spend most of their time there).
    single: Option<Box<SegmentLanes>>,
}

/// B's segment ends split by axis (see [`SegmentEpipolar`]).
#[derive(Debug, Clone)]
struct SegmentLanes {
    x0: Vec<f64>,
    y0: Vec<f64>,
    x1: Vec<f64>,
    y1: Vec<f64>,
}

impl SegmentEpipolar {
    /// The cost for `ãᵀ F b̃ = 0` (pixels), truncated at `tau` pixels.
    pub fn new(a: &Sequence, b: &Sequence, f: &Matrix3<f64>, tau: f64) -> Result<Self, CoreError> {
        check_sequences(a, b)?;
        if !(tau.is_finite() && tau > 0.0) {
            return Err(CoreError::InvalidOption(format!("truncation must be > 0, got {tau}")));
        }
        let np = a.n_points();
        let lines = a
            .coords()
            .iter()
            .map(|p| {
                let l = crate::geometry::epipolar_line(f, *p);
                let nrm = l[0].hypot(l[1]);
                if p[0].is_finite() && p[1].is_finite() && nrm > 0.0 {
                    [l[0] / nrm, l[1] / nrm, l[2] / nrm]
                } else {
                    [f64::NAN; 3]
                }
            })
            .collect();
        let m = b.len();
        let mut segments = Vec::with_capacity(m * np);
        for j in 0..m {
            for p in 0..np {
                let lo = (j as f64 - 0.5).max(0.0);
                let hi = (j as f64 + 0.5).min((m - 1) as f64);
                segments.push((b.interpolate(p, lo), b.interpolate(p, hi)));
            }
        }
        let single = (np == 1).then(|| {
            Box::new(SegmentLanes {
                x0: segments.iter().map(|s| s.0[0]).collect(),
                y0: segments.iter().map(|s| s.0[1]).collect(),
                x1: segments.iter().map(|s| s.1[0]).collect(),
                y1: segments.iter().map(|s| s.1[1]).collect(),
            })
        });
        Ok(Self {
            n: a.len(),
            m,
            points: np,
            lines,
            segments,
            wa: a.weights().to_vec(),
            wb: b.weights().to_vec(),
            tau2: tau * tau,
            single,
        })
    }
}

impl LocalCost for SegmentEpipolar {
    fn shape(&self) -> (usize, usize) {
        (self.n, self.m)
    }
    fn cost(&self, i: usize, j: usize) -> f64 {
        let np = self.points;
        let mut s = 0.0;
        let mut wsum = 0.0;
        for p in 0..np {
            let l = self.lines[i * np + p];
            let (s0, s1) = self.segments[j * np + p];
            let d0 = l[0] * s0[0] + l[1] * s0[1] + l[2];
            let d1 = l[0] * s1[0] + l[1] * s1[1] + l[2];
            if !(d0.is_finite() && d1.is_finite()) {
                continue;
            }
            let d = if (d0 <= 0.0) != (d1 <= 0.0) {
                0.0
            } else {
                d0.abs().min(d1.abs())
            };
            let w = self.wa[i * np + p] * self.wb[j * np + p];
            s += w * (d * d).min(self.tau2);
            wsum += w;
        }
        if wsum > 0.0 {
            s / wsum
        } else {
            0.0
        }
    }

    /// With one point, [`Self::cost`]'s arithmetic branch-free over a row (bit for bit the same:
    /// the property test `segment_epipolar_rows_equal_cells` compares them).
    fn row(&self, i: usize, lo: usize, out: &mut [f64]) {
        let Some(s) = &self.single else {
            for (k, v) in out.iter_mut().enumerate() {
                *v = self.cost(i, lo + k);
            }
            return;
        };
        let hi = lo + out.len();
        let l = self.lines[i];
        let wa = self.wa[i];
        let tau2 = self.tau2;
        let lanes = s.x0[lo..hi]
            .iter()
            .zip(&s.y0[lo..hi])
            .zip(s.x1[lo..hi].iter().zip(&s.y1[lo..hi]))
            .zip(&self.wb[lo..hi]);
        for (v, (((&x0, &y0), (&x1, &y1)), &wb)) in out.iter_mut().zip(lanes) {
            let d0 = l[0] * x0 + l[1] * y0 + l[2];
            let d1 = l[0] * x1 + l[1] * y1 + l[2];
            let d = if (d0 <= 0.0) != (d1 <= 0.0) {
                0.0
            } else {
                d0.abs().min(d1.abs())
            };
            let w = wa * wb;
            let c = (w * (d * d).min(tau2)) / w;
            *v = if d0.is_finite() && d1.is_finite() && w > 0.0 {
                c
            } else {
                0.0
            };
        }
    }
}

pub(crate) fn check_sequences(a: &Sequence, b: &Sequence) -> Result<(), CoreError> {
    if a.is_empty() {
        return Err(CoreError::EmptySequence("A"));
    }
    if b.is_empty() {
        return Err(CoreError::EmptySequence("B"));
    }
    if a.n_points() != b.n_points() {
        return Err(CoreError::PointCountMismatch {
            a: a.n_points(),
            b: b.n_points(),
        });
    }
    Ok(())
}

/// Weighted mean of `f(a_p, b_p)` over the points present in both frames (0 when none is).
#[inline]
fn mean_over_points(a: &Sequence, b: &Sequence, i: usize, j: usize, f: impl Fn([f64; 2], [f64; 2]) -> f64) -> f64 {
    let mut s = 0.0;
    let mut wsum = 0.0;
    Sequence::for_each_shared(a, b, i, j, |p, q, w| {
        s += w * f(p, q);
        wsum += w;
    });
    if wsum > 0.0 {
        s / wsum
    } else {
        0.0
    }
}

/// DTW on raw image coordinates: the mean Euclidean distance between corresponding points.
/// Not view-invariant — the paper's failing baseline.
#[derive(Debug, Clone)]
pub struct Euclidean<'a> {
    a: &'a Sequence,
    b: &'a Sequence,
    /// Present when there is one point per frame and no missing value anywhere (the fast paths
    /// apply): A's x and y, and B's in reverse order, so that the anti-diagonal cells
    /// `(i0 + q, j0 − q)` read both contiguously.
    lanes: Option<Box<Lanes>>,
}

/// Coordinates split by axis (see [`Euclidean`]'s anti-diagonal loop).
#[derive(Debug, Clone)]
struct Lanes {
    ax: Vec<f64>,
    ay: Vec<f64>,
    bx_rev: Vec<f64>,
    by_rev: Vec<f64>,
}

impl<'a> Euclidean<'a> {
    /// The cost between two sequences with the same points.
    pub fn new(a: &'a Sequence, b: &'a Sequence) -> Result<Self, CoreError> {
        check_sequences(a, b)?;
        let finite = |s: &Sequence| s.coords().iter().all(|p| p[0].is_finite() && p[1].is_finite());
        let single = a.n_points() == 1 && finite(a) && finite(b);
        let lanes = single.then(|| {
            let axis = |s: &Sequence, k: usize| s.coords().iter().map(|p| p[k]).collect::<Vec<f64>>();
            let reversed = |mut v: Vec<f64>| {
                v.reverse();
                v
            };
            Box::new(Lanes {
                ax: axis(a, 0),
                ay: axis(a, 1),
                bx_rev: reversed(axis(b, 0)),
                by_rev: reversed(axis(b, 1)),
            })
        });
        Ok(Self { a, b, lanes })
    }
}

impl LocalCost for Euclidean<'_> {
    fn shape(&self) -> (usize, usize) {
        (self.a.len(), self.b.len())
    }
    #[inline]
    fn cost(&self, i: usize, j: usize) -> f64 {
        if self.lanes.is_some() {
            // One point: the weighted mean is the distance itself (NaN-free by construction).
            let (p, q) = (self.a.coords()[i], self.b.coords()[j]);
            let (dx, dy) = (p[0] - q[0], p[1] - q[1]);
            return (dx * dx + dy * dy).sqrt();
        }
        mean_over_points(self.a, self.b, i, j, |p, q| {
            let (dx, dy) = (p[0] - q[0], p[1] - q[1]);
            (dx * dx + dy * dy).sqrt()
        })
    }
    fn row(&self, i: usize, lo: usize, out: &mut [f64]) {
        if self.lanes.is_none() {
            for (k, v) in out.iter_mut().enumerate() {
                *v = self.cost(i, lo + k);
            }
            return;
        }
        // One point: a straight loop over B's coordinates (vectorised square roots).
        let p = self.a.coords()[i];
        let bs = &self.b.coords()[lo..lo + out.len()];
        distances(p, bs, out);
    }
    fn antidiagonal(&self, i0: usize, j0: usize, out: &mut [f64]) -> bool {
        let Some(l) = &self.lanes else { return false };
        let len = out.len();
        // Cell (i0 + q, j0 − q) reads B's frame j0 − q, reversed index m − 1 − j0 + q.
        let t0 = l.bx_rev.len() - 1 - j0;
        distances_lanes(
            &l.ax[i0..i0 + len],
            &l.ay[i0..i0 + len],
            &l.bx_rev[t0..t0 + len],
            &l.by_rev[t0..t0 + len],
            out,
        );
        true
    }
}

crate::simd::dispatch! {
    /// `out[q] = ‖(ax, ay)[q] − (bx, by)[q]‖`, the same arithmetic as [`Euclidean::cost`].
    fn distances_lanes(ax: &[f64], ay: &[f64], bx: &[f64], by: &[f64], out: &mut [f64]) => distances_lanes_body
}

#[inline(always)]
fn distances_lanes_body(ax: &[f64], ay: &[f64], bx: &[f64], by: &[f64], out: &mut [f64]) {
    for ((((o, &x), &y), &u), &v) in out.iter_mut().zip(ax).zip(ay).zip(bx).zip(by) {
        let (dx, dy) = (x - u, y - v);
        *o = (dx * dx + dy * dy).sqrt();
    }
}

/// `out[k] = ‖p − bs[k]‖`: the square roots are a third of a Euclidean DTW's time (AVX2's
/// wider square roots measured no faster here: the divider unit is the limit either way).
#[inline(always)]
fn distances(p: [f64; 2], bs: &[[f64; 2]], out: &mut [f64]) {
    for (v, q) in out.iter_mut().zip(bs) {
        let (dx, dy) = (p[0] - q[0], p[1] - q[1]);
        *v = (dx * dx + dy * dy).sqrt();
    }
}

/// The mean Sampson distance (pixels) of the corresponding points to the epipolar geometry of a
/// fixed fundamental matrix (the paper's Table 1 comparison, with `F` from the anchors).
#[derive(Debug, Clone)]
pub struct SampsonCost<'a> {
    a: &'a Sequence,
    b: &'a Sequence,
    f: Matrix3<f64>,
}

impl<'a> SampsonCost<'a> {
    /// The cost for `ãᵀ F b̃ = 0`.
    pub fn new(a: &'a Sequence, b: &'a Sequence, f: Matrix3<f64>) -> Result<Self, CoreError> {
        check_sequences(a, b)?;
        Ok(Self { a, b, f })
    }
}

impl LocalCost for SampsonCost<'_> {
    fn shape(&self) -> (usize, usize) {
        (self.a.len(), self.b.len())
    }
    fn cost(&self, i: usize, j: usize) -> f64 {
        mean_over_points(self.a, self.b, i, j, |p, q| sampson(&self.f, p, q))
    }
}
