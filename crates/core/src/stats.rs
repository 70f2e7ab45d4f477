//! Order statistics with one policy for every caller.
//!
//! * `NaN` values are ignored (they are missing values, never data);
//! * an empty input (or one with only `NaN`) has no statistic: `None`, and the caller says
//!   what that means in its context (0, `NaN`, an error);
//! * the input is not reordered (a copy is sorted).
//!
//! Two medians are kept because both are used on purpose: [`median`] is the textbook one (the
//! mean of the two middle values of an even count), used for reporting; [`upper_median`] is
//! the value at index `⌊n/2⌋` of the sorted values, an actual sample, used inside robust
//! estimators (a noise scale is then one of the residuals).
//!
//! ```
//! use viewsync_core::stats::{median, quantile, upper_median};
//! assert_eq!(median(&[3.0, 1.0, f64::NAN, 2.0, 4.0]), Some(2.5));
//! assert_eq!(upper_median(&[3.0, 1.0, 2.0, 4.0]), Some(3.0));
//! assert_eq!(quantile(&[1.0, 2.0, 3.0, 4.0, 5.0], 0.9), Some(5.0));
//! assert_eq!(median(&[f64::NAN]), None);
//! ```

fn sorted(v: &[f64]) -> Vec<f64> {
    let mut s: Vec<f64> = v.iter().copied().filter(|x| !x.is_nan()).collect();
    s.sort_by(f64::total_cmp);
    s
}

/// The least-squares line `y = offset + slope · x` through the points, `(offset, slope)`;
/// `None` with fewer than two points or all at one `x`.
///
/// ```
/// use viewsync_core::stats::line_fit;
/// assert_eq!(line_fit(&[0.0, 1.0, 2.0], &[1.0, 3.0, 5.0]), Some((1.0, 2.0)));
/// assert_eq!(line_fit(&[1.0, 1.0], &[0.0, 2.0]), None);
/// ```
pub fn line_fit(xs: &[f64], ys: &[f64]) -> Option<(f64, f64)> {
    let k = xs.len().min(ys.len());
    if k < 2 {
        return None;
    }
    let (xs, ys) = (&xs[..k], &ys[..k]);
    let (mx, my) = (xs.iter().sum::<f64>() / k as f64, ys.iter().sum::<f64>() / k as f64);
    let sxx: f64 = xs.iter().map(|x| (x - mx).powi(2)).sum();
    let sxy: f64 = xs.iter().zip(ys).map(|(x, y)| (x - mx) * (y - my)).sum();
    (sxx > 0.0).then(|| {
        let slope = sxy / sxx;
        (my - slope * mx, slope)
    })
}

/// The median: the middle value, or the mean of the two middle values of an even count.
pub fn median(v: &[f64]) -> Option<f64> {
    let s = sorted(v);
    let k = s.len();
    match k {
        0 => None,
        _ if k % 2 == 1 => Some(s[k / 2]),
        _ => Some((s[k / 2 - 1] + s[k / 2]) / 2.0),
    }
}

/// The upper median: the sorted values' element at index `⌊n/2⌋` (a sample, never a mean).
pub fn upper_median(v: &[f64]) -> Option<f64> {
    let s = sorted(v);
    s.get(s.len() / 2).copied()
}

/// The `q`-quantile (`q` in 0..1) by nearest rank: the sorted values' element at
/// `round((n − 1)·q)`.
pub fn quantile(v: &[f64], q: f64) -> Option<f64> {
    let s = sorted(v);
    if s.is_empty() {
        return None;
    }
    let k = ((s.len() - 1) as f64 * q.clamp(0.0, 1.0)).round() as usize;
    Some(s[k])
}

/// The error function (Abramowitz & Stegun 7.1.26, |error| < 1.5e-7).
pub fn erf(x: f64) -> f64 {
    let t = 1.0 / (1.0 + 0.327_591_1 * x.abs());
    let y = 1.0
        - (((((1.061_405_429 * t - 1.453_152_027) * t) + 1.421_413_741) * t - 0.284_496_736) * t + 0.254_829_592)
            * t
            * (-x * x).exp();
    y.copysign(x)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn erf_matches_known_values() {
        // erf(0) = 0, odd, erf(1) = 0.8427007929, erf(2) = 0.9953222650, → 1.
        assert!(erf(0.0).abs() < 1e-8);
        for (x, v) in [(0.5, 0.520_499_877_8), (1.0, 0.842_700_792_9), (2.0, 0.995_322_265_0)] {
            assert!((erf(x) - v).abs() < 1.5e-7, "erf({x}) = {}", erf(x));
            assert_eq!(erf(-x), -erf(x));
        }
        assert!((erf(6.0) - 1.0).abs() < 1e-7);
    }

    #[test]
    fn policy() {
        assert_eq!(median(&[]), None);
        assert_eq!(upper_median(&[]), None);
        assert_eq!(quantile(&[], 0.5), None);
        assert_eq!(median(&[2.0]), Some(2.0));
        assert_eq!(upper_median(&[5.0, f64::NAN, 1.0]), Some(5.0));
        assert_eq!(quantile(&[1.0, 2.0, 3.0], 0.0), Some(1.0));
        assert_eq!(quantile(&[1.0, 2.0, 3.0], 1.0), Some(3.0));
    }
}
