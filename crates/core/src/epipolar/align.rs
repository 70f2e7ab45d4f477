//! The default method from two tracks to a path: cleaning, starting geometries, the refinement
//! from each, the best kept.
#[allow(unused_imports)]
use super::*;

/// With fewer points per frame than this, anchors are required: F needs correspondences from
/// somewhere, and 5 points over a few dozen frames give enough to start from a guessed warp.
pub(crate) const MIN_POINTS_ANCHOR_FREE: usize = 5;
/// Slopes (relative to the uniform warp) of the candidate starting warps without anchors.
pub const START_SLOPES: [f64; 3] = [1.0, 0.8, 1.25];
/// Scale (px) of the robust fit of F to a guessed warp: wide, since the guess may be frames off.
pub(super) const START_SCALE_PX: f64 = 10.0;
/// Truncation (px) of the objective that compares refinements from different starts.
pub(crate) const OBJECTIVE_TAU_PX: f64 = 6.0;

/// Half-window (frames) of the Savitzky–Golay smoothing of noisy tracks: 9 frames
/// keep cubic motion and a third of a 30 fps second, and measured best of 7, 9 and 11 frames on
/// the `joints5` and `joints18-noanchors` suites.
pub(crate) const SMOOTHING_HALF_WINDOW: usize = 4;

/// Below this tracker noise (px) smoothing the tracks would only blur real motion.
pub(crate) const SMOOTH_MIN_NOISE_PX: f64 = 0.3;

/// The noise (as a fraction of the measured σ) a single smoothed point is aligned with: the
/// smoother keeps about half of white noise's σ, but what is left is correlated over the window,
/// so 0.6 (the likelihood tempered) measured better than 0.5 and than the raw σ (`docs/eval.md`).
pub const SMOOTHED_SINGLE_NOISE_FACTOR: f64 = 0.6;

/// What the default method aligns: the sequences (pixels) and the noise to align them with.
#[derive(Debug, Clone)]
pub struct EpipolarInputs {
    /// A, denoised when noisy.
    pub a: Sequence,
    /// B, denoised when noisy.
    pub b: Sequence,
    /// The σ (px) the tracks are aligned with.
    pub noise_px: f64,
    /// The tracker noise σ (px) measured on the raw tracks: the anchors' noise (they are
    /// located as the tracks are, and not smoothed).
    pub measured_noise_px: f64,
}

/// The sequences the default method aligns and the tracker noise σ to align them with.
///
/// Noisy tracks are denoised (a temporal prior on the motion itself). With several points,
/// glitches are dropped first (a missing point is skipped, a wrong one misleads), and the
/// measured σ is kept (the alternation measures what is left). With one point nothing is
/// dropped (a dropped sample leaves its frame with nothing), and the σ is scaled by
/// [`SMOOTHED_SINGLE_NOISE_FACTOR`].
pub fn epipolar_inputs(a_px: &Sequence, b_px: &Sequence) -> EpipolarInputs {
    epipolar_inputs_with(a_px, b_px, Par::Seq)
}

/// [`epipolar_inputs`], A's and B's on two threads of `par` where it has them (the same
/// result).
pub fn epipolar_inputs_with(a_px: &Sequence, b_px: &Sequence, par: Par) -> EpipolarInputs {
    let both = |f: &(dyn Fn(&Sequence) -> Sequence + Sync), x: &Sequence, y: &Sequence| -> (Sequence, Sequence) {
        match par {
            Par::Seq => (f(x), f(y)),
            Par::Rayon(_) => par.install(|| rayon::join(|| f(x), || f(y))),
        }
    };
    let (na, nb) = match par {
        Par::Seq => (track_noise(a_px), track_noise(b_px)),
        Par::Rayon(_) => par.install(|| rayon::join(|| track_noise(a_px), || track_noise(b_px))),
    };
    let noise = (0.5 * (na.powi(2) + nb.powi(2))).sqrt();
    let single = a_px.n_points() < 2;
    let (ca, cb) = if single {
        (a_px.clone(), b_px.clone())
    } else {
        both(&|s: &Sequence| reject_glitches(s, noise).0, a_px, b_px)
    };
    let (a, b, noise_px) = if noise > SMOOTH_MIN_NOISE_PX {
        let aligned_noise = if single {
            noise * SMOOTHED_SINGLE_NOISE_FACTOR
        } else {
            noise
        };
        let (a, b) = both(&|s: &Sequence| savitzky_golay(s, SMOOTHING_HALF_WINDOW), &ca, &cb);
        (a, b, aligned_noise)
    } else {
        (ca, cb, noise)
    };
    EpipolarInputs {
        a,
        b,
        noise_px,
        measured_noise_px: noise,
    }
}

/// The parameters of the default method, with its defaults.
#[derive(Debug, Clone, PartialEq)]
pub struct EpipolarParams {
    /// The temporal prior `κ` of DTW (penalty `κ c²` per non-diagonal step).
    pub penalty: f64,
    /// Sakoe–Chiba band radius, frames of B.
    pub band: Option<f64>,
    /// The path's ends (fixed, or an excerpt's open ends).
    pub ends: Ends,
    /// The camera model.
    pub model: CameraModel,
    /// The smooth warp (a prior on changes of tempo) in place of the DTW path on noisy tracks.
    pub smooth_warp: bool,
    /// Alternations of path and geometry at most, from each start.
    pub max_iterations: usize,
    /// Without anchors and with fixed ends, how many of [`START_SLOPES`] to start from (the
    /// first ones; at least 1).
    pub starts: usize,
    /// Threads (the result does not depend on them).
    pub par: Par,
}

impl Default for EpipolarParams {
    fn default() -> Self {
        Self {
            penalty: DEFAULT_PENALTY,
            band: None,
            ends: Ends::Fixed,
            model: CameraModel::Perspective,
            smooth_warp: true,
            max_iterations: MAX_ITERATIONS,
            starts: START_SLOPES.len(),
            par: Par::Seq,
        }
    }
}

/// Candidate starting geometries without anchors: F fitted robustly to guessed warps (the
/// uniform warp at three tempi; for an excerpt, slope 1 at five places).
pub(super) fn guessed_starts(a: &Sequence, b: &Sequence, excerpt: bool, model: CameraModel) -> Vec<Matrix3<f64>> {
    let (n, m) = (a.len(), b.len());
    let guesses: Vec<(f64, f64)> = if excerpt {
        let free = n.abs_diff(m) as f64;
        let sign = if m <= n { -1.0 } else { 1.0 };
        (0..5).map(|k| (1.0, sign * free * k as f64 / 4.0)).collect()
    } else {
        let nominal = if n > 1 { (m - 1) as f64 / (n - 1) as f64 } else { 0.0 };
        START_SLOPES.iter().map(|&s| (nominal * s, 0.0)).collect()
    };
    guesses
        .iter()
        .map(|&(slope, offset)| {
            let times: Vec<f64> = (0..n)
                .map(|i| (i as f64 * slope + offset).clamp(0.0, (m - 1) as f64))
                .collect();
            let mut pairs = Vec::new();
            for (i, &t) in times.iter().enumerate() {
                for p in 0..a.n_points() {
                    let (pa, pb) = (a.frame(i)[p], b.interpolate(p, t));
                    if pa.iter().chain(&pb).all(|v| v.is_finite()) {
                        pairs.push((pa, pb));
                    }
                }
            }
            let prior = vec![1.0; pairs.len()];
            fit_fundamental_robust(&pairs, &prior, None, START_SCALE_PX, model).0
        })
        .collect()
}

/// Frames of A whose alignment gives a long anchor-free input its starting geometry (with
/// fixed ends, the first frames of both tracks show the same motion): 18 points over 300
/// frames pin F, and its grid stays whole.
pub(crate) const HEAD_FRAMES: usize = 300;

/// The starting F of a long input without anchors: the first [`HEAD_FRAMES`] frames of A
/// aligned, on the whole grid from the guessed uniform warps, with B's frames up to twice as
/// far as the mean rate puts them (open end). Guessed warps over a whole long recording
/// are minutes off in places, and a pyramid under their F aligns whole movements wrongly;
/// both tracks start together (fixed ends), so their heads do match.
fn head_geometry(a: &Sequence, b: &Sequence, ropts: &RefineOptions) -> Result<Matrix3<f64>, CoreError> {
    let (n, m) = (a.len(), b.len());
    let rate = (m - 1) as f64 / (n - 1).max(1) as f64;
    let la = HEAD_FRAMES.min(n);
    let lb = ((2.0 * rate * la as f64).ceil() as usize).clamp(la.min(m), m);
    let head = |s: &Sequence, k: usize| {
        let p = s.n_points();
        Sequence::new(p, s.coords()[..k * p].to_vec(), Some(s.weights()[..k * p].to_vec())).expect("whole frames")
    };
    let (ha, hb) = (head(a, la), head(b, lb));
    let opts = RefineOptions {
        ends: Ends::AExcerpt,
        window: None,
        warp: None,
        ..ropts.clone()
    };
    let mut best: Option<Refined> = None;
    for f0 in guessed_starts(&ha, &hb, true, ropts.model) {
        let r = refine(&ha, &hb, &[], f0, &opts, OBJECTIVE_TAU_PX)?;
        if best.as_ref().is_none_or(|b| r.objective < b.objective) {
            best = Some(r);
        }
    }
    best.map(|r| r.f)
        .ok_or(CoreError::InvalidOption("no starting geometry".into()))
}

/// Aligns B to A with the default method: `a_px`, `b_px` and `anchors` in pixels, points paired
/// index by index. Returns the cleaned inputs and the best refinement (lowest objective) over
/// the starting geometries: the anchors' F, or guessed warps' Fs without anchors.
pub fn align_epipolar(
    a_px: &Sequence,
    b_px: &Sequence,
    anchors: &[Pair],
    params: &EpipolarParams,
) -> Result<(EpipolarInputs, Refined), CoreError> {
    let inputs = epipolar_inputs(a_px, b_px);
    let (a, b, noise) = (&inputs.a, &inputs.b, inputs.noise_px);
    let (n, m) = (a.len(), b.len());
    let ropts = RefineOptions {
        penalty: params.penalty,
        window: match params.band {
            Some(r) => Some(Window::sakoe_chiba(n, m, r)?),
            None => None,
        },
        noise_px: Some(noise),
        anchor_noise_px: Some(inputs.measured_noise_px),
        ends: params.ends,
        model: params.model,
        warp: params.smooth_warp.then(WarpPrior::default),
        par: params.par,
        max_iterations: params.max_iterations,
        ..RefineOptions::default()
    };
    let starts: Vec<Matrix3<f64>> = if !anchors.is_empty() {
        vec![params.model.from_anchors(anchors)?]
    } else {
        if a.n_points() < MIN_POINTS_ANCHOR_FREE {
            return Err(CoreError::TooFewPoints {
                needed: MIN_POINTS_ANCHOR_FREE,
                shared: a.n_points(),
            });
        }
        let long = ropts.window.is_none() && n.saturating_mul(m) > LONG_CELLS;
        if long && params.ends == Ends::Fixed {
            vec![head_geometry(a, b, &ropts)?]
        } else {
            let mut starts = guessed_starts(a, b, params.ends != Ends::Fixed, params.model);
            if params.ends == Ends::Fixed {
                starts.truncate(params.starts.max(1));
            }
            starts
        }
    };
    let mut best: Option<Refined> = None;
    for f0 in starts {
        let r = refine(a, b, anchors, f0, &ropts, OBJECTIVE_TAU_PX)?;
        if best.as_ref().is_none_or(|b| r.objective < b.objective) {
            best = Some(r);
        }
    }
    let best = best.ok_or(CoreError::InvalidOption("no starting geometry".into()))?;
    Ok((inputs, best))
}
