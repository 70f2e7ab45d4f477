//! Derivative-free minimisers the methods share: a grid then golden section in one variable
//! ([`bracketed`], [`golden`]) and Nelder–Mead in two ([`nelder_mead`]). Each counts its
//! evaluations exactly (the affine time search's results depend on them bit for bit).

/// Minimum of `f` on `[lo, hi]` when it may have several: the best of a grid of step `step`,
/// then golden section within a step of it.
pub fn bracketed(mut f: impl FnMut(f64) -> f64, lo: f64, hi: f64, step: f64, iters: usize) -> (f64, f64) {
    let k = ((hi - lo) / step).round().max(1.0) as usize;
    let mut best = (lo, f64::INFINITY);
    for i in 0..=k {
        let x = lo + (hi - lo) * i as f64 / k as f64;
        let v = f(x);
        if v < best.1 {
            best = (x, v);
        }
    }
    let g = golden(&mut f, (best.0 - step).max(lo), (best.0 + step).min(hi), iters);
    if g.1 <= best.1 {
        g
    } else {
        best
    }
}

/// Golden-section minimum of `f` on `[lo, hi]`: the point and its value.
pub fn golden(mut f: impl FnMut(f64) -> f64, mut lo: f64, mut hi: f64, iters: usize) -> (f64, f64) {
    let g = (5f64.sqrt() - 1.0) / 2.0;
    let (mut x1, mut x2) = (hi - g * (hi - lo), lo + g * (hi - lo));
    let (mut f1, mut f2) = (f(x1), f(x2));
    for _ in 0..iters {
        if f1 < f2 {
            hi = x2;
            x2 = x1;
            f2 = f1;
            x1 = hi - g * (hi - lo);
            f1 = f(x1);
        } else {
            lo = x1;
            x1 = x2;
            f1 = f2;
            x2 = lo + g * (hi - lo);
            f2 = f(x2);
        }
    }
    if f1 < f2 {
        (x1, f1)
    } else {
        (x2, f2)
    }
}

/// Nelder–Mead on two variables: the best point and its value.
pub fn nelder_mead(
    mut f: impl FnMut([f64; 2]) -> f64,
    start: [f64; 2],
    step: [f64; 2],
    evals: usize,
) -> ([f64; 2], f64) {
    let mut s = [start, [start[0] + step[0], start[1]], [start[0], start[1] + step[1]]];
    let mut v = [f(s[0]), f(s[1]), f(s[2])];
    let mut used = 3;
    while used < evals {
        let mut idx = [0, 1, 2];
        idx.sort_by(|&x, &y| v[x].total_cmp(&v[y]));
        let (b, g, w) = (idx[0], idx[1], idx[2]);
        let c = [(s[b][0] + s[g][0]) / 2.0, (s[b][1] + s[g][1]) / 2.0];
        let at = |k: f64| [c[0] + k * (s[w][0] - c[0]), c[1] + k * (s[w][1] - c[1])];
        let r = at(-1.0);
        let fr = f(r);
        used += 1;
        if fr < v[b] {
            let e = at(-2.0);
            let fe = f(e);
            used += 1;
            if fe < fr {
                s[w] = e;
                v[w] = fe;
            } else {
                s[w] = r;
                v[w] = fr;
            }
        } else if fr < v[g] {
            s[w] = r;
            v[w] = fr;
        } else {
            let k = at(0.5);
            let fk = f(k);
            used += 1;
            if fk < v[w] {
                s[w] = k;
                v[w] = fk;
            } else {
                for q in [g, w] {
                    s[q] = [(s[q][0] + s[b][0]) / 2.0, (s[q][1] + s[b][1]) / 2.0];
                    v[q] = f(s[q]);
                    used += 1;
                }
            }
        }
    }
    let k = (0..3).min_by(|&x, &y| v[x].total_cmp(&v[y])).unwrap_or(0);
    (s[k], v[k])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn golden_finds_a_parabolas_minimum() {
        let (x, v) = golden(|x| (x - 0.3) * (x - 0.3) + 2.0, -1.0, 2.0, 60);
        assert!((x - 0.3).abs() < 1e-6, "{x}");
        assert!((v - 2.0).abs() < 1e-12);
    }

    #[test]
    fn bracketed_finds_the_global_minimum_among_several() {
        // Two minima: a shallow one at −2, the deeper at 1.5; golden alone from [−3, 3] can
        // land in either, the grid first picks the deeper.
        let f = |x: f64| ((x + 2.0).powi(2) - 0.5).min((x - 1.5).powi(2) - 1.0);
        let (x, v) = bracketed(f, -3.0, 3.0, 0.25, 40);
        assert!((x - 1.5).abs() < 1e-5, "{x}");
        assert!((v + 1.0).abs() < 1e-9);
    }

    #[test]
    fn nelder_mead_finds_a_bowls_minimum_within_its_evaluations() {
        let mut calls = 0;
        let (p, v) = nelder_mead(
            |[x, y]| {
                calls += 1;
                (x - 1.0).powi(2) + 3.0 * (y + 0.5).powi(2)
            },
            [0.0, 0.0],
            [0.5, 0.5],
            200,
        );
        assert!((p[0] - 1.0).abs() < 1e-3 && (p[1] + 0.5).abs() < 1e-3, "{p:?}");
        assert!(v < 1e-6);
        // A shrink may add two evaluations past the budget, never more.
        assert!(calls <= 202, "{calls}");
    }
}
