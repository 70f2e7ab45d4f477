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
}

/// Absolute errors per frame of A.
pub fn errors(est: &Mapping, truth: &Mapping) -> Result<Vec<f64>, AppError> {
    if est.frame_a != truth.frame_a {
        let missing = truth.frame_a.iter().find(|f| !est.frame_a.contains(f));
        let extra = est.frame_a.iter().find(|f| !truth.frame_a.contains(f));
        return Err(AppError::Input(match (missing, extra) {
            (Some(f), _) => format!("the alignment has no entry for frame {f} of A, which the ground truth has"),
            (_, Some(f)) => format!("the alignment has frame {f} of A, which the ground truth lacks"),
            _ => "the alignment's frames of A differ from the ground truth's".into(),
        }));
    }
    Ok(est
        .frame_b
        .iter()
        .zip(&truth.frame_b)
        .map(|(e, t)| (e - t).abs())
        .collect())
}

/// Checks that a path spans the ground truth's frames of A from end to end.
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

/// Scores a path.
pub fn score_path(rows: &[PathRow], truth: &Mapping) -> Result<Score, AppError> {
    check_path_ends(rows, truth)?;
    let est = Mapping::from_rows(rows);
    score_mapping(&est, truth)
}

/// Scores a per-frame mapping.
pub fn score_mapping(est: &Mapping, truth: &Mapping) -> Result<Score, AppError> {
    let e = errors(est, truth)?;
    Ok(summarize(&e, &est.frame_b, &truth.frame_b))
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
            let k = match est.frame_a.iter().position(|x| x == fa) {
                Some(k) => k,
                None if est.frame_a.first().is_some_and(|f| fa < f) => 0,
                None => est.frame_a.len().saturating_sub(1),
            };
            let v = est.frame_b.get(k).copied().unwrap_or(f64::NAN);
            got.push(v);
            (v - tb).abs()
        })
        .collect();
    summarize(&e, &got, &truth.frame_b)
}

/// Kendall's τ-b (ties accounted for); 1 for identical orderings. O(n²): scores are computed on
/// one alignment's frames, a few thousand at most.
pub fn kendall_tau_b(x: &[f64], y: &[f64]) -> f64 {
    let n = x.len().min(y.len());
    let (mut conc, mut disc, mut tx, mut ty) = (0i64, 0i64, 0i64, 0i64);
    for i in 0..n {
        for j in i + 1..n {
            let dx = (x[j] - x[i]).partial_cmp(&0.0).unwrap_or(std::cmp::Ordering::Equal) as i64;
            let dy = (y[j] - y[i]).partial_cmp(&0.0).unwrap_or(std::cmp::Ordering::Equal) as i64;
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
    fn paths_must_span() {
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
        let e = score_path(&[row(0, 0), row(1, 1)], &truth).unwrap_err().to_string();
        assert!(e.contains("invalid path"), "{e}");
        let e = score_path(&[row(0, 1), row(1, 1), row(2, 2)], &truth)
            .unwrap_err()
            .to_string();
        assert!(e.contains("starts at frame 1 of B"), "{e}");
    }
}
