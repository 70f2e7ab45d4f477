//! The plain O(nm) reference every engine is tested against, and the path validator.
#[allow(unused_imports)]
use super::*;

/// Plain reference DTW on a full cost matrix (`d[i][j]`), with `INFINITY` meaning "outside".
/// Returns `(E(n−1, m−1), path)`.
pub fn dtw_reference(d: &[Vec<f64>], weights: StepWeights) -> (f64, Vec<(usize, usize)>) {
    let n = d.len();
    let m = d[0].len();
    let mut e = vec![vec![f64::INFINITY; m]; n];
    let mut from = vec![vec![(usize::MAX, usize::MAX); m]; n];
    for i in 0..n {
        for j in 0..m {
            if i == 0 && j == 0 {
                e[0][0] = d[0][0];
                continue;
            }
            let c = d[i][j];
            let mut cands = Vec::new();
            if i > 0 && j > 0 {
                cands.push((e[i - 1][j - 1] + weights.diagonal * c, (i - 1, j - 1)));
            }
            if i > 0 {
                cands.push((e[i - 1][j] + weights.a_step * c + weights.penalty, (i - 1, j)));
            }
            if j > 0 {
                cands.push((e[i][j - 1] + weights.b_step * c + weights.penalty, (i, j - 1)));
            }
            for (v, p) in cands {
                if v < e[i][j] {
                    e[i][j] = v;
                    from[i][j] = p;
                }
            }
        }
    }
    let mut path = vec![(n - 1, m - 1)];
    let (mut i, mut j) = (n - 1, m - 1);
    while (i, j) != (0, 0) {
        (i, j) = from[i][j];
        if i == usize::MAX {
            break;
        }
        path.push((i, j));
    }
    path.reverse();
    (e[n - 1][m - 1], path)
}

/// Checks that `path` is a valid warping path for an `n × m` problem.
pub fn validate_path(path: &[(usize, usize)], n: usize, m: usize) -> Result<(), String> {
    match (path.first(), path.last()) {
        (Some(&(0, 0)), Some(&(a, b))) if a + 1 == n && b + 1 == m => {}
        (Some(f), Some(l)) => {
            return Err(format!(
                "path runs from {f:?} to {l:?}, not from (0, 0) to ({}, {})",
                n - 1,
                m - 1
            ))
        }
        _ => return Err("empty path".into()),
    }
    for (k, w) in path.windows(2).enumerate() {
        let (di, dj) = (w[1].0 as isize - w[0].0 as isize, w[1].1 as isize - w[0].1 as isize);
        if !matches!((di, dj), (1, 0) | (0, 1) | (1, 1)) {
            return Err(format!(
                "step {} from {:?} to {:?} is not (1,0), (0,1) or (1,1)",
                k + 1,
                w[0],
                w[1]
            ));
        }
    }
    Ok(())
}
