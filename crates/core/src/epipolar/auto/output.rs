//! The answer as the method gives it: the path, the geometry, the confidence and the warnings
//! of the affine fit or of the warp chosen, and the checks every answer gets (anchors on one
//! plane, few frames timed).
use super::*;

/// Below this confidence a result gets a warning even when no specific cause was found.
pub const LOW_CONFIDENCE: f64 = 0.5;

/// The warp's result as the pipeline reports it. `strayed`: when `auto` kept the warp only for
/// straying from the affine line, the warp's margin over the line (residual scales, line / warp
/// − 1).
pub(super) fn warp_output(
    (a, b): (&Sequence, &Sequence),
    r: Refined,
    time: Option<TimeFit>,
    repaired: usize,
    mut warnings: Vec<Warning>,
    tracks_noise: [f64; 2],
    strayed: Option<f64>,
) -> (Alignment, Geometry, Vec<f64>) {
    // A free warp's confidence has no timing term: it is discounted when the residuals are
    // large against the tracks' own noise (a geometry that does not explain the tracks, e.g.
    // a pose estimator's systematic errors, which a free warp then fits).
    let rho = consistency_ratio(r.scale_px, tracks_noise);
    let k = 1.0 / (1.0 + (rho / CONSISTENCY_HALF).powi(4));
    if k < 0.5 {
        warnings.push(Warning::GeometryInconsistent { ratio: rho });
    }
    let timing_se = timing_se(a, b, &r.f, &r.times, r.scale_px);
    // The warp's errors come in runs of many frames where F's own error (which grows with the
    // noise) and a weak frame's timing agree: measured, they grow with the frames' timing
    // standard error times the residual scale against the view's spread.
    let se: Vec<f64> = timing_se.iter().copied().filter(|v| !v.is_nan()).collect();
    let median_se = crate::stats::median(&se).unwrap_or(f64::INFINITY);
    let resolution = median_se * r.scale_px / crate::units::WORKING_SPREAD_PX;
    let timing = (-resolution / WARP_RESOLUTION_SCALE).exp();
    if timing < 0.5 {
        warnings.push(Warning::TimingWeak { se_frames: median_se });
    }
    // A warp kept only for straying, with residuals far above the tracks' noise (it may be
    // fitting the points' systematic errors), against a line that fits nearly as well: the two
    // models disagree by frames on nearly equal evidence, so the timing is only as sure as the
    // warp's margin over the line is of a clear one.
    let evidence = match strayed {
        Some(margin) if rho > AUTO_INCONSISTENT => (margin / AUTO_WARP_MARGIN).clamp(0.0, 1.0),
        _ => 1.0,
    };
    if evidence < 0.5 {
        warnings.push(Warning::TimeModelUncertain {
            margin: strayed.unwrap_or(0.0),
        });
    }
    let confidence = r.inlier_ratio * timing * k * evidence;
    let g = Geometry {
        f: r.f,
        inlier_ratio: r.inlier_ratio,
        scale_px: r.scale_px,
        cell_scale_px: r.cell_scale_px,
        iterations: r.iterations,
        confidence,
        objective: r.objective,
        time,
        repaired,
        warnings,
        coarse_levels: r.coarse_levels,
        working: None,
        timing_se,
    };
    (r.alignment, g, r.times)
}

/// The affine fit's result: the path through its times, the costs under its F.
pub(super) fn affine_output(
    a: &Sequence,
    b: &Sequence,
    fit: &AffineFit,
    strays: f64,
    choice: TimeChoice,
    repaired: usize,
    mut warnings: Vec<Warning>,
) -> Result<(Alignment, Geometry, Vec<f64>), CoreError> {
    use crate::cost::SegmentEpipolar;
    let (n, m) = (a.len(), b.len());
    let (a0, a1, ..) = span(fit, n, m);
    let top = (m - 1) as f64;
    let mut times = vec![f64::NAN; n];
    for i in a0..=a1 {
        times[i] = fit.time.at(i as f64).clamp(0.0, top);
    }
    let inner: Vec<f64> = times[a0..=a1].to_vec();
    // A full overlap spans both tracks: the path starts at (0, 0) and ends at (n−1, m−1).
    let full = span(fit, n, m) == (0, n - 1, 0, m - 1);
    let b0 = if full { 0 } else { inner[0].floor() as usize };
    let rel: Vec<f64> = inner.iter().map(|t| t - b0 as f64).collect();
    let b1 = if full {
        m - 1
    } else {
        inner[inner.len() - 1].ceil().min(top) as usize
    };
    let path: Vec<(usize, usize)> = path_from_times(&rel, b1 - b0 + 1)
        .into_iter()
        .map(|(i, j)| (i + a0, j + b0))
        .collect();
    let tau = AFFINE_COST_TAU_SCALES * fit.scale_px;
    let cost = SegmentEpipolar::new(a, b, &fit.f, tau)?;
    let costs: Vec<f64> = path.iter().map(|&(i, j)| cost.cost(i, j)).collect();
    let total = costs.iter().sum();
    let se = fit.offset_se.hypot(fit.rate_se * (a1 - a0) as f64 / 2.0).hypot(strays);
    let p_within_1 = crate::stats::erf(1.0 / (std::f64::consts::SQRT_2 * se.max(1e-9)));
    if strays > 1.0 {
        warnings.push(Warning::NotAffine { strays_frames: strays });
    }
    let unambiguous = ((fit.ambiguity_ratio - 1.0) / AMBIGUITY_MARGIN).clamp(0.0, 1.0);
    let ambiguous = || Warning::Ambiguous {
        margin: fit.ambiguity_ratio - 1.0,
    };
    if unambiguous < 0.5 {
        warnings.push(ambiguous());
    }
    let poor = || Warning::GeometryPoor {
        inlier_ratio: fit.inlier_ratio,
    };
    if fit.inlier_ratio < 0.8 {
        warnings.push(poor());
    }
    // A frame rate chosen among close candidates (48 against 50 fps on a short clip).
    let rate_sure = 1.0 - fit.rate_doubt;
    if fit.rate_doubt > RATE_DOUBT_WARN {
        warnings.push(Warning::RateUncertain { doubt: fit.rate_doubt });
    }
    let confidence = p_within_1 * unambiguous * fit.inlier_ratio * rate_sure;
    // A low confidence without a named cause: name the weakest of its factors.
    if confidence < LOW_CONFIDENCE && warnings.is_empty() {
        warnings.push(if p_within_1 <= unambiguous.min(fit.inlier_ratio) {
            Warning::OffsetUncertain { se_frames: se }
        } else if unambiguous <= fit.inlier_ratio {
            ambiguous()
        } else {
            poor()
        });
    }
    let g = Geometry {
        f: fit.f,
        inlier_ratio: fit.inlier_ratio,
        scale_px: fit.scale_px,
        cell_scale_px: fit.scale_px,
        iterations: 1,
        confidence,
        objective: fit.objective,
        time: Some(TimeFit {
            model: TimeModel::Affine,
            offset: fit.time.offset,
            rate: fit.time.rate,
            offset_se: fit.offset_se,
            choice,
        }),
        repaired,
        warnings,
        // The affine fit searches strided frames; no pyramid.
        coarse_levels: 0,
        working: None,
        timing_se: timing_se(a, b, &fit.f, &times, fit.scale_px),
    };
    Ok((Alignment { path, costs, total }, g, times))
}

/// Per frame, `1 / √I` of [`timing_information`] (`NaN` where the
/// time is undefined).
pub(super) fn timing_se(a: &Sequence, b: &Sequence, f: &nalgebra::Matrix3<f64>, times: &[f64], scale: f64) -> Vec<f64> {
    timing_information(a, b, f, times, scale)
        .iter()
        .zip(times)
        .map(|(i, t)| if t.is_finite() { 1.0 / i.sqrt() } else { f64::NAN })
        .collect()
}

/// Truncation of the reported path costs under the affine fit, in noise scales.
pub(super) const AFFINE_COST_TAU_SCALES: f64 = 3.0;

/// The confidence of a result whose anchors lie on one plane: they fix F only through their
/// noise, and such starts misaligned most frames of generated cases (issue 33).
pub const COPLANAR_CONFIDENCE: f64 = 0.3;

/// Anchors on one plane of the scene (a homography maps them within
/// [`COPLANAR_ANCHOR_FRACTION`](crate::geometry::COPLANAR_ANCHOR_FRACTION) of their
/// spread): a warning, and the confidence held at [`COPLANAR_CONFIDENCE`].
pub(super) fn coplanar_anchors(anchors_a: &[[f64; 2]], anchors_b: &[[f64; 2]], g: &mut Geometry) {
    use crate::geometry::{homography_residual, COPLANAR_ANCHOR_FRACTION};
    let Some(r) = homography_residual(anchors_a, anchors_b) else {
        return;
    };
    if r < COPLANAR_ANCHOR_FRACTION {
        g.warnings.push(Warning::CoplanarAnchors { residual: r });
        g.confidence = g.confidence.min(COPLANAR_CONFIDENCE);
    }
}

/// Below this many frames of A timed, a result's evidence is thin whatever its residuals: the
/// confidence is scaled by the fraction, and a warning says so (a view seen for 5 frames was
/// timed at confidence 1.0).
pub const FEW_FRAMES: usize = 20;

/// [`FEW_FRAMES`]' warning and scaled confidence, from the sub-frame times of A's frames.
pub(super) fn few_frames(times: &[f64], g: &mut Geometry) {
    let timed: Vec<f64> = times.iter().copied().filter(|t| t.is_finite()).collect();
    // The frames of B they span count too: 25 frames of A against 18 of B rest on 18.
    let (lo, hi) = timed
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), &t| (l.min(t), h.max(t)));
    let of_b = if timed.is_empty() {
        0
    } else {
        (hi - lo).round() as usize + 1
    };
    let k = timed.len().min(of_b);
    if k < FEW_FRAMES {
        g.warnings.push(Warning::FewFrames { timed: k });
        g.confidence *= k as f64 / FEW_FRAMES as f64;
    }
}

/// A free warp's confidence falls to 1/e of the inlier ratio when its frames' median timing
/// standard error times the residual scale (a fraction of the view's spread) reaches this:
/// generated warps keep ≥ 95 % of their frames within 1 frame below a fifth of it (docs/eval.md).
pub(super) const WARP_RESOLUTION_SCALE: f64 = 0.45 / crate::units::WORKING_SPREAD_PX;
