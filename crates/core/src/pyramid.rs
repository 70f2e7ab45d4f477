//! The temporal pyramid of sec. 2.3: spline subsampling by 2 and coarse-to-fine DTW.
//!
//! Level 0 is the input; level `k+1` has `⌈len_k / 2⌉` samples of a natural cubic spline through
//! level `k`, spread over the same time span. The top level is aligned over the full grid; each
//! finer level only inside [`Window::around_path`] of the propagated coarser path, so the work is
//! O((n+m)·r) below the top.
use crate::dtw::{Alignment, Window};
use crate::seq::Sequence;
use crate::CoreError;

/// The top level must keep this many frames: below ~10 samples a motion is a handful of poses
/// and the coarse path carries no information worth propagating.
pub const MIN_TOP_LEVEL_LEN: usize = 10;

/// Second derivatives of the natural cubic spline through `y` at `t = 0, 1, …` (Thomas
/// algorithm on the tridiagonal system `m_{k−1} + 4 m_k + m_{k+1} = 6 Δ²y_k`, `m_0 = m_{n−1} = 0`).
fn natural_spline_moments(y: &[f64]) -> Vec<f64> {
    let n = y.len();
    let mut m = vec![0.0; n];
    if n < 3 {
        return m;
    }
    let k = n - 2;
    let mut c = vec![0.0; k];
    let mut d = vec![0.0; k];
    for r in 0..k {
        let rhs = 6.0 * (y[r + 2] - 2.0 * y[r + 1] + y[r]);
        let (cp, dp) = if r == 0 { (0.0, 0.0) } else { (c[r - 1], d[r - 1]) };
        let den = 4.0 - cp;
        c[r] = 1.0 / den;
        d[r] = (rhs - dp) / den;
    }
    m[k] = d[k - 1];
    for r in (0..k - 1).rev() {
        m[r + 1] = d[r] - c[r] * m[r + 2];
    }
    m
}

/// Evaluates the natural cubic spline through `y` (at `t = 0, 1, …`) at `len` evenly spaced
/// times covering `[0, y.len() − 1]`. Non-finite samples are bridged linearly first.
pub fn resample_spline(y: &[f64], len: usize) -> Vec<f64> {
    if y.is_empty() || len == 0 {
        return Vec::new();
    }
    let y = bridge_gaps(y);
    if y.len() == 1 || len == 1 {
        return vec![y[0]; len];
    }
    let m = natural_spline_moments(&y);
    let span = (y.len() - 1) as f64;
    (0..len)
        .map(|k| {
            let t = k as f64 * span / (len - 1) as f64;
            let s = (t.floor() as usize).min(y.len() - 2);
            let u = t - s as f64;
            let v = 1.0 - u;
            v * y[s] + u * y[s + 1] + ((v * v * v - v) * m[s] + (u * u * u - u) * m[s + 1]) / 6.0
        })
        .collect()
}

/// Linear interpolation across non-finite samples (constant beyond the ends).
fn bridge_gaps(y: &[f64]) -> Vec<f64> {
    let known: Vec<usize> = (0..y.len()).filter(|&k| y[k].is_finite()).collect();
    if known.is_empty() {
        return vec![0.0; y.len()];
    }
    let mut out = y.to_vec();
    for k in 0..y.len() {
        if !out[k].is_finite() {
            let next = known.partition_point(|&q| q < k);
            out[k] = match (next.checked_sub(1).map(|p| known[p]), known.get(next)) {
                (Some(p), Some(&q)) => {
                    let u = (k - p) as f64 / (q - p) as f64;
                    y[p] * (1.0 - u) + y[q] * u
                }
                (Some(p), None) => y[p],
                (None, Some(&q)) => y[q],
                (None, None) => 0.0,
            };
        }
    }
    out
}

/// A sequence resampled to `len` frames by a spline through each point's coordinates; weights
/// are taken from the nearest original frame.
pub fn resample_sequence(seq: &Sequence, len: usize) -> Sequence {
    let tracks: Vec<(Vec<f64>, Vec<f64>)> = (0..seq.n_points())
        .map(|p| {
            let (x, y) = seq.point_track(p);
            (resample_spline(&x, len), resample_spline(&y, len))
        })
        .collect();
    let n = seq.len();
    let weights: Vec<f64> = (0..len)
        .flat_map(|k| {
            let src = if len > 1 && n > 1 {
                ((k as f64) * (n - 1) as f64 / (len - 1) as f64).round() as usize
            } else {
                0
            };
            seq.frame_weights(src.min(n - 1)).to_vec()
        })
        .collect();
    Sequence::from_point_tracks(&tracks, Some(weights)).expect("equal-length tracks")
}

/// Frame counts of each level, finest (level 0) first.
pub fn level_lengths(len: usize, levels: usize) -> Vec<usize> {
    let mut out = vec![len];
    for _ in 1..levels {
        let last = *out.last().unwrap_or(&len);
        out.push(last.div_ceil(2));
    }
    out
}

/// Refuses sequences whose top level would be shorter than [`MIN_TOP_LEVEL_LEN`].
pub fn check_lengths(n: usize, m: usize, levels: usize) -> Result<(), CoreError> {
    if levels == 0 {
        return Err(CoreError::InvalidOption("a pyramid needs at least 1 level".into()));
    }
    for (which, len) in [("A", n), ("B", m)] {
        let top = *level_lengths(len, levels).last().unwrap_or(&len);
        if levels > 1 && top < MIN_TOP_LEVEL_LEN {
            return Err(CoreError::TooShortForPyramid {
                which,
                len,
                levels,
                min: MIN_TOP_LEVEL_LEN,
                needed: MIN_TOP_LEVEL_LEN << (levels - 1),
            });
        }
    }
    Ok(())
}

/// Coarse-to-fine alignment of an `n × m` problem over `levels` levels.
///
/// `align(level, window, coarser)` aligns one level (its grid is
/// `level_lengths(n, levels)[level] × level_lengths(m, levels)[level]`) inside `window`; for
/// every level but the top it also receives the coarser level's alignment (eq. 6 seeds `M_P`
/// with it). Returns the level-0 alignment.
pub fn coarse_to_fine<F>(n: usize, m: usize, levels: usize, radius: usize, mut align: F) -> Result<Alignment, CoreError>
where
    F: FnMut(usize, Window, Option<&Alignment>) -> Result<Alignment, CoreError>,
{
    check_lengths(n, m, levels)?;
    let la = level_lengths(n, levels);
    let lb = level_lengths(m, levels);
    let top = levels - 1;
    let mut current = align(top, Window::full(la[top], lb[top])?, None)?;
    for level in (0..top).rev() {
        let window = Window::around_path(
            &current.path,
            (la[level + 1], lb[level + 1]),
            la[level],
            lb[level],
            radius,
        )?;
        current = align(level, window, Some(&current))?;
    }
    Ok(current)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spline_reproduces_cubic_interior_and_lines() {
        let y: Vec<f64> = (0..20).map(|t| 3.0 * t as f64 - 1.0).collect();
        let r = resample_spline(&y, 39);
        for (k, v) in r.iter().enumerate() {
            let t = k as f64 * 19.0 / 38.0;
            assert!((v - (3.0 * t - 1.0)).abs() < 1e-9);
        }
        // Resampling to the same length is the identity.
        let y: Vec<f64> = (0..15).map(|t| (t as f64 * 0.4).sin()).collect();
        let same = resample_spline(&y, 15);
        for (a, b) in y.iter().zip(&same) {
            assert!((a - b).abs() < 1e-12);
        }
        // A smooth signal is reproduced well between samples.
        let y: Vec<f64> = (0..40).map(|t| (t as f64 * 0.2).sin()).collect();
        let half = resample_spline(&y, 79);
        for (k, v) in half.iter().enumerate().skip(4).take(70) {
            let t = k as f64 * 39.0 / 78.0;
            assert!((v - (t * 0.2).sin()).abs() < 1e-3, "{k}: {v}");
        }
    }

    #[test]
    fn gaps_are_bridged() {
        let r = bridge_gaps(&[f64::NAN, 1.0, f64::NAN, 3.0, f64::NAN]);
        assert_eq!(r, vec![1.0, 1.0, 2.0, 3.0, 3.0]);
    }

    #[test]
    fn short_sequences_are_refused() {
        assert!(check_lengths(100, 100, 3).is_ok());
        let e = check_lengths(100, 30, 3).unwrap_err();
        assert!(matches!(e, CoreError::TooShortForPyramid { which: "B", .. }), "{e}");
        assert_eq!(level_lengths(11, 3), vec![11, 6, 3]);
    }
}
