//! The smooth warp inside a band around the DTW path, F refitted from the warp's pairs.
#[allow(unused_imports)]
use super::*;

/// Half-width (frames of B) of the band around the DTW path that [`warp_refine`]
/// searches: DTW's drifts where one point says little are a few frames, rarely ten; the band
/// keeps the cost linear in the length.
pub const WARP_BAND_FRAMES: f64 = 12.0;
/// Below this measured tracker noise (px) [`refine`] keeps the DTW path: clean data pin the
/// timing (DTW's path and the sub-frame mapping are then within a few hundredths of a frame),
/// while the warp's prior then only adds the grid's rounding, and its data term is flattened by
/// the truncation at such small scales. Measured: at σ = 0 the
/// suites' tracks measure below 0.25 px, at σ = 0.5 above 0.45 px. The same with several points
/// per frame: on the quarter-frame grid the warp lost 1–3 points there at 0.5 and 1 px, so it
/// waited for 1.5 px; on the sixteenth-frame grid it gains 0.6–1.8 points of median on `joints5`
/// and `glitches` at 0.5 and 1 px (40 seeds).
pub const WARP_MIN_NOISE_PX: f64 = 0.3;
/// Weight of each anchor against one pair of the warp when F is refitted: the anchors are
/// static and sure, the warp's pairs are many and each a little off in time; measured best of
/// 1, 5, 10 and 20 on the one-point suites.
pub const WARP_ANCHOR_WEIGHT: f64 = 10.0;

/// Back-pointers [`warp_refine`] keeps at most before it halves the warp's grid (4 bytes
/// each: 128 MB). With the default band, the default sixteenth-frame grid fits about 1600
/// frames of A, an eighth about 6400.
pub(crate) const WARP_STATE_BUDGET: usize = 32_000_000;
/// The coarsest grid [`warp_refine`] halves to (quarter frames), then
/// [`crate::warp::MAX_STATES`] decides.
pub(crate) const WARP_MIN_SUBDIVISIONS: usize = 4;

/// A warp with its refitted geometry.
#[derive(Debug, Clone)]
pub struct RefinedWarp {
    /// The time in B of each frame of A (on the warp's grid).
    pub times: Vec<f64>,
    /// The geometry refitted to the anchors and the warp's pairs.
    pub f: Matrix3<f64>,
    /// The warp's energy under the final F.
    pub total: f64,
}

/// The warp of an alignment: [`smooth_warp`] with data cost
/// `D_i(t) = Σ_p w_p min(d_S(a_i^p, b^p(t))², τ²) / 2σ²` (σ the noise, τ = 3σ, B Catmull–Rom interpolated) within `band_frames` of `path` (the default [`WARP_BAND_FRAMES`]; a narrower band, for long inputs, stops there); then F refitted
/// robustly to the anchors (weight [`WARP_ANCHOR_WEIGHT`]) and the warp's pairs, and the warp
/// found again under it. One refit: measured, a second one does not help.
///
/// With `search = Some(σ_a)` (the anchors' noise) F is then searched near the refit by the
/// energy of the warp itself plus the anchors' untruncated term,
/// `E(F) = min_t [Σ_i D_i(t_i) + prior(t)] + Σ_k d_S(a_k, b_k; F)² / 2σ_a²`, the warps kept within
/// [`WARP_SEARCH_BAND_FRAMES`] of the current one on a [`WARP_SEARCH_SUBDIVISIONS`] grid, and
/// the warp found again under the best F. This is for one point per frame: there the
/// alternation of fit and warp stalls (each warp is chosen to fit the current F), while the
/// energy, a negative log-likelihood of F with the warp minimised out, keeps falling towards
/// the true F. Measured on the one-point suites at 1 px: the true F's energy is below the
/// refit's in three cases of four.
// The arguments are the problem (sequences, anchors, start, path) and the model's settings.
#[allow(clippy::too_many_arguments)]
pub fn warp_refine(
    a: &Sequence,
    b: &Sequence,
    anchors: &[Pair],
    f: Matrix3<f64>,
    path: &[(usize, usize)],
    noise_px: f64,
    prior: &WarpPrior,
    model: CameraModel,
    search: Option<f64>,
    band_frames: f64,
) -> Result<RefinedWarp, CoreError> {
    let (n, m) = (a.len(), b.len());
    let top = (m.max(1) - 1) as f64;
    let mut band = vec![(f64::INFINITY, f64::NEG_INFINITY); n];
    for &(i, j) in path {
        band[i].0 = band[i].0.min(j as f64 - band_frames).max(0.0);
        band[i].1 = band[i].1.max(j as f64 + band_frames).min(top);
    }
    if n > 0 {
        band[0].0 = 0.0;
        band[n - 1].1 = top;
    }
    // A coarser grid where the finer one would not fit the memory budget (long sequences).
    let mut prior = *prior;
    while prior.subdivisions > WARP_MIN_SUBDIVISIONS && warp_states(n, m, Some(&band), &prior) > WARP_STATE_BUDGET {
        prior.subdivisions /= 2;
    }
    let prior = &prior;
    let sigma = noise_px.max(MIN_NOISE_PX);
    let (t2, s2) = ((TAU_SCALES * sigma).powi(2), 2.0 * sigma * sigma);
    let fine = GridPositions::new(b, prior.subdivisions);
    let solve_on = |grid: &GridPositions, f: &Matrix3<f64>, band: &[(f64, f64)], prior: &WarpPrior| {
        let cost = grid.epipolar(a, f);
        let data = |i: usize, t: f64| cost.at(i, t, t2) / s2;
        smooth_warp(n, m, Some(band), &data, prior)
    };
    let solve = |f: &Matrix3<f64>, band: &[(f64, f64)], prior: &WarpPrior| solve_on(&fine, f, band, prior);
    let first = solve(&f, &band, prior)?;
    if band_frames < WARP_BAND_FRAMES {
        // A long input's narrow band (see the caller): F was searched on its chunks already,
        // and a refit and second warp over every frame would double the warp's time for a
        // tenth of a point (measured on 100,000 frames: 98.35 against 98.23 % within a frame).
        return Ok(RefinedWarp {
            times: first.times,
            f,
            total: first.total,
        });
    }
    let (pairs, mut weights) = path_pairs(a, b, anchors, &first.times);
    weights[..anchors.len()]
        .iter_mut()
        .for_each(|w| *w *= WARP_ANCHOR_WEIGHT);
    let mut f = fit_fundamental_robust(&pairs, &weights, Some(f), SEARCH_SIGMA_SCALES * sigma, model).0;
    let mut w = solve(&f, &band, prior)?;
    if let Some(anchor_sigma) = search.filter(|_| anchors.len() >= model.min_points()) {
        let coarse = WarpPrior {
            subdivisions: WARP_SEARCH_SUBDIVISIONS,
            ..*prior
        };
        let near = band_around(&w.times, m, WARP_SEARCH_BAND_FRAMES);
        let grid = GridPositions::new(b, coarse.subdivisions);
        let anchor_s2 = 2.0 * anchor_sigma.max(MIN_NOISE_PX).powi(2);
        let energy = |f: &Matrix3<f64>| -> Result<f64, CoreError> {
            let an: f64 = anchors.iter().map(|&(p, q)| sampson(f, p, q).powi(2) / anchor_s2).sum();
            Ok(solve_on(&grid, f, &near, &coarse)?.total + an)
        };
        let searched = search_offsets(
            anchors,
            f,
            WARP_SEARCH_SPREAD * anchor_sigma.max(MIN_NOISE_PX),
            model,
            energy,
        )?;
        if searched != f {
            f = searched;
            w = solve(&f, &band_around(&w.times, m, WARP_BAND_FRAMES), prior)?;
        }
    }
    Ok(RefinedWarp {
        times: w.times,
        f,
        total: w.total,
    })
}

/// B's positions on a warp's grid (`q` per frame), interpolated once: a warp's data cost asks
/// for every grid time, under every F a search tries, and the interpolation was most of a
/// cell's work.
pub(super) struct GridPositions {
    q: usize,
    points: usize,
    /// `(grid time, point)`, row-major; NaN where B's point is missing.
    pos: Vec<[f64; 2]>,
}

impl GridPositions {
    fn new(b: &Sequence, q: usize) -> Self {
        let points = b.n_points();
        let times = (b.len().max(1) - 1) * q + 1;
        let pos = (0..times)
            .flat_map(|k| (0..points).map(move |p| b.interpolate(p, k as f64 / q as f64)))
            .collect();
        Self { q, points, pos }
    }

    /// The Sampson terms' factors under `f`: per (A frame, point) `Fᵀã`, per (grid time,
    /// point) the first two entries of `F b̃`.
    fn epipolar<'a>(&'a self, a: &'a Sequence, f: &Matrix3<f64>) -> GridEpipolar<'a> {
        let lines = a.coords().iter().map(|&p| epipolar_line(f, p)).collect();
        let fb = self
            .pos
            .iter()
            .map(|q| {
                let v = f * nalgebra::Vector3::new(q[0], q[1], 1.0);
                [v[0], v[1]]
            })
            .collect();
        GridEpipolar {
            grid: self,
            a,
            lines,
            fb,
        }
    }
}

/// [`GridPositions`] under one F.
pub(super) struct GridEpipolar<'a> {
    grid: &'a GridPositions,
    a: &'a Sequence,
    lines: Vec<[f64; 3]>,
    fb: Vec<[f64; 2]>,
}

impl GridEpipolar<'_> {
    /// `Σ_p w_p min(d_S², τ²)` of A's frame `i` at grid time `t` of B (`τ² = t2`); missing
    /// points are skipped. The same Sampson distance as [`sampson`], from the stored factors.
    fn at(&self, i: usize, t: f64, t2: f64) -> f64 {
        let np = self.grid.points;
        let k = (t * self.grid.q as f64).round() as usize;
        let w = self.a.frame_weights(i);
        let mut e = 0.0;
        for p in 0..np {
            let (l, q, g) = (self.lines[i * np + p], self.grid.pos[k * np + p], self.fb[k * np + p]);
            let r = l[0] * q[0] + l[1] * q[1] + l[2];
            if !r.is_finite() {
                continue;
            }
            let den = g[0] * g[0] + g[1] * g[1] + l[0] * l[0] + l[1] * l[1];
            let d2 = if den > 0.0 { r * r / den } else { r * r };
            e += w[p] * d2.min(t2);
        }
        e
    }
}

/// Times of B within `half` frames of `times` (both ends included).
pub(super) fn band_around(times: &[f64], m: usize, half: f64) -> Vec<(f64, f64)> {
    let top = (m.max(1) - 1) as f64;
    let n = times.len();
    let mut band: Vec<(f64, f64)> = times
        .iter()
        .map(|&t| ((t - half).max(0.0), (t + half).min(top)))
        .collect();
    if n > 0 {
        band[0].0 = 0.0;
        band[n - 1].1 = top;
    }
    band
}

/// Rounds of [`warp_refine`]'s search.
pub(crate) const WARP_SEARCH_ROUNDS: usize = 10;
/// Hypotheses per round of the search.
pub(crate) const WARP_SEARCH_POPULATION: usize = 16;
/// Hypotheses kept to refit the sampling distribution.
pub(crate) const WARP_SEARCH_ELITE: usize = 4;
/// Starting spread of the anchors' offsets, in anchor noise σ. Measured (40 seeds, one point at
/// 1 px): 0.25–0.5 gain 4–5 points of mean on the curve and 2–3 on a mocap joint; 1.5 gains half
/// as much and 2.5 nothing — the better F is near, and a wide spread mostly pays the anchor term.
pub(crate) const WARP_SEARCH_SPREAD: f64 = 0.35;
/// Half-width (frames) of the band around the current warp the search's warps stay in: a
/// small change of F moves the warp a little.
pub const WARP_SEARCH_BAND_FRAMES: f64 = 6.0;
/// Grid of the search's warps (quarter frames: 1/20 of the states of the final grid); the
/// final warp is found on the prior's own grid.
pub const WARP_SEARCH_SUBDIVISIONS: usize = 4;

/// The cross-entropy search of [`warp_refine`]: each hypothesis moves every anchor's B point
/// along the normal of its epipolar line under `f` (one offset per anchor: with eight anchors
/// exactly F's degrees of freedom, and offset zero reproduces `f` when it fits the anchors) and
/// takes the anchors' fit. The best by `energy` over the rounds, `f` included, is returned.
pub(super) fn search_offsets(
    anchors: &[Pair],
    f: Matrix3<f64>,
    spread0: f64,
    model: CameraModel,
    energy: impl Fn(&Matrix3<f64>) -> Result<f64, CoreError>,
) -> Result<Matrix3<f64>, CoreError> {
    // (A's point, B's point moved onto its line, the line's unit normal in B).
    let mut base: Vec<(Pair, [f64; 2])> = Vec::with_capacity(anchors.len());
    for &(p, q) in anchors {
        let l = epipolar_line(&f, p);
        let norm = l[0].hypot(l[1]);
        if !(norm.is_finite() && norm > 0.0) {
            return Ok(f);
        }
        let nrm = [l[0] / norm, l[1] / norm];
        let d = (l[0] * q[0] + l[1] * q[1] + l[2]) / norm;
        base.push(((p, [q[0] - d * nrm[0], q[1] - d * nrm[1]]), nrm));
    }
    let k = base.len();
    let ones = vec![1.0; k];
    let start = (energy(&f)?, f);
    let settings = CrossEntropy {
        rounds: WARP_SEARCH_ROUNDS,
        population: WARP_SEARCH_POPULATION,
        elite: WARP_SEARCH_ELITE,
        spread: spread0,
        seed: 0x000F_F5E7_5EED,
    };
    settings.minimise(vec![0.0; k], start, |v| {
        let pairs: Vec<Pair> = base
            .iter()
            .zip(v)
            .map(|(&((p, c), nrm), &o)| (p, [c[0] + o * nrm[0], c[1] + o * nrm[1]]))
            .collect();
        let g = model.fit(&pairs, &ones);
        Ok((energy(&g)?, g))
    })
}

/// A DTW path through the rounded times of A's frames (non-decreasing, from `(0, 0)` to
/// `(n−1, m−1)`): the B frames a warp skips between two frames of A go to the nearer of them.
pub fn path_from_times(times: &[f64], m: usize) -> Vec<(usize, usize)> {
    let top = m.max(1) - 1;
    let mut path = Vec::with_capacity(times.len() + m);
    let mut prev = 0usize;
    for (i, &t) in times.iter().enumerate() {
        let j = if i + 1 == times.len() {
            top
        } else {
            (t.round().max(0.0) as usize).clamp(prev, top)
        };
        if i == 0 {
            path.extend((0..=j).map(|j| (0, j)));
        } else {
            // Frames strictly between prev and j: the first half stays on row i − 1.
            let t_prev = times[i - 1];
            let mut x = prev + 1;
            while x < j && (x as f64 - t_prev) < (t - x as f64) {
                path.push((i - 1, x));
                x += 1;
            }
            path.extend((x..=j).map(|x| (i, x)));
            if x > j {
                path.push((i, j));
            }
        }
        prev = j;
    }
    path
}
