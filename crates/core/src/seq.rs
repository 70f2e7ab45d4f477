//! Point sequences: what DTW costs read.

/// A sequence of frames, each with the same `n_points` image points, frame-major.
///
/// Missing values are `NaN`; costs skip a point that is missing in either frame. `weights`
/// holds a per-(frame, point) weight (a tracker's confidence), 1 when absent.
#[derive(Debug, Clone, PartialEq)]
pub struct Sequence {
    n_frames: usize,
    n_points: usize,
    coords: Vec<[f64; 2]>,
    weights: Vec<f64>,
}

impl Sequence {
    /// A sequence from frame-major coordinates (`coords.len() == n_frames * n_points`).
    ///
    /// Returns `None` when the lengths disagree.
    pub fn new(n_points: usize, coords: Vec<[f64; 2]>, weights: Option<Vec<f64>>) -> Option<Self> {
        if n_points == 0 || !coords.len().is_multiple_of(n_points) {
            return None;
        }
        let weights = weights.unwrap_or_else(|| vec![1.0; coords.len()]);
        if weights.len() != coords.len() {
            return None;
        }
        Some(Self {
            n_frames: coords.len() / n_points,
            n_points,
            coords,
            weights,
        })
    }

    /// A single-point sequence.
    pub fn single_point(coords: &[[f64; 2]]) -> Self {
        Self {
            n_frames: coords.len(),
            n_points: 1,
            coords: coords.to_vec(),
            weights: vec![1.0; coords.len()],
        }
    }

    /// Number of frames.
    pub fn len(&self) -> usize {
        self.n_frames
    }

    /// True when there are no frames.
    pub fn is_empty(&self) -> bool {
        self.n_frames == 0
    }

    /// Points per frame.
    pub fn n_points(&self) -> usize {
        self.n_points
    }

    /// The points of frame `f`.
    pub fn frame(&self, f: usize) -> &[[f64; 2]] {
        &self.coords[f * self.n_points..(f + 1) * self.n_points]
    }

    /// The weights of frame `f`.
    pub fn frame_weights(&self, f: usize) -> &[f64] {
        &self.weights[f * self.n_points..(f + 1) * self.n_points]
    }

    /// All coordinates, frame-major.
    pub fn coords(&self) -> &[[f64; 2]] {
        &self.coords
    }

    /// The trajectory of point `p` as (x, y) columns.
    pub fn point_track(&self, p: usize) -> (Vec<f64>, Vec<f64>) {
        (0..self.n_frames)
            .map(|f| {
                let c = self.coords[f * self.n_points + p];
                (c[0], c[1])
            })
            .unzip()
    }

    /// A copy with every coordinate mapped through `f`.
    pub fn map_coords(&self, f: impl Fn([f64; 2]) -> [f64; 2]) -> Self {
        Self {
            coords: self.coords.iter().map(|&c| f(c)).collect(),
            ..self.clone()
        }
    }

    /// A sequence built point by point from per-point (x, y) columns of equal length.
    pub fn from_point_tracks(tracks: &[(Vec<f64>, Vec<f64>)], weights: Option<Vec<f64>>) -> Option<Self> {
        let n_points = tracks.len();
        let n_frames = tracks.first()?.0.len();
        if tracks.iter().any(|(x, y)| x.len() != n_frames || y.len() != n_frames) {
            return None;
        }
        let mut coords = Vec::with_capacity(n_frames * n_points);
        for f in 0..n_frames {
            for (x, y) in tracks {
                coords.push([x[f], y[f]]);
            }
        }
        Self::new(n_points, coords, weights)
    }

    /// Per-(frame, point) weights, frame-major.
    pub fn weights(&self) -> &[f64] {
        &self.weights
    }

    /// Frames `lo..=hi` (clamped to the last frame; `lo` past it gives one frame, the last).
    pub fn slice(&self, lo: usize, hi: usize) -> Sequence {
        let np = self.n_points;
        if self.is_empty() {
            return self.clone();
        }
        let hi = hi.min(self.len() - 1);
        let lo = lo.min(hi);
        Sequence {
            n_frames: hi + 1 - lo,
            n_points: np,
            coords: self.coords[lo * np..(hi + 1) * np].to_vec(),
            weights: self.weights[lo * np..(hi + 1) * np].to_vec(),
        }
    }

    /// Point `p` at fractional frame `t` by Catmull–Rom interpolation (clamped to the ends);
    /// `NaN` when a needed sample is missing.
    pub fn interpolate(&self, p: usize, t: f64) -> [f64; 2] {
        let n = self.n_frames;
        if n == 0 {
            return [f64::NAN; 2];
        }
        if n == 1 {
            return self.coords[p];
        }
        let t = t.clamp(0.0, (n - 1) as f64);
        let k = (t.floor() as usize).min(n - 2);
        let u = t - k as f64;
        let at = |q: isize| self.coords[(q.clamp(0, n as isize - 1) as usize) * self.n_points + p];
        let (p0, p1, p2, p3) = (
            at(k as isize - 1),
            at(k as isize),
            at(k as isize + 1),
            at(k as isize + 2),
        );
        let mut out = [0.0; 2];
        for d in 0..2 {
            // Fall back to linear interpolation when an outer neighbour is missing.
            if !(p0[d].is_finite() && p3[d].is_finite()) {
                out[d] = p1[d] + (p2[d] - p1[d]) * u;
                continue;
            }
            out[d] = 0.5
                * (2.0 * p1[d]
                    + (-p0[d] + p2[d]) * u
                    + (2.0 * p0[d] - 5.0 * p1[d] + 4.0 * p2[d] - p3[d]) * u * u
                    + (-p0[d] + 3.0 * p1[d] - 3.0 * p2[d] + p3[d]) * u * u * u);
        }
        out
    }

    /// Every frame interval's Catmull–Rom coefficients, for many [`Self::interpolate`] calls
    /// at once ([`CatmullRom::eval`] gives the same values bit for bit).
    pub fn catmull_rom(&self) -> CatmullRom {
        let (n, np) = (self.n_frames, self.n_points);
        let pieces = n.saturating_sub(1);
        let mut coef = Vec::with_capacity(pieces * np);
        for k in 0..pieces {
            let at = |q: isize, p: usize| self.coords[(q.clamp(0, n as isize - 1) as usize) * np + p];
            for p in 0..np {
                let (p0, p1, p2, p3) = (
                    at(k as isize - 1, p),
                    at(k as isize, p),
                    at(k as isize + 1, p),
                    at(k as isize + 2, p),
                );
                let mut c = [Piece::Linear([0.0; 2]); 2];
                for d in 0..2 {
                    // The same expressions as `interpolate`, evaluated once.
                    c[d] = if !(p0[d].is_finite() && p3[d].is_finite()) {
                        Piece::Linear([p1[d], p2[d] - p1[d]])
                    } else {
                        Piece::Cubic([
                            2.0 * p1[d],
                            -p0[d] + p2[d],
                            2.0 * p0[d] - 5.0 * p1[d] + 4.0 * p2[d] - p3[d],
                            -p0[d] + 3.0 * p1[d] - 3.0 * p2[d] + p3[d],
                        ])
                    };
                }
                coef.push(c);
            }
        }
        CatmullRom {
            n,
            points: np,
            coef,
            single: if n == 1 { self.coords.clone() } else { Vec::new() },
        }
    }

    /// Calls `f(a_p, b_p, w)` for every point `p` present (finite) in frame `i` of `a` and frame
    /// `j` of `b`, with the product of the two weights: what every cost reads.
    #[inline]
    pub fn for_each_shared(a: &Sequence, b: &Sequence, i: usize, j: usize, mut f: impl FnMut([f64; 2], [f64; 2], f64)) {
        let (pa, pb) = (a.frame(i), b.frame(j));
        let (wa, wb) = (a.frame_weights(i), b.frame_weights(j));
        for k in 0..pa.len() {
            let (p, q) = (pa[k], pb[k]);
            if p[0].is_finite() && p[1].is_finite() && q[0].is_finite() && q[1].is_finite() {
                f(p, q, wa[k] * wb[k]);
            }
        }
    }
}

/// One coordinate of one frame interval of a Catmull–Rom spline.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Piece {
    /// `p1 + Δ·u` (an outer neighbour missing): `[p1, p2 − p1]`.
    Linear([f64; 2]),
    /// `½ (c0 + c1 u + c2 u² + c3 u³)`.
    Cubic([f64; 4]),
}

/// A sequence's Catmull–Rom pieces ([`Sequence::catmull_rom`]): the interpolation's
/// coefficients computed once per frame interval instead of once per call.
#[derive(Debug, Clone)]
pub struct CatmullRom {
    n: usize,
    points: usize,
    coef: Vec<[Piece; 2]>,
    single: Vec<[f64; 2]>,
}

impl CatmullRom {
    /// Where frame time `t` falls: the interval and the fraction `u` within it (as
    /// [`Sequence::interpolate`] clamps and rounds).
    #[inline]
    pub fn locate(&self, t: f64) -> (usize, f64) {
        let t = t.clamp(0.0, (self.n.max(2) - 1) as f64);
        let k = (t.floor() as usize).min(self.n.max(2) - 2);
        (k, t - k as f64)
    }

    /// Point `p` at the place [`Self::locate`] found: [`Sequence::interpolate`]'s value.
    #[inline]
    pub fn eval_at(&self, p: usize, (k, u): (usize, f64)) -> [f64; 2] {
        match self.n {
            0 => [f64::NAN; 2],
            1 => self.single[p],
            _ => {
                let c = &self.coef[k * self.points + p];
                let mut out = [0.0; 2];
                for d in 0..2 {
                    out[d] = match c[d] {
                        Piece::Linear([p1, dp]) => p1 + dp * u,
                        Piece::Cubic([c0, c1, c2, c3]) => 0.5 * (c0 + c1 * u + c2 * u * u + c3 * u * u * u),
                    };
                }
                out
            }
        }
    }

    /// Point `p` at fractional frame `t`: [`Sequence::interpolate`]'s value, bit for bit.
    #[inline]
    pub fn eval(&self, p: usize, t: f64) -> [f64; 2] {
        self.eval_at(p, self.locate(t))
    }
}
