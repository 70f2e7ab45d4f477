//! Cleaning before alignment: glitches dropped, noisy tracks smoothed, the tracker noise measured.
#[allow(unused_imports)]
use super::*;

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
pub(super) const SG7: [f64; 7] = [-2.0, 3.0, 6.0, 7.0, 6.0, 3.0, -2.0];

/// The residual of sample `i` of `c` from the 7-frame cubic Savitzky–Golay fit around it
/// (`NaN` when a sample of the window is missing); `3 ≤ i < c.len() − 3`.
pub(super) fn sg7_residual(c: &[f64], i: usize) -> f64 {
    c[i] - c[i - 3..=i + 3].iter().zip(SG7).map(|(v, k)| v * k).sum::<f64>() / 21.0
}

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
                let e = sg7_residual(&c, i);
                if e.is_finite() {
                    r.push(e.abs());
                }
            }
        }
    }
    1.4826 * median(r) / (1.0f64 - 7.0 / 21.0).sqrt()
}
