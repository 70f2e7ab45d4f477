//! The linear-warp baseline: the best `C(i) = a·i + b` by exhaustive search (Stein; Caspi &
//! Irani), minimising the mean local cost `(1/n) Σ_i dist(i, round(a·i + b))`.
use crate::cost::{CostMatrix, LocalCost};
use crate::CoreError;

/// Slopes searched: log-spaced over [nominal/`SLOPE_RANGE`, nominal·`SLOPE_RANGE`]; the
/// synthetic warps (and real tempo changes) stay within 2× of the average rate.
pub(crate) const SLOPE_RANGE: f64 = 2.0;
/// Number of slopes in the search.
pub(crate) const SLOPE_STEPS: usize = 121;
/// Offset step, in frames of B.
pub(crate) const OFFSET_STEP: f64 = 0.5;
/// At least this fraction of A's frames must land inside B, or a warp would be judged on the
/// few frames it keeps.
pub(crate) const MIN_OVERLAP: f64 = 0.5;
/// The search evaluates the dense cost matrix; refuse larger problems.
pub(crate) const MAX_CELLS: usize = 50_000_000;

/// The best linear warp.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LinearWarp {
    /// Slope (frames of B per frame of A).
    pub a: f64,
    /// Offset (frames of B).
    pub b: f64,
    /// Mean local cost over A's frames.
    pub mean_cost: f64,
}

/// Exhaustive search for the best linear warp.
pub fn best_linear(cost: &impl LocalCost) -> Result<LinearWarp, CoreError> {
    let (n, m) = cost.shape();
    if n.saturating_mul(m) > MAX_CELLS {
        return Err(CoreError::TooLarge(format!(
            "the linear search needs the full {n}x{m} cost matrix (limit {MAX_CELLS} cells)"
        )));
    }
    let d = CostMatrix::from_cost(cost);
    let nominal = if n > 1 {
        (m.max(2) - 1) as f64 / (n - 1) as f64
    } else {
        1.0
    };
    let mut best = LinearWarp {
        a: nominal,
        b: 0.0,
        mean_cost: f64::INFINITY,
    };
    let min_inside = ((n as f64) * MIN_OVERLAP).ceil() as usize;
    for s in 0..SLOPE_STEPS {
        let u = s as f64 / (SLOPE_STEPS - 1) as f64 * 2.0 - 1.0;
        let a = nominal * SLOPE_RANGE.powf(u);
        let b_max = (m as f64 - 1.0).max(0.0);
        let b_min = -a * (n as f64 - 1.0);
        let steps = ((b_max - b_min) / OFFSET_STEP).ceil() as usize;
        for k in 0..=steps {
            let b = b_min + k as f64 * OFFSET_STEP;
            let mut sum = 0.0;
            let mut inside = 0;
            for i in 0..n {
                let t = (a * i as f64 + b).round();
                if t >= 0.0 && t <= (m - 1) as f64 {
                    inside += 1;
                }
                let j = t.clamp(0.0, (m - 1) as f64) as usize;
                sum += d.data[i * m + j];
            }
            if inside < min_inside {
                continue;
            }
            let mean = sum / n as f64;
            if mean < best.mean_cost {
                best = LinearWarp { a, b, mean_cost: mean };
            }
        }
    }
    Ok(best)
}

/// The valid warping path through the cells `(i, j_i)` of a non-decreasing mapping, joined by
/// steps (1,0), (0,1) and (1,1) and extended to both corners.
pub fn path_from_mapping(js: &[usize], m: usize) -> Vec<(usize, usize)> {
    let mut path = Vec::with_capacity(js.len() + m);
    if js.is_empty() || m == 0 {
        return path;
    }
    let clamp = |j: usize| j.min(m - 1);
    let mut j = 0;
    path.push((0, 0));
    while j < clamp(js[0]) {
        j += 1;
        path.push((0, j));
    }
    for (i, &target) in js.iter().enumerate().skip(1) {
        let target = clamp(target).max(j);
        if target > j {
            j += 1;
        }
        path.push((i, j));
        while j < target {
            j += 1;
            path.push((i, j));
        }
    }
    let last = js.len() - 1;
    while j < m - 1 {
        j += 1;
        path.push((last, j));
    }
    path
}

/// The path of a linear warp on an `n × m` grid.
pub fn linear_path(warp: &LinearWarp, n: usize, m: usize) -> Vec<(usize, usize)> {
    let js: Vec<usize> = (0..n)
        .map(|i| (warp.a * i as f64 + warp.b).round().clamp(0.0, (m.max(1) - 1) as f64) as usize)
        .collect();
    path_from_mapping(&js, m)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dtw::validate_path;

    #[test]
    fn mapping_paths_are_valid() {
        for (js, m) in [
            (vec![0, 0, 5, 5, 6], 10),
            (vec![3, 4, 4], 5),
            (vec![0], 1),
            (vec![2, 1, 9], 4),
        ] {
            let p = path_from_mapping(&js, m);
            validate_path(&p, js.len(), m).unwrap();
        }
    }

    #[test]
    fn finds_a_known_linear_warp() {
        struct Lin;
        impl LocalCost for Lin {
            fn shape(&self) -> (usize, usize) {
                (50, 80)
            }
            fn cost(&self, i: usize, j: usize) -> f64 {
                (j as f64 - (1.3 * i as f64 + 10.0)).abs()
            }
        }
        let w = best_linear(&Lin).unwrap();
        assert!((w.a - 1.3).abs() < 0.02 && (w.b - 10.0).abs() < 1.0, "{w:?}");
    }
}
