//! Alignment with the epipolar geometry refined along the path — beyond the paper.
//!
//! With eight anchors the paper's rank cost is an algebraic epipolar residual with respect to the
//! F of eight noisy points, so its accuracy is that of F. Here F is re-estimated from everything
//! the alignment matches:
//!
//! ```text
//! repeat:  path  = DTW( min(d_S(a_i, b_j; F)², τ²) , penalty λ per non-diagonal step )
//!          pairs = anchors ∪ { (a_i^p, b^p(t_i)) : every point p, t_i the path's time of i }
//!          F     = robust IRLS fit on pairs (Sampson-weighted, Cauchy, then hard 3c cut)
//!          c     = max(c_min, 1.4826 · median d_S over the path's pairs)   (noise scale, px)
//! until the path stops changing; keep the iteration with the lowest objective
//! ```
//!
//! `τ = 3c` truncates the cost so that one bad point cannot veto a match, and `λ = κ c²` is a
//! temporal prior: small against the cost of a real mismatch (so a real pause of B still wins),
//! large enough to stop the path from zig-zagging along noise. B's points at the path's times
//! are Catmull–Rom interpolated, so F is not biased by the half-frame rounding of an integer
//! path. [`subframe_mapping`] then times each frame of A to a fraction of a frame of B.
//!
//! A path often carries little evidence: where a point moves along its epipolar line, or stands
//! still, any timing fits, and DTW's first-order prior lets the path drift. So once F is found
//! (searched with one point, alternated with several) the warp is taken from [`smooth_warp`] (a
//! prior on changes of tempo) inside a band around the DTW path, F is refitted once to the
//! anchors and the warp's pairs, and the warp found again ([`warp_refine`]). Clean tracks
//! (below [`WARP_MIN_NOISE_PX`]) and excerpts keep the DTW path.
use crate::cost::{LocalCost, SegmentEpipolar};
use crate::dtw::{dtw_parallel as dtw, Alignment, DtwOptions, Ends, StepWeights, Window};
use crate::geometry::{epipolar_line, fit_fundamental_robust, sampson, CameraModel, Pair};
use crate::seq::Sequence;
use crate::warp::{smooth_warp, warp_states, WarpPrior};
use crate::CoreError;
use nalgebra::Matrix3;

/// Scale (px) of the first iteration: generous, since the initial F may be poor.
pub const INITIAL_SCALE_PX: f64 = 4.0;
/// Floor of the noise scale: below a fifth of a pixel the residuals are rounding and
/// interpolation, not noise, and a tighter scale only makes the fit brittle.
pub const MIN_SCALE_PX: f64 = 0.05;
/// Floor of the noise estimate used to weigh per-frame times against the smoothness prior: with
/// exact data the residuals are interpolation error, a few hundredths of a pixel.
pub const MIN_NOISE_PX: f64 = 0.05;
/// Truncation of the local cost, in noise scales.
pub const TAU_SCALES: f64 = 3.0;
/// Default temporal prior `κ` in `λ = κ c²` (measured on generated cases; see the README).
pub const DEFAULT_PENALTY: f64 = 0.5;
/// Alternations at most; the path usually stops changing after 3–5.
pub const MAX_ITERATIONS: usize = 12;

/// The search assumes anchors at least this noisy (px) whatever the tracks' noise: anchors are
/// clicked by hand, and precise tracks (a good tracker, 0.3 px) with 1 px anchors made the
/// anchors' eight-point F, unsearched, misalign 90 % of a crawl's frames (measured with
/// `viewsync track --evaluate`). Eight anchors fix F exactly, so their noise cannot be measured.
pub const ANCHOR_NOISE_FLOOR_PX: f64 = 0.5;

/// Glitch threshold of [`reject_glitches`]: this many noise σ, plus [`GLITCH_MARGIN_PX`].
pub const GLITCH_SCALES: f64 = 6.0;
/// Allowance (px) for the running median's lag at sharp turns of the motion.
pub const GLITCH_MARGIN_PX: f64 = 3.0;

/// Marks as missing the samples more than `GLITCH_SCALES·σ + GLITCH_MARGIN_PX` pixels from the
/// running median of their 5-frame neighbourhood (per coordinate): a detector that jumps to
/// another limb for a frame or two. Returns the cleaned sequence and how many were dropped. A
/// median, unlike the linear smoothers, is not pulled by the glitch it should find.
pub fn reject_glitches(seq: &Sequence, sigma_px: f64) -> (Sequence, usize) {
    let thr = GLITCH_SCALES * sigma_px + GLITCH_MARGIN_PX;
    let n = seq.len();
    let np = seq.n_points();
    let mut coords = seq.coords().to_vec();
    let mut dropped = 0;
    for p in 0..np {
        let (x, y) = seq.point_track(p);
        let med = |c: &[f64], i: usize| -> f64 {
            let lo = i.saturating_sub(2);
            let hi = (i + 2).min(n - 1);
            let mut w: Vec<f64> = c[lo..=hi].iter().copied().filter(|v| v.is_finite()).collect();
            w.sort_by(f64::total_cmp);
            if w.len() < 3 {
                f64::NAN
            } else {
                w[w.len() / 2]
            }
        };
        for i in 0..n {
            let (mx, my) = (med(&x, i), med(&y, i));
            if x[i].is_finite() && mx.is_finite() && my.is_finite() && (x[i] - mx).hypot(y[i] - my) > thr {
                coords[i * np + p] = [f64::NAN; 2];
                dropped += 1;
            }
        }
    }
    let out = Sequence::new(np, coords, Some(seq.weights().to_vec())).expect("same shape");
    (out, dropped)
}

/// Savitzky–Golay smoothing (quadratic/cubic) of every point's coordinates over `2h+1` frames:
/// `c_j = 3(3h² + 3h − 1 − 5j²) / ((2h+3)(2h+1)(2h−1))`. The window shrinks symmetrically near
/// the ends (down to 5 frames; the two end frames stay as they are), and a window with a missing
/// value leaves the sample as it is. Cubic motion passes unchanged; white noise keeps
/// `c_0 = 3(3h²+3h−1)/((2h+3)(2h+1)(2h−1))` of its variance (1/3 for `h = 3`).
pub fn savitzky_golay(seq: &Sequence, h: usize) -> Sequence {
    let coef = |h: usize, j: usize| {
        let (hf, jf) = (h as f64, j as f64);
        3.0 * (3.0 * hf * hf + 3.0 * hf - 1.0 - 5.0 * jf * jf)
            / ((2.0 * hf + 3.0) * (2.0 * hf + 1.0) * (2.0 * hf - 1.0))
    };
    let n = seq.len();
    let tracks: Vec<(Vec<f64>, Vec<f64>)> = (0..seq.n_points())
        .map(|p| {
            let (x, y) = seq.point_track(p);
            let smooth = |c: &[f64]| -> Vec<f64> {
                (0..n)
                    .map(|i| {
                        let hh = h.min(i).min(n - 1 - i);
                        if hh < 2 || !c[i - hh..=i + hh].iter().all(|v| v.is_finite()) {
                            return c[i];
                        }
                        (0..=2 * hh).map(|k| c[i - hh + k] * coef(hh, k.abs_diff(hh))).sum()
                    })
                    .collect()
            };
            (smooth(&x), smooth(&y))
        })
        .collect();
    Sequence::from_point_tracks(&tracks, Some(seq.weights().to_vec())).expect("same shape")
}

/// Savitzky–Golay cubic smoothing over 7 frames, centre coefficients (×1/21).
const SG7: [f64; 7] = [-2.0, 3.0, 6.0, 7.0, 6.0, 3.0, -2.0];

/// The tracker noise σ (px) of a sequence, from the data alone: the residual of each coordinate
/// from a 7-frame cubic Savitzky–Golay fit has standard deviation `σ·√(1 − 7/21)` for smooth
/// motion; the estimate is the MAD of all residuals so scaled. Motion that is not locally cubic
/// (impacts, very fast limbs) inflates it a little.
pub fn track_noise(seq: &Sequence) -> f64 {
    let mut r = Vec::new();
    for p in 0..seq.n_points() {
        let (x, y) = seq.point_track(p);
        for c in [x, y] {
            for i in 3..c.len().saturating_sub(3) {
                let w = &c[i - 3..=i + 3];
                if w.iter().all(|v| v.is_finite()) {
                    let fit: f64 = w.iter().zip(SG7).map(|(v, k)| v * k).sum::<f64>() / 21.0;
                    r.push((c[i] - fit).abs());
                }
            }
        }
    }
    1.4826 * median(r) / (1.0f64 - 7.0 / 21.0).sqrt()
}

/// Starting spread of the search, in units of the measured tracker noise: anchors are taken to
/// be about as noisy as the tracks, and the search should reach a little beyond.
pub const SEARCH_SIGMA_SCALES: f64 = 1.5;

/// A small deterministic generator (SplitMix64) for the search: the core has no `rand`
/// dependency, and results must be reproducible.
struct SplitMix(u64);

impl SplitMix {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    fn uniform(&mut self) -> f64 {
        ((self.next_u64() >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }
    /// Standard normal (Box–Muller).
    fn normal(&mut self) -> f64 {
        let (u, v) = (self.uniform(), self.uniform());
        (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
    }
}

/// The joint objective of a geometry: the best DTW total under the truncated Sampson cost
/// (with the temporal prior) plus the anchors' truncated squared Sampson distances — the
/// trajectory and the anchors both measure F.
fn joint_objective(
    a: &Sequence,
    b: &Sequence,
    anchors: &[([f64; 2], [f64; 2])],
    f: &Matrix3<f64>,
    dopts: &DtwOptions,
    tau: f64,
) -> Result<(f64, Alignment), CoreError> {
    let al = dtw(&SegmentEpipolar::new(a, b, f, tau)?, dopts)?;
    let t2 = tau * tau;
    let an: f64 = anchors.iter().map(|&(p, q)| sampson(f, p, q).powi(2).min(t2)).sum();
    Ok((al.total + an, al))
}

/// Rounds of the cross-entropy search.
pub const SEARCH_ROUNDS: usize = 20;
/// Hypotheses per round.
pub const SEARCH_POPULATION: usize = 48;
/// Hypotheses kept to refit the sampling distribution each round.
pub const SEARCH_ELITE: usize = 8;

/// Searches F near the anchors' estimate by the cross-entropy method over anchor positions:
/// each hypothesis is the eight-point F of the anchors moved by Gaussian noise (per-coordinate
/// mean and spread), the best [`SEARCH_ELITE`] of each round by `joint_objective` refit the
/// distribution. Starting spread `sigma0` (px) should be about the anchors' noise. With one point
/// per frame this is what moves F towards the trajectory's evidence: alternating path and fit
/// stalls there, since each path is chosen to fit the current F; a population copes with the
/// many local minima of the objective where a single local search does not.
// The arguments are the problem (sequences, anchors, start) and the objective's settings; a
// struct for them would be used once.
#[allow(clippy::too_many_arguments)]
pub fn search_geometry(
    a: &Sequence,
    b: &Sequence,
    anchors: &[([f64; 2], [f64; 2])],
    f0: Matrix3<f64>,
    dopts: &DtwOptions,
    tau: f64,
    sigma0: f64,
    model: CameraModel,
) -> Result<Matrix3<f64>, CoreError> {
    let ones = vec![1.0; anchors.len()];
    let k = anchors.len();
    let flat: Vec<f64> = anchors.iter().flat_map(|&(p, q)| [p[0], p[1], q[0], q[1]]).collect();
    let start = (joint_objective(a, b, anchors, &f0, dopts, tau)?.0, f0);
    let settings = CrossEntropy {
        rounds: SEARCH_ROUNDS,
        population: SEARCH_POPULATION,
        elite: SEARCH_ELITE,
        spread: sigma0,
        seed: 0x5EED_F00D,
    };
    settings.minimise(flat, start, |v| {
        let moved: Vec<Pair> = (0..k)
            .map(|i| ([v[4 * i], v[4 * i + 1]], [v[4 * i + 2], v[4 * i + 3]]))
            .collect();
        let f = model.fit(&moved, &ones);
        Ok((joint_objective(a, b, anchors, &f, dopts, tau)?.0, f))
    })
}

/// The cross-entropy method both geometry searches use: each round samples `population`
/// hypotheses from independent Gaussians (per-coordinate mean and spread), and the best `elite`
/// refit them; the best hypothesis over all rounds, the start included, wins.
struct CrossEntropy {
    rounds: usize,
    population: usize,
    elite: usize,
    /// Starting spread of every coordinate.
    spread: f64,
    seed: u64,
}

impl CrossEntropy {
    /// Minimises `eval` (a vector to its objective and geometry) from `mean`; `start` is the
    /// incumbent.
    fn minimise(
        &self,
        mut mean: Vec<f64>,
        start: (f64, Matrix3<f64>),
        mut eval: impl FnMut(&[f64]) -> Result<(f64, Matrix3<f64>), CoreError>,
    ) -> Result<Matrix3<f64>, CoreError> {
        let mut rng = SplitMix(self.seed);
        let mut spread = vec![self.spread; mean.len()];
        let mut best = start;
        for _ in 0..self.rounds {
            let mut pop: Vec<(f64, Vec<f64>, Matrix3<f64>)> = Vec::with_capacity(self.population);
            for _ in 0..self.population {
                let v: Vec<f64> = mean.iter().zip(&spread).map(|(m, s)| m + s * rng.normal()).collect();
                let (j, f) = eval(&v)?;
                pop.push((j, v, f));
            }
            pop.sort_by(|x, y| x.0.total_cmp(&y.0));
            if pop.first().is_some_and(|p| p.0 < best.0) {
                best = (pop[0].0, pop[0].2);
            }
            let elite = &pop[..self.elite.min(pop.len())];
            if elite.is_empty() {
                break;
            }
            for d in 0..mean.len() {
                let mu = elite.iter().map(|e| e.1[d]).sum::<f64>() / elite.len() as f64;
                let var = elite.iter().map(|e| (e.1[d] - mu).powi(2)).sum::<f64>() / elite.len() as f64;
                mean[d] = mu;
                // A floor keeps the search alive; 5% of the start is below any useful resolution.
                spread[d] = var.sqrt().max(0.05 * self.spread);
            }
        }
        Ok(best.1)
    }
}

/// Options of the refinement.
#[derive(Debug, Clone, PartialEq)]
pub struct RefineOptions {
    /// The temporal prior `κ` (penalty per non-diagonal step = `κ c²`).
    pub penalty: f64,
    /// Alternations at most.
    pub max_iterations: usize,
    /// DTW window (full when `None`).
    pub window: Option<Window>,
    /// Search F near the anchors' estimate first ([`search_geometry`]).
    pub search: bool,
    /// Alternate path and fit only with at least this many points per frame.
    pub min_points_to_refit: usize,
    /// Where paths start and end (an excerpt search when not fixed).
    pub ends: Ends,
    /// The camera model of the geometry.
    pub model: CameraModel,
    /// The tracks' noise σ (px) when known (e.g. measured before smoothing them); estimated with
    /// [`track_noise`] otherwise.
    pub noise_px: Option<f64>,
    /// The anchors' noise σ (px) when it differs from the tracks' (the tracks were smoothed,
    /// the anchors not); `noise_px` otherwise. It weighs the anchors in [`warp_refine`]'s search.
    pub anchor_noise_px: Option<f64>,
    /// With fixed ends and noisy tracks ([`WARP_MIN_NOISE_PX`]),
    /// the warp prior of [`warp_refine`] (`None`: keep the DTW path).
    pub warp: Option<WarpPrior>,
}

impl Default for RefineOptions {
    fn default() -> Self {
        Self {
            penalty: DEFAULT_PENALTY,
            max_iterations: MAX_ITERATIONS,
            window: None,
            search: true,
            min_points_to_refit: 2,
            noise_px: None,
            anchor_noise_px: None,
            ends: Ends::Fixed,
            model: CameraModel::Perspective,
            warp: Some(WarpPrior::default()),
        }
    }
}

/// The result of a refinement.
#[derive(Debug, Clone)]
pub struct Refined {
    /// The final path (local costs are the truncated squared Sampson distances).
    pub alignment: Alignment,
    /// The final fundamental matrix (pixels; `ãᵀ F b̃ = 0`).
    pub f: Matrix3<f64>,
    /// The final noise scale `c`, px (residuals at the path's interpolated times).
    pub scale_px: f64,
    /// The scale of the DTW cost (residuals at integer frames), px; its truncation is 3× this.
    pub cell_scale_px: f64,
    /// Fraction of the path's point pairs within `3c` of their epipolar line.
    pub inlier_ratio: f64,
    /// Alternations done.
    pub iterations: usize,
    /// Mean truncated squared Sampson distance over the path's pairs and the anchors (τ fixed by
    /// the caller through `objective_tau`): what candidate starts are compared by.
    pub objective: f64,
    /// The sub-frame mapping: for each frame of A, its time in B.
    pub times: Vec<f64>,
}

/// Per frame of A, the mean frame of B over the path's cells (fractional where A waits); `NaN`
/// for frames the path does not reach (outside an excerpt).
pub fn path_times(path: &[(usize, usize)], n: usize) -> Vec<f64> {
    let mut sum = vec![0.0; n];
    let mut cnt = vec![0.0; n];
    for &(i, j) in path {
        sum[i] += j as f64;
        cnt[i] += 1.0;
    }
    sum.iter()
        .zip(&cnt)
        .map(|(s, c)| if *c > 0.0 { s / c } else { f64::NAN })
        .collect()
}

/// The correspondences a path implies: anchors (weight 1 each) and every point present at each
/// frame `i` of A with B interpolated at `times[i]` (weighted by confidence).
fn path_pairs(a: &Sequence, b: &Sequence, anchors: &[([f64; 2], [f64; 2])], times: &[f64]) -> (Vec<Pair>, Vec<f64>) {
    let mut pairs: Vec<([f64; 2], [f64; 2])> = anchors.to_vec();
    let mut prior = vec![1.0; anchors.len()];
    for (i, &t) in times.iter().enumerate() {
        if !t.is_finite() {
            continue;
        }
        let j = (t.round() as usize).min(b.len() - 1);
        for p in 0..a.n_points() {
            let pa = a.frame(i)[p];
            let pb = b.interpolate(p, t);
            if pa[0].is_finite() && pa[1].is_finite() && pb[0].is_finite() && pb[1].is_finite() {
                pairs.push((pa, pb));
                prior.push(a.frame_weights(i)[p] * b.frame_weights(j)[p]);
            }
        }
    }
    (pairs, prior)
}

fn median(mut v: Vec<f64>) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Alternates path and geometry from `init` (see the module docs). `a`, `b` and `anchors` are
/// in pixels. `objective_tau` (px) fixes the truncation of the returned objective so that
/// refinements from different starts compare.
pub fn refine(
    a: &Sequence,
    b: &Sequence,
    anchors: &[([f64; 2], [f64; 2])],
    init: Matrix3<f64>,
    opts: &RefineOptions,
    objective_tau: f64,
) -> Result<Refined, CoreError> {
    let (n, m) = (a.len(), b.len());
    let window = match &opts.window {
        Some(w) => w.clone(),
        None => Window::full(n, m)?,
    };
    let mut f = init;
    let dtw_opts = |penalty: f64| DtwOptions {
        window: window.clone(),
        weights: StepWeights {
            penalty,
            ..StepWeights::default()
        },
        ends: opts.ends,
    };
    // Two scales: `cell` for the DTW cost (residuals at integer frames, which include up to half
    // a frame of motion) and `scale` for the fit (residuals at interpolated times: the noise).
    // A first pass without the prior measures `cell`.
    let first = dtw(
        &SegmentEpipolar::new(a, b, &f, TAU_SCALES * INITIAL_SCALE_PX)?,
        &dtw_opts(0.0),
    )?;
    let mut cell = (1.4826 * median(first.costs.iter().map(|c| c.sqrt()).collect())).max(MIN_SCALE_PX);
    let noise = opts
        .noise_px
        .unwrap_or_else(|| (0.5 * (track_noise(a).powi(2) + track_noise(b).powi(2))).sqrt());
    let mut scale = noise.max(MIN_NOISE_PX);
    if opts.search && !anchors.is_empty() {
        f = search_geometry(
            a,
            b,
            anchors,
            f,
            &dtw_opts(opts.penalty * cell * cell),
            TAU_SCALES * cell,
            SEARCH_SIGMA_SCALES * noise.max(ANCHOR_NOISE_FLOOR_PX),
            opts.model,
        )?;
    }
    // Alternation needs several points per frame: with one, each path fits the current F and the
    // refit only confirms it (while the half-frame timing errors of the path bias it).
    let alternate = a.n_points() >= opts.min_points_to_refit;
    let mut last: Option<Alignment> = None;
    // The best (path, refitted F, scales) by the objective so far: alternation is not a descent
    // on any one objective, and on a hard case it can walk away from a good path (the scale
    // grows, the truncation widens, F follows the wider path). Measured: an excerpt at 1 px
    // found at the right place in two iterations, then drifted ten frames off in ten more.
    let mut best: Option<(f64, Alignment, Matrix3<f64>, f64, f64)> = None;
    let t2_objective = objective_tau * objective_tau;
    let mut iterations = 0;
    for it in 0..opts.max_iterations.max(1) {
        iterations += 1;
        let cost = SegmentEpipolar::new(a, b, &f, TAU_SCALES * cell)?;
        let al = dtw(&cost, &dtw_opts(opts.penalty * cell * cell))?;
        if !alternate {
            last = Some(al);
            break;
        }
        cell = (1.4826 * median(al.costs.iter().map(|c| c.sqrt()).collect())).max(MIN_SCALE_PX);
        let times = subframe_mapping(a, b, &f, &path_times(&al.path, n), TAU_SCALES * cell.max(scale), scale);
        let (pairs, prior) = path_pairs(a, b, anchors, &times);
        if pairs.iter().zip(&prior).filter(|(_, &w)| w > 0.0).count() < opts.model.min_points() {
            return Err(CoreError::InvalidOption(format!(
                "fewer than {} usable correspondences to estimate the epipolar geometry",
                opts.model.min_points()
            )));
        }
        let (f_new, d) = fit_fundamental_robust(&pairs, &prior, Some(f), scale.max(cell), opts.model);
        scale = (1.4826 * median(d[anchors.len()..].to_vec())).max(MIN_NOISE_PX);
        f = f_new;
        let objective = d.iter().map(|x| (x * x).min(t2_objective)).sum::<f64>() / d.len().max(1) as f64;
        if best.as_ref().is_none_or(|b| objective < b.0) {
            best = Some((objective, al.clone(), f, cell, scale));
        }
        let same = it > 0 && last.as_ref().is_some_and(|l| l.path == al.path);
        last = Some(al);
        if same {
            break;
        }
    }
    if let Some((_, b_al, b_f, b_cell, b_scale)) = best {
        last = Some(b_al);
        f = b_f;
        cell = b_cell;
        scale = b_scale;
    }
    let mut al = last.expect("at least one iteration");
    let mut guess = path_times(&al.path, n);
    let mut warped = false;
    let warp = opts
        .warp
        .as_ref()
        .filter(|_| opts.ends == Ends::Fixed && noise >= WARP_MIN_NOISE_PX);
    if let Some(prior) = warp {
        // The warp's noise scale: with one point the tracks as given, so the measured noise;
        // with several the caller smoothed them, and the alternation's residual scales measure
        // what is left (the larger of the two: the cell scale includes the timing error).
        let sigma = if alternate { scale.max(cell) } else { noise };
        // With one point the warp's energy is what measures F against the trajectory (the
        // alternation stalls there); with several the alternation has done it.
        let search = (!alternate).then(|| opts.anchor_noise_px.unwrap_or(noise));
        match warp_refine(a, b, anchors, f, &al.path, sigma, prior, opts.model, search) {
            Ok(w) => {
                f = w.f;
                al = Alignment {
                    path: path_from_times(&w.times, m),
                    costs: Vec::new(),
                    total: w.total,
                };
                guess = w.times;
                warped = true;
            }
            // Too long for the warp's back-pointers: DTW's path (linear memory) stands.
            Err(CoreError::TooLarge(_)) => {}
            Err(e) => return Err(e),
        }
    }
    // The sub-frame mapping: the warp's own times where it ran (a sixteenth of a frame, and a
    // prior on tempo that the per-frame minima and their smoother lack; measured on 40 seeds,
    // mapping MAE 0.49 → 0.44 frames on the curve at 1 px, 0.61 → 0.50 on a mocap joint,
    // 0.27 → 0.20 on 5 joints), else each frame's Sampson minimum near DTW's path, smoothed.
    let times = if warped {
        guess
    } else {
        subframe_mapping(a, b, &f, &guess, TAU_SCALES * cell.max(scale), scale)
    };
    // Final statistics with the final F.
    let (pairs, _) = path_pairs(a, b, anchors, &times);
    let d: Vec<f64> = pairs.iter().map(|&(p, q)| sampson(&f, p, q)).collect();
    let path_d = &d[anchors.len()..];
    let inliers = path_d.iter().filter(|&&x| x <= TAU_SCALES * scale).count();
    let t2 = objective_tau * objective_tau;
    let objective = d.iter().map(|x| (x * x).min(t2)).sum::<f64>() / d.len().max(1) as f64;
    // Local costs under the final F, for the output file.
    let cost = SegmentEpipolar::new(a, b, &f, TAU_SCALES * cell)?;
    let costs = al.path.iter().map(|&(i, j)| cost.cost(i, j)).collect();
    Ok(Refined {
        alignment: Alignment { costs, ..al },
        f,
        scale_px: scale,
        cell_scale_px: cell,
        inlier_ratio: inliers as f64 / path_d.len().max(1) as f64,
        iterations,
        objective,
        times,
    })
}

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
pub const WARP_STATE_BUDGET: usize = 32_000_000;
/// The coarsest grid [`warp_refine`] halves to (quarter frames), then
/// [`crate::warp::MAX_STATES`] decides.
pub const WARP_MIN_SUBDIVISIONS: usize = 4;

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
/// `D_i(t) = Σ_p w_p min(d_S(a_i^p, b^p(t))², τ²) / 2σ²` (σ the noise, τ = 3σ, B Catmull–Rom interpolated) within [`WARP_BAND_FRAMES`] of `path`; then F refitted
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
) -> Result<RefinedWarp, CoreError> {
    let (n, m) = (a.len(), b.len());
    let top = (m.max(1) - 1) as f64;
    let mut band = vec![(f64::INFINITY, f64::NEG_INFINITY); n];
    for &(i, j) in path {
        band[i].0 = band[i].0.min(j as f64 - WARP_BAND_FRAMES).max(0.0);
        band[i].1 = band[i].1.max(j as f64 + WARP_BAND_FRAMES).min(top);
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
struct GridPositions {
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
struct GridEpipolar<'a> {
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
fn band_around(times: &[f64], m: usize, half: f64) -> Vec<(f64, f64)> {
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
pub const WARP_SEARCH_ROUNDS: usize = 10;
/// Hypotheses per round of the search.
pub const WARP_SEARCH_POPULATION: usize = 16;
/// Hypotheses kept to refit the sampling distribution.
pub const WARP_SEARCH_ELITE: usize = 4;
/// Starting spread of the anchors' offsets, in anchor noise σ. Measured (40 seeds, one point at
/// 1 px): 0.25–0.5 gain 4–5 points of mean on the curve and 2–3 on a mocap joint; 1.5 gains half
/// as much and 2.5 nothing — the better F is near, and a wide spread mostly pays the anchor term.
pub const WARP_SEARCH_SPREAD: f64 = 0.35;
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
fn search_offsets(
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

/// Sub-frame step of the search for the best B time around a guess.
const SUBFRAME_STEP: f64 = 0.05;
/// Half-width (frames of B) of that search.
const SUBFRAME_RADIUS: f64 = 1.5;

/// Per frame `i` of A, the time `t̂_i` of B within ±1.5 frames of `times[i]` minimising
/// `E_i(t) = Σ_p w_p min(d_S(a_i^p, b^p(t))², τ²)` (B Catmull–Rom interpolated), refined by a
/// parabola through the best sample and its neighbours, and the curvature `E_i''(t̂_i)`: how
/// sharply frame `i` pins its time (0 for a point that does not move).
///
/// `times[k]` is the guess for frame `first + k` of A.
pub fn subframe_estimates(
    a: &Sequence,
    b: &Sequence,
    f: &Matrix3<f64>,
    times: &[f64],
    tau: f64,
    first: usize,
) -> Vec<(f64, f64)> {
    let m = b.len();
    let top = (m.max(1) - 1) as f64;
    let t2 = tau * tau;
    let energy = |i: usize, t: f64| -> f64 {
        let mut s = 0.0;
        let mut w = 0.0;
        for p in 0..a.n_points() {
            let pa = a.frame(i)[p];
            let pb = b.interpolate(p, t);
            if pa[0].is_finite() && pa[1].is_finite() && pb[0].is_finite() && pb[1].is_finite() {
                let d = sampson(f, pa, pb);
                let wp = a.frame_weights(i)[p];
                s += wp * (d * d).min(t2);
                w += wp;
            }
        }
        if w > 0.0 {
            s / w
        } else {
            f64::INFINITY
        }
    };
    times
        .iter()
        .enumerate()
        .map(|(k, &t0)| {
            let i = first + k;
            let lo = (t0 - SUBFRAME_RADIUS).max(0.0);
            let hi = (t0 + SUBFRAME_RADIUS).min(top);
            let steps = (((hi - lo) / SUBFRAME_STEP).ceil() as usize).max(2);
            let h = (hi - lo) / steps as f64;
            let samples: Vec<f64> = (0..=steps).map(|k| energy(i, lo + h * k as f64)).collect();
            let k = (0..samples.len())
                .min_by(|&x, &y| samples[x].total_cmp(&samples[y]))
                .unwrap_or(0);
            if !samples[k].is_finite() || h <= 0.0 {
                return (t0, 0.0);
            }
            let tk = lo + h * k as f64;
            // Curvature over a one-frame baseline: E at ±½ frame around the minimum.
            let (e0, e1, e2) = (
                energy(i, (tk - 0.5).max(0.0)),
                samples[k],
                energy(i, (tk + 0.5).min(top)),
            );
            // A neighbour without a usable pair (B's point missing there) says nothing about
            // the curvature or the vertex: the estimate then stands alone with no weight.
            let curv = if e0.is_finite() && e2.is_finite() {
                ((e0 - 2.0 * e1 + e2) / 0.25).max(0.0)
            } else {
                0.0
            };
            if k > 0 && k + 1 < samples.len() && samples[k - 1].is_finite() && samples[k + 1].is_finite() {
                let (s0, s1, s2) = (samples[k - 1], samples[k], samples[k + 1]);
                let den = s0 - 2.0 * s1 + s2;
                if den > 0.0 {
                    return ((tk + 0.5 * h * (s0 - s2) / den).clamp(lo, hi), curv);
                }
            }
            (tk, curv)
        })
        .collect()
}

/// Weight of the smoothness term of [`smooth_mapping`] (per frame², against inverse variances
/// of the per-frame times): enough to carry a slow stretch (a foot in stance) on its neighbours,
/// small enough to keep the corners of a real pause within a frame or two.
pub const SMOOTHING: f64 = 10.0;

/// The sub-frame mapping: per-frame estimates ([`subframe_estimates`]) fused by a Whittaker
/// smoother, `min Σ w_i (t_i − t̂_i)² + λ Σ (t_{i+1} − 2t_i + t_{i−1})²` with `w_i` the
/// inverse variances `E_i'' / 2σ²` of the estimates and `λ` the smoothing — a penalty on changes
/// of speed, not on speed, so any constant tempo is free — then made non-decreasing and clamped
/// to B's span. Noise-free estimates (σ → 0) are kept as they are.
pub fn smooth_mapping(est: &[(f64, f64)], m: usize, smoothing: f64, sigma_px: f64) -> Vec<f64> {
    let n = est.len();
    let top = (m.max(1) - 1) as f64;
    if n < 3 {
        return isotonic(&est.iter().map(|e| e.0).collect::<Vec<_>>());
    }
    // Inverse variances: E_i'' ≈ 2·Σ v⊥² while var(t̂_i) ≈ 2σ² / E_i''.
    let s2 = (sigma_px * sigma_px).max(1e-12);
    let w: Vec<f64> = est.iter().map(|e| e.1 / (2.0 * s2) + 1e-6).collect();
    let lambda = smoothing;
    // Banded system A t = W t̂, A = W + λ DᵀD (pentadiagonal, symmetric positive definite).
    let mut d0 = w.clone();
    let mut d1 = vec![0.0; n];
    let mut d2 = vec![0.0; n];
    for k in 0..n - 2 {
        // Row k of D: [1, -2, 1] at columns k, k+1, k+2.
        let c = [1.0, -2.0, 1.0];
        for x in 0..3 {
            for y in x..3 {
                let v = lambda * c[x] * c[y];
                match y - x {
                    0 => d0[k + x] += v,
                    1 => d1[k + x] += v,
                    _ => d2[k + x] += v,
                }
            }
        }
    }
    let rhs: Vec<f64> = (0..n).map(|i| w[i] * est[i].0).collect();
    let t = solve_pentadiagonal(&d0, &d1, &d2, &rhs);
    isotonic(&t).into_iter().map(|v| v.clamp(0.0, top)).collect()
}

/// Solves a symmetric positive definite pentadiagonal system by banded LDLᵀ
/// (`d0` diagonal, `d1`/`d2` the first and second super-diagonals).
fn solve_pentadiagonal(d0: &[f64], d1: &[f64], d2: &[f64], b: &[f64]) -> Vec<f64> {
    let n = d0.len();
    let mut dd = vec![0.0; n];
    let mut l1 = vec![0.0; n];
    let mut l2 = vec![0.0; n];
    for i in 0..n {
        let mut v = d0[i];
        if i >= 1 {
            v -= l1[i - 1] * l1[i - 1] * dd[i - 1];
        }
        if i >= 2 {
            v -= l2[i - 2] * l2[i - 2] * dd[i - 2];
        }
        dd[i] = v;
        if i + 1 < n {
            let mut u = d1[i];
            if i >= 1 {
                u -= l1[i - 1] * l2[i - 1] * dd[i - 1];
            }
            l1[i] = u / v;
        }
        if i + 2 < n {
            l2[i] = d2[i] / v;
        }
    }
    let mut y = b.to_vec();
    for i in 0..n {
        if i >= 1 {
            y[i] -= l1[i - 1] * y[i - 1];
        }
        if i >= 2 {
            y[i] -= l2[i - 2] * y[i - 2];
        }
    }
    for i in 0..n {
        y[i] /= dd[i];
    }
    for i in (0..n).rev() {
        if i + 1 < n {
            y[i] -= l1[i] * y[i + 1];
        }
        if i + 2 < n {
            y[i] -= l2[i] * y[i + 2];
        }
    }
    y
}

/// The sub-frame mapping from a path: estimates around the path's times, smoothed.
/// Frames of A outside the path (`NaN` in `times`) stay `NaN`.
pub fn subframe_mapping(
    a: &Sequence,
    b: &Sequence,
    f: &Matrix3<f64>,
    times: &[f64],
    tau: f64,
    sigma_px: f64,
) -> Vec<f64> {
    let covered: Vec<usize> = (0..times.len()).filter(|&i| times[i].is_finite()).collect();
    let mut out = vec![f64::NAN; times.len()];
    let (Some(&lo), Some(&hi)) = (covered.first(), covered.last()) else {
        return out;
    };
    // The covered frames are contiguous (a path visits every row between its ends).
    let est = subframe_estimates(a, b, f, &times[lo..=hi], tau, lo);
    let t = smooth_mapping(&est, b.len(), SMOOTHING, sigma_px);
    out[lo..=hi].copy_from_slice(&t);
    out
}

/// Least-squares non-decreasing fit (pool-adjacent-violators).
pub fn isotonic(y: &[f64]) -> Vec<f64> {
    let mut blocks: Vec<(f64, usize)> = Vec::with_capacity(y.len());
    for &v in y {
        blocks.push((v, 1));
        while blocks.len() > 1 {
            let (v2, n2) = blocks[blocks.len() - 1];
            let (v1, n1) = blocks[blocks.len() - 2];
            if v1 <= v2 {
                break;
            }
            blocks.pop();
            let last = blocks.len() - 1;
            blocks[last] = ((v1 * n1 as f64 + v2 * n2 as f64) / (n1 + n2) as f64, n1 + n2);
        }
    }
    blocks
        .into_iter()
        .flat_map(|(v, n)| std::iter::repeat_n(v, n))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn whittaker_smoother_solves_its_system() {
        // No smoothing: the estimates come back. A line is kept exactly for any smoothing.
        let est: Vec<(f64, f64)> = (0..30).map(|i| (1.5 * i as f64 + 2.0, 1.0)).collect();
        for lam in [1e-9, 1.0, 100.0] {
            let t = smooth_mapping(&est, 100, lam, 1.0);
            for (i, v) in t.iter().enumerate() {
                assert!((v - (1.5 * i as f64 + 2.0)).abs() < 1e-6, "{lam}: {i} {v}");
            }
        }
        // Noise is reduced.
        let noisy: Vec<(f64, f64)> = (0..60)
            .map(|i| (i as f64 + if i % 2 == 0 { 0.4 } else { -0.4 }, 1.0))
            .collect();
        let t = smooth_mapping(&noisy, 100, 5.0, 1.0);
        let err: f64 = t
            .iter()
            .enumerate()
            .skip(3)
            .take(54)
            .map(|(i, v)| (v - i as f64).abs())
            .fold(0.0, f64::max);
        assert!(err < 0.15, "{err}");
    }

    #[test]
    fn smoothing_keeps_cubics_and_glitches_are_dropped() {
        let cubic: Vec<[f64; 2]> = (0..40)
            .map(|t| {
                let t = t as f64 * 0.1;
                [t * t * t - 2.0 * t, 3.0 * t * t]
            })
            .collect();
        let seq = Sequence::single_point(&cubic);
        let sm = savitzky_golay(&seq, 4);
        for (p, q) in seq.coords().iter().zip(sm.coords()) {
            assert!((p[0] - q[0]).abs() < 1e-9 && (p[1] - q[1]).abs() < 1e-9);
        }
        let mut bad = cubic.clone();
        bad[17] = [bad[17][0] + 40.0, bad[17][1] - 30.0];
        let (clean, dropped) = reject_glitches(&Sequence::single_point(&bad), 1.0);
        assert_eq!(dropped, 1);
        assert!(clean.frame(17)[0][0].is_nan());
        // A noise estimate from the data: smooth motion + 2 px noise gives about 2 px.
        let mut state = 12345u64;
        let mut gauss = || {
            let mut s = 0.0;
            for _ in 0..12 {
                state = state
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                s += (state >> 11) as f64 / (1u64 << 53) as f64;
            }
            s - 6.0
        };
        let noisy: Vec<[f64; 2]> = (0..400)
            .map(|t| {
                let t = t as f64 * 0.05;
                [100.0 * t.sin() + 2.0 * gauss(), 80.0 * (0.7 * t).cos() + 2.0 * gauss()]
            })
            .collect();
        let est = track_noise(&Sequence::single_point(&noisy));
        assert!((est - 2.0).abs() < 0.3, "noise estimate {est}");
    }

    #[test]
    fn a_missing_sample_next_to_a_match_leaves_the_mapping_finite() {
        // Regression: B's point missing at frame 1 made the energy infinite on one side of the
        // first frame's minimum, and the parabola through it poisoned the whole smoother.
        let f = Matrix3::new(0.0, 0.0, 0.0, 0.0, 0.0, -1.0, 0.0, 1.0, 0.0); // same row: y' = y
        let pts: Vec<[f64; 2]> = (0..12).map(|i| [i as f64, 3.0 * i as f64]).collect();
        let a = Sequence::single_point(&pts);
        let mut with_gap = pts.clone();
        with_gap[1] = [f64::NAN; 2];
        let b = Sequence::single_point(&with_gap);
        let guess: Vec<f64> = (0..12).map(|i| i as f64).collect();
        let t = subframe_mapping(&a, &b, &f, &guess, 3.0, 0.5);
        assert!(t.iter().all(|v| v.is_finite()), "{t:?}");
        assert!(t.iter().zip(&guess).all(|(x, g)| (x - g).abs() < 0.5), "{t:?}");
    }

    #[test]
    fn isotonic_fits() {
        assert_eq!(isotonic(&[1.0, 3.0, 2.0, 4.0]), vec![1.0, 2.5, 2.5, 4.0]);
        assert_eq!(isotonic(&[3.0, 2.0, 1.0]), vec![2.0, 2.0, 2.0]);
        assert_eq!(path_times(&[(0, 0), (1, 1), (1, 2), (2, 3)], 3), vec![0.0, 1.5, 3.0]);
    }

    /// Eight anchors seen by two cameras (B turned 40° about the vertical and moved aside).
    fn exact_anchors() -> Vec<Pair> {
        let k = Matrix3::new(800.0, 0.0, 320.0, 0.0, 800.0, 240.0, 0.0, 0.0, 1.0);
        let r = nalgebra::Rotation3::from_axis_angle(&nalgebra::Vector3::y_axis(), 0.7);
        let t = nalgebra::Vector3::new(-3.0, 0.2, 1.0);
        let project = |x: nalgebra::Vector3<f64>| {
            let v = k * x;
            [v[0] / v[2], v[1] / v[2]]
        };
        (0..8)
            .map(|i| {
                let u = i as f64;
                let x = nalgebra::Vector3::new((u * 2.3).sin(), (u * 1.7 + 0.5).cos(), 6.0 + (u * 0.9).sin());
                (project(x), project(r * x + t))
            })
            .collect()
    }

    fn unit(f: &Matrix3<f64>) -> Matrix3<f64> {
        let g = f / f.norm();
        if g[(2, 2)] < 0.0 {
            -g
        } else {
            g
        }
    }

    #[test]
    fn offset_search_reaches_a_nearby_geometry_and_never_worsens() {
        let anchors = exact_anchors();
        let ones = vec![1.0; anchors.len()];
        let model = CameraModel::Perspective;
        let f = model.fit(&anchors, &ones);
        // The target: the anchors' B points moved 0.3–0.5 px off their lines, so the target
        // is in the search's family but not at its start.
        let moved: Vec<Pair> = anchors
            .iter()
            .enumerate()
            .map(|(i, &(p, q))| {
                let l = epipolar_line(&f, p);
                let n = l[0].hypot(l[1]);
                let o = if i % 2 == 0 { 0.4 } else { -0.3 } + 0.02 * i as f64;
                (p, [q[0] + o * l[0] / n, q[1] + o * l[1] / n])
            })
            .collect();
        let target = unit(&model.fit(&moved, &ones));
        let energy = |g: &Matrix3<f64>| Ok((unit(g) - target).norm_squared() * 1e8);
        let start = energy(&f).unwrap();
        let found = search_offsets(&anchors, f, 0.35, model, energy).unwrap();
        let end = energy(&found).unwrap();
        assert!(end <= start, "the search returned a worse geometry: {end} > {start}");
        assert!(
            end < 0.1 * start,
            "the search did not approach the target: {end} vs {start}"
        );
        // A start that is already the minimum comes back unchanged.
        let at_target = search_offsets(&moved, target, 0.35, model, |g| Ok((unit(g) - target).norm_squared())).unwrap();
        assert_eq!(unit(&at_target), target);
    }
}
