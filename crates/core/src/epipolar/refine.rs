//! The alternation of path and geometry (DTW on the truncated Sampson cost, robust refit of F).
#[allow(unused_imports)]
use super::*;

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
    /// Threads for the DTW passes (the result does not depend on them).
    pub par: Par,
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
            par: Par::Seq,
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
    /// Levels of halved sequences above the full grid that the first path came from (0: the
    /// full grid was aligned; more on long inputs, see [`coarse_to_fine_path`]).
    pub coarse_levels: usize,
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
pub(super) fn path_pairs(
    a: &Sequence,
    b: &Sequence,
    anchors: &[([f64; 2], [f64; 2])],
    times: &[f64],
) -> (Vec<Pair>, Vec<f64>) {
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

/// The upper median of the residuals, 0 when there are none (no evidence of noise).
pub(super) fn median(v: Vec<f64>) -> f64 {
    crate::stats::upper_median(&v).unwrap_or(0.0)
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
    // Long inputs: the first path from the pyramid, every pass inside a window around it.
    let long = opts.window.is_none() && n.saturating_mul(m) > LONG_CELLS;
    let (mut window, coarse_levels) = match &opts.window {
        Some(w) => (w.clone(), 0),
        None if long => {
            let (p, levels) = coarse_to_fine_path(a, b, &init, opts.penalty, opts.ends, opts.par)?;
            (Window::around_path(&p, (n, m), n, m, LONG_BAND)?, levels)
        }
        None => (Window::full(n, m)?, 0),
    };
    let mut f = init;
    let dtw_opts = |window: &Window, penalty: f64| DtwOptions {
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
        &dtw_opts(&window, 0.0),
        opts.par,
    )?;
    let mut cell = (1.4826 * median(first.costs.iter().map(|c| c.sqrt()).collect())).max(MIN_SCALE_PX);
    let noise = opts
        .noise_px
        .unwrap_or_else(|| (0.5 * (track_noise(a).powi(2) + track_noise(b).powi(2))).sqrt());
    let mut scale = noise.max(MIN_NOISE_PX);
    if opts.search && !anchors.is_empty() {
        // Long inputs: the search on chunks of the rows (its hundreds of alignments).
        let (sa, sb, sw) = if long {
            search_excerpt(a, b, &window)?
        } else {
            (a.clone(), b.clone(), window.clone())
        };
        f = search_geometry(
            &sa,
            &sb,
            anchors,
            f,
            &dtw_opts(&sw, opts.penalty * cell * cell),
            TAU_SCALES * cell,
            SEARCH_SIGMA_SCALES * noise.max(ANCHOR_NOISE_FLOOR_PX),
            opts.model,
            opts.par,
        )?;
    }
    if long {
        // The searched F moves the path by a few frames: the window follows it.
        let moved = dtw(
            &SegmentEpipolar::new(a, b, &f, TAU_SCALES * cell)?,
            &dtw_opts(&window, opts.penalty * cell * cell),
            opts.par,
        )?;
        window = Window::around_path(&moved.path, (n, m), n, m, LONG_BAND)?;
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
    // Long inputs: a few alternations (their paths never stop changing somewhere, and each
    // is a DTW and a sub-frame mapping over every frame).
    let max_iterations = if long {
        opts.max_iterations.min(LONG_MAX_ITERATIONS)
    } else {
        opts.max_iterations
    };
    for it in 0..max_iterations.max(1) {
        iterations += 1;
        let cost = SegmentEpipolar::new(a, b, &f, TAU_SCALES * cell)?;
        let al = dtw(&cost, &dtw_opts(&window, opts.penalty * cell * cell), opts.par)?;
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
        // Against the tracker noise as measured (the anchors' σ), not the tempered σ a
        // smoothed single point is aligned with: the threshold is the measured one, and 0.6 ×
        // 0.5 px sat on it, so σ = 0.5 px tracks warped or not by the luck of the measurement.
        .filter(|_| opts.ends == Ends::Fixed && opts.anchor_noise_px.unwrap_or(noise) >= WARP_MIN_NOISE_PX);
    if let Some(prior) = warp {
        // The warp's noise scale: with one point the tracks as given, so the measured noise;
        // with several the caller smoothed them, and the alternation's residual scales measure
        // what is left (the larger of the two: the cell scale includes the timing error).
        let sigma = if alternate { scale.max(cell) } else { noise };
        // With one point the warp's energy is what measures F against the trajectory (the
        // alternation stalls there); with several the alternation has done it.
        // Not on long inputs: its hundreds of warps over every frame (the chunks of
        // [`search_excerpt`] have already moved F there).
        let search = (!alternate && !long).then(|| opts.anchor_noise_px.unwrap_or(noise));
        // Long inputs: the coarser grid (the warp's time is linear in its subdivisions).
        let long_prior = WarpPrior {
            subdivisions: prior.subdivisions.min(LONG_WARP_SUBDIVISIONS),
            ..*prior
        };
        let prior = if long { &long_prior } else { prior };
        let band = if long { LONG_WARP_BAND_FRAMES } else { WARP_BAND_FRAMES };
        match warp_refine(a, b, anchors, f, &al.path, sigma, prior, opts.model, search, band) {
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
        coarse_levels,
    })
}
