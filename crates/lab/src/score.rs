//! Accuracy of an alignment against ground truth.
//!
//! For every frame `i` of A the estimate is the mean B frame of the path's cells at `i` (or the
//! sub-frame mapping's value), the error `|est(i) − g(i)|` in frames of B.
use crate::LabError as AppError;
use serde::Serialize;
use viewsync_types::{Mapping, PathRow};

/// The scores `viewsync score` prints as JSON.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct Score {
    /// Frames of A scored.
    pub frames: usize,
    /// Mean absolute error, frames.
    pub mean_abs_error: f64,
    /// Median absolute error, frames.
    pub median_abs_error: f64,
    /// % of A's frames within 0.5 frame.
    pub within_0_5: f64,
    /// % within 1 frame.
    pub within_1: f64,
    /// % within 2 frames.
    pub within_2: f64,
    /// Largest error, frames.
    pub max_error: f64,
    /// Kendall's τ-b between the estimated and the true mapping.
    pub kendall_tau: f64,
    /// Frames of the ground truth the alignment does not cover (a partial overlap, an
    /// excerpt's ends, a gap in a track's frames): scored with the nearest covered frame's
    /// estimate, and counted here.
    pub frames_missing: usize,
    /// Frames of A the alignment maps that the ground truth does not list (left out).
    pub frames_extra: usize,
}

/// Absolute errors per frame of A the alignment and the truth share (all of them, as a rule;
/// see [`score_mapping`] for partial ones).
pub fn errors(est: &Mapping, truth: &Mapping) -> Result<Vec<f64>, AppError> {
    if est.frame_a == truth.frame_a {
        return Ok(est
            .frame_b
            .iter()
            .zip(&truth.frame_b)
            .map(|(e, t)| (e - t).abs())
            .collect());
    }
    let e: Vec<f64> = truth
        .frame_a
        .iter()
        .zip(&truth.frame_b)
        .filter_map(|(fa, t)| est.frame_a.binary_search(fa).ok().map(|k| (est.frame_b[k] - t).abs()))
        .collect();
    if e.is_empty() {
        return Err(AppError::Input(
            "the alignment and the ground truth share no frame of A".into(),
        ));
    }
    Ok(e)
}

/// Checks that a path spans the ground truth's frames of A from end to end (what a
/// full-overlap case of the evaluations must do: a partial answer to it is a failure).
pub fn check_path_ends(rows: &[PathRow], truth: &Mapping) -> Result<(), AppError> {
    let (Some(first), Some(last)) = (rows.first(), rows.last()) else {
        return Err(AppError::Input("the alignment is empty".into()));
    };
    let (ta, tb) = (truth.frame_a[0], *truth.frame_a.last().unwrap_or(&0));
    if first.frame_a != ta || last.frame_a != tb {
        return Err(AppError::Input(format!(
            "invalid path: it runs over frames {}..={} of A, the ground truth over {ta}..={tb} (a path must start at the first frames and end at the last)",
            first.frame_a, last.frame_a
        )));
    }
    let b0 = truth.frame_b[0].round() as i64;
    if first.frame_b != b0 {
        return Err(AppError::Input(format!(
            "invalid path: it starts at frame {} of B, the ground truth at {b0}",
            first.frame_b
        )));
    }
    Ok(())
}

/// Scores a path that must span the truth ([`check_path_ends`]): the evaluations' full-overlap
/// cases, where a partial path is a wrong answer, not a partial one.
pub fn score_spanning_path(rows: &[PathRow], truth: &Mapping) -> Result<Score, AppError> {
    check_path_ends(rows, truth)?;
    score_path(rows, truth)
}

/// Scores a path: its per-frame mapping ([`Mapping::from_rows`]) against the truth
/// ([`score_mapping`]).
pub fn score_path(rows: &[PathRow], truth: &Mapping) -> Result<Score, AppError> {
    if rows.is_empty() {
        return Err(AppError::Input("the alignment is empty".into()));
    }
    score_mapping(&Mapping::from_rows(rows), truth)
}

/// Scores a per-frame mapping over the ground truth's frames of A. Where the two list the same
/// frames every one is scored; otherwise (a partial overlap, an excerpt's ends found a frame
/// off, a gap in a track's frames) a truth frame the mapping lacks is scored with the nearest
/// frame it has ([`Score::frames_missing`]) and the mapping's other frames are left out
/// ([`Score::frames_extra`]). Refused when they share no frame.
pub fn score_mapping(est: &Mapping, truth: &Mapping) -> Result<Score, AppError> {
    if est.frame_a == truth.frame_a {
        let e = errors(est, truth)?;
        return Ok(summarize(&e, &est.frame_b, &truth.frame_b));
    }
    let shared = truth
        .frame_a
        .iter()
        .filter(|f| est.frame_a.binary_search(f).is_ok())
        .count();
    if shared == 0 {
        let span = |m: &Mapping| match (m.frame_a.first(), m.frame_a.last()) {
            (Some(a), Some(b)) => format!("{a}..={b}"),
            _ => "none".into(),
        };
        return Err(AppError::Input(format!(
            "the alignment maps frames {} of A, the ground truth {}: no frame in common",
            span(est),
            span(truth)
        )));
    }
    let mut s = score_excerpt(est, truth);
    s.frames_missing = truth.frame_a.len() - shared;
    s.frames_extra = est
        .frame_a
        .iter()
        .filter(|f| truth.frame_a.binary_search(f).is_err())
        .count();
    Ok(s)
}

/// Summary statistics of per-frame errors.
pub fn summarize(e: &[f64], est: &[f64], truth: &[f64]) -> Score {
    let n = e.len().max(1) as f64;
    let mut sorted = e.to_vec();
    sorted.sort_by(f64::total_cmp);
    let median = if sorted.is_empty() {
        0.0
    } else if sorted.len() % 2 == 1 {
        sorted[sorted.len() / 2]
    } else {
        (sorted[sorted.len() / 2 - 1] + sorted[sorted.len() / 2]) / 2.0
    };
    let pct = |t: f64| 100.0 * e.iter().filter(|&&x| x <= t).count() as f64 / n;
    Score {
        frames: e.len(),
        mean_abs_error: e.iter().sum::<f64>() / n,
        median_abs_error: median,
        within_0_5: pct(0.5),
        within_1: pct(1.0),
        within_2: pct(2.0),
        max_error: sorted.last().copied().unwrap_or(0.0),
        kendall_tau: kendall_tau_b(est, truth),
        frames_missing: 0,
        frames_extra: 0,
    }
}

/// Scores an excerpt alignment over the ground truth's frames (those B shows); a frame the
/// mapping does not cover is scored with the mapping's value at the nearest covered frame.
pub fn score_excerpt(est: &Mapping, truth: &Mapping) -> Score {
    let mut got = Vec::with_capacity(truth.frame_a.len());
    let e: Vec<f64> = truth
        .frame_a
        .iter()
        .zip(&truth.frame_b)
        .map(|(fa, tb)| {
            // A mapping's frames of A increase: a binary search keeps long excerpts linear-log.
            let k = match est.frame_a.binary_search(fa) {
                Ok(k) => k,
                Err(_) if est.frame_a.first().is_some_and(|f| fa < f) => 0,
                Err(_) => est.frame_a.len().saturating_sub(1),
            };
            let v = est.frame_b.get(k).copied().unwrap_or(f64::NAN);
            got.push(v);
            (v - tb).abs()
        })
        .collect();
    summarize(&e, &got, &truth.frame_b)
}

/// Kendall's τ-b (ties accounted for); 1 for identical orderings, 1 when every pair is tied.
/// Pairs with a non-finite value are left out.
///
/// Knight's algorithm, O(n log n): sort by `(x, y)`, then count the swaps a stable merge sort
/// by `y` makes (each swap is one discordant pair); ties in `x`, in `y` and in both come from
/// runs of equal values. With `n₀ = n(n−1)/2`, `n₁`/`n₂` the pairs tied in x/y, `n₃` in both
/// and `S` the swaps: `τ_b = (n₀ − n₁ − n₂ + n₃ − 2S) / √((n₀ − n₁)(n₀ − n₂))`.
/// [`kendall_tau_b_naive`] is the O(n²) definition it is tested against.
pub fn kendall_tau_b(x: &[f64], y: &[f64]) -> f64 {
    let mut v: Vec<(f64, f64)> = finite_pairs(x, y);
    let n = v.len() as u64;
    let n0 = n * n.saturating_sub(1) / 2;
    v.sort_by(|p, q| p.0.total_cmp(&q.0).then(p.1.total_cmp(&q.1)));
    let tied = |runs: &mut dyn Iterator<Item = bool>| -> u64 {
        // `runs` yields "same as the previous" for each element after the first.
        let (mut total, mut run) = (0u64, 1u64);
        for same in runs {
            if same {
                run += 1;
            } else {
                total += run * (run - 1) / 2;
                run = 1;
            }
        }
        total + run * (run - 1) / 2
    };
    let n1 = tied(&mut v.windows(2).map(|w| w[0].0 == w[1].0));
    let n3 = tied(&mut v.windows(2).map(|w| w[0] == w[1]));
    let mut ys: Vec<f64> = v.iter().map(|p| p.1).collect();
    let swaps = merge_count(&mut ys);
    let n2 = tied(&mut ys.windows(2).map(|w| w[0] == w[1]));
    let den = (((n0 - n1) as f64) * ((n0 - n2) as f64)).sqrt();
    if den > 0.0 {
        (n0 as f64 - n1 as f64 - n2 as f64 + n3 as f64 - 2.0 * swaps as f64) / den
    } else {
        1.0
    }
}

/// The index-paired values where both are finite.
fn finite_pairs(x: &[f64], y: &[f64]) -> Vec<(f64, f64)> {
    x.iter()
        .zip(y)
        .filter(|(a, b)| a.is_finite() && b.is_finite())
        .map(|(&a, &b)| (a, b))
        .collect()
}

/// Sorts `y` (stable bottom-up merge sort) and returns the number of inversions, i.e. of
/// pairs `i < j` with `y[i] > y[j]`.
fn merge_count(y: &mut [f64]) -> u64 {
    let n = y.len();
    let mut buf = y.to_vec();
    let mut swaps = 0u64;
    let mut width = 1;
    while width < n {
        let mut lo = 0;
        while lo < n {
            let mid = (lo + width).min(n);
            let hi = (lo + 2 * width).min(n);
            let (mut i, mut j, mut k) = (lo, mid, lo);
            while i < mid && j < hi {
                if y[j] < y[i] {
                    // y[j] jumps over every element left in the first run.
                    swaps += (mid - i) as u64;
                    buf[k] = y[j];
                    j += 1;
                } else {
                    buf[k] = y[i];
                    i += 1;
                }
                k += 1;
            }
            buf[k..k + mid - i].copy_from_slice(&y[i..mid]);
            let k = k + mid - i;
            buf[k..hi].copy_from_slice(&y[j..hi]);
            lo = hi;
        }
        y.copy_from_slice(&buf);
        width *= 2;
    }
    swaps
}

/// Kendall's τ-b by its definition, over every pair: O(n²), the reference of
/// [`kendall_tau_b`].
pub fn kendall_tau_b_naive(x: &[f64], y: &[f64]) -> f64 {
    let v = finite_pairs(x, y);
    let n = v.len();
    let (mut conc, mut disc, mut tx, mut ty) = (0i64, 0i64, 0i64, 0i64);
    for i in 0..n {
        for j in i + 1..n {
            let dx = v[j].0.total_cmp(&v[i].0) as i64;
            let dy = v[j].1.total_cmp(&v[i].1) as i64;
            match (dx, dy) {
                (0, 0) => {}
                (0, _) => tx += 1,
                (_, 0) => ty += 1,
                _ if dx == dy => conc += 1,
                _ => disc += 1,
            }
        }
    }
    let den = (((conc + disc + tx) as f64) * ((conc + disc + ty) as f64)).sqrt();
    if den > 0.0 {
        (conc - disc) as f64 / den
    } else {
        1.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tau_and_summary() {
        assert_eq!(kendall_tau_b(&[1.0, 2.0, 3.0], &[10.0, 20.0, 30.0]), 1.0);
        assert_eq!(kendall_tau_b(&[1.0, 2.0, 3.0], &[3.0, 2.0, 1.0]), -1.0);
        let s = summarize(&[0.0, 0.4, 1.0, 3.0], &[0.0, 1.0, 2.0, 3.0], &[0.0, 1.0, 2.0, 3.0]);
        assert_eq!(s.within_0_5, 50.0);
        assert_eq!(s.within_1, 75.0);
        assert_eq!(s.median_abs_error, 0.7);
        assert_eq!(s.max_error, 3.0);
    }

    #[test]
    fn fast_tau_equals_the_definition() {
        // Small integer values give many ties of every kind; a simple LCG keeps the test
        // dependency-free and reproducible.
        let mut state = 12345u64;
        let mut next = |k: u64| {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (state >> 33) % k
        };
        for case in 0..300 {
            let n = (case % 40) as usize;
            let k = 1 + case % 7;
            let x: Vec<f64> = (0..n).map(|_| next(k) as f64).collect();
            let mut y: Vec<f64> = (0..n).map(|_| next(k + 3) as f64 * 0.5).collect();
            if case % 11 == 0 && n > 2 {
                y[1] = f64::NAN;
            }
            let (fast, slow) = (kendall_tau_b(&x, &y), kendall_tau_b_naive(&x, &y));
            assert!((fast - slow).abs() < 1e-12, "case {case}: {fast} vs {slow}");
        }
        // Long, nearly sorted (a real mapping): still exact.
        let x: Vec<f64> = (0..3000).map(|i| i as f64).collect();
        let y: Vec<f64> = x.iter().map(|&v| (v * 1.1 + (v * 0.37).sin() * 3.0).round()).collect();
        assert!((kendall_tau_b(&x, &y) - kendall_tau_b_naive(&x, &y)).abs() < 1e-12);
    }

    #[test]
    fn partial_paths_are_scored_over_the_truth_with_what_they_lack_counted() {
        let truth = Mapping {
            frame_a: vec![0, 1, 2],
            frame_b: vec![0.0, 1.0, 2.0],
        };
        let row = |a, b| PathRow {
            frame_a: a,
            frame_b: b,
            cost: 0.0,
        };
        let ok = score_path(&[row(0, 0), row(1, 1), row(2, 2)], &truth).unwrap();
        assert_eq!(ok.within_0_5, 100.0);
        assert_eq!((ok.frames_missing, ok.frames_extra), (0, 0));
        // An excerpt's end found a frame short: frame 2 scored with frame 1's estimate.
        let short = score_path(&[row(0, 0), row(1, 1)], &truth).unwrap();
        assert_eq!((short.frames, short.frames_missing, short.frames_extra), (3, 1, 0));
        assert!((short.within_0_5 - 200.0 / 3.0).abs() < 1e-9);
        // One frame too many at the start (a frame the truth does not list) is left out.
        let long = score_path(&[row(0, 0), row(1, 1), row(2, 2), row(3, 3)], &truth).unwrap();
        assert_eq!((long.frames_missing, long.frames_extra), (0, 1));
        assert_eq!(long.within_0_5, 100.0);
        let e = score_path(&[row(7, 0), row(8, 1)], &truth).unwrap_err().to_string();
        assert!(e.contains("no frame in common"), "{e}");
        // The evaluations' full-overlap cases still need a spanning path.
        let e = score_spanning_path(&[row(0, 0), row(1, 1)], &truth)
            .unwrap_err()
            .to_string();
        assert!(e.contains("invalid path"), "{e}");
        let e = score_spanning_path(&[row(0, 1), row(1, 1), row(2, 2)], &truth)
            .unwrap_err()
            .to_string();
        assert!(e.contains("starts at frame 1 of B"), "{e}");
    }
}
