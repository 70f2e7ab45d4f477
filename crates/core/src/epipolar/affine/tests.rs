//! The affine search on generated views.
use super::*;
use crate::optim::golden;

/// Two views of 12 points on a moving body, 60 frames.
fn views() -> (Sequence, Sequence) {
    let (mut a, mut b) = (Vec::new(), Vec::new());
    for f in 0..60 {
        for p in 0..12 {
            let (u, s) = (p as f64, f as f64 * 0.1);
            let x = nalgebra::Vector3::new(
                (u * 2.3 + s).sin() + 0.3 * s,
                (u * 1.7 + 0.5 + 0.7 * s).cos(),
                6.0 + (u * 0.9 + 0.4 * s).sin(),
            );
            let (pa, pb) = crate::epipolar::tests::two_views(x);
            a.push(pa);
            b.push(pb);
        }
    }
    (Sequence::new(12, a, None).unwrap(), Sequence::new(12, b, None).unwrap())
}

/// The search's problem on two sequences, as `fit_affine_time` builds it.
fn problem<'a>(a: &'a Sequence, b: &'a Sequence, weights: &'a [f64]) -> Problem<'a> {
    Problem {
        a,
        b,
        weights,
        model: CameraModel::Perspective,
        min_frames: 10.0,
        stride: 1,
    }
}

/// `Σ w·d²` and `Σ w` of the pairs of one timing under a fixed F.
fn sums(problem: &Problem, f: &Matrix3<f64>, offset: f64) -> (f64, f64) {
    let (pairs, w, _) = problem.pairs(AffineTime { offset, rate: 1.0 }, 1);
    let e = pairs
        .iter()
        .zip(&w)
        .map(|(&(x, y), w)| w * sampson(f, x, y).powi(2))
        .sum();
    (e, w.iter().sum())
}

#[test]
fn a_search_diagnosed_is_the_fit() {
    // B three frames behind A: the search alone finds the timing; the diagnostics are
    // left unset until asked for, and then equal the whole fit's.
    let (a, b) = views();
    let b = b.slice(3, b.len() - 1);
    let params = AffineParams::default();
    let search = search_affine_time(&a, &b, &params).unwrap();
    let light = search.fit().clone();
    assert!((light.time.offset + 3.0).abs() < 0.05 && (light.time.rate - 1.0).abs() < 1e-3);
    assert!(light.offset_se.is_nan() && light.rate_se.is_nan() && light.ambiguity_ratio.is_nan());
    let full = search.diagnose();
    assert_eq!(full, fit_affine_time(&a, &b, &params).unwrap());
    assert_eq!(
        (full.time, full.f, full.objective),
        (light.time, light.f, light.objective)
    );
    assert!(full.offset_se.is_finite() && full.rate_se.is_finite() && full.ambiguity_ratio >= 1.0);
}

#[test]
fn the_objective_is_continuous_across_whole_frames() {
    let (a, mut b) = views();
    // A missing sample in B: the pairs that need it must fade out, not drop.
    let np = b.n_points();
    let mut coords = b.coords().to_vec();
    coords[20 * np + 3] = [f64::NAN; 2];
    coords[33 * np + 7] = [f64::NAN; 2];
    b = Sequence::new(np, coords, None).unwrap();
    let weights = vec![1.0; np];
    let problem = problem(&a, &b, &weights);
    // A geometry slightly off, so that every pair has a residual.
    let pairs: Vec<Pair> = (0..60)
        .flat_map(|i| (0..np).map(move |p| (i, p)))
        .filter_map(|(i, p)| {
            let (x, y) = (a.frame(i)[p], b.frame(i)[p]);
            y[0].is_finite().then_some((x, [y[0] + 0.7 * (p as f64).sin(), y[1]]))
        })
        .collect();
    let f = CameraModel::Perspective.fit(&pairs, &vec![1.0; pairs.len()]);
    for k in [-3.0, 0.0, 2.0, 5.0] {
        let eps = 1e-7;
        let (lo, hi) = (sums(&problem, &f, k - eps), sums(&problem, &f, k + eps));
        assert!((lo.1 - hi.1).abs() < 1e-4, "weight jumps at {k}: {} vs {}", lo.1, hi.1);
        assert!(
            (lo.0 - hi.0).abs() < 1e-4 * lo.0.max(1.0),
            "objective jumps at {k}: {} vs {}",
            lo.0,
            hi.0
        );
    }
}

#[test]
fn the_wide_objective_orders_timings_the_robust_one_saturates_on() {
    // Truth 0, no noise, F refitted at each timing. At a noise scale small against the
    // residuals a timing error gives, the robust objective saturates: a timing 2 frames off
    // scores about as a timing 1 frame off. The wide one still tells them apart.
    let (a, b) = views();
    let weights = vec![1.0; a.n_points()];
    let problem = problem(&a, &b, &weights);
    let at = |o: f64, scale: f64| {
        problem
            .evaluate(AffineTime { offset: o, rate: 1.0 }, 1, scale, None)
            .unwrap()
    };
    let d1 = at(1.0, 1.0).d;
    let scale = crate::stats::median(&d1).unwrap() / 6.0;
    let (one, two) = (at(1.0, scale), at(2.0, scale));
    assert!(one.robust <= one.wide && two.robust <= two.wide);
    // (Measured: robust +6 %, wide +21 %.)
    let rise = |x: f64, y: f64| y / x - 1.0;
    let (r, w) = (rise(one.robust, two.robust), rise(one.wide, two.wide));
    assert!(
        w > 0.1 && w > 2.0 * r,
        "rise from 1 to 2 frames off: robust {r}, wide {w}"
    );
}

#[test]
fn the_bracketed_search_finds_the_deeper_of_two_basins() {
    // A shallow basin near the start of the interval and a deep one near its end: golden
    // section's first probes favour the shallow one.
    let f = |x: f64| -(-(x + 1.0).powi(2) / 0.02).exp() - 2.0 * (-(x - 1.3).powi(2) / 0.01).exp();
    let (x, v) = bracketed(f, -1.5, 1.5, OFFSET_GRID_STEP, 30);
    assert!((x - 1.3).abs() < 1e-3, "{x}");
    // The reference: a fine scan.
    let best = (0..=30000)
        .map(|i| -1.5 + 3.0 * i as f64 / 30000.0)
        .map(f)
        .fold(f64::INFINITY, f64::min);
    assert!(v <= best + 1e-6, "{v} > {best}");
    let (g, _) = golden(f, -1.5, 1.5, 30);
    assert!(
        (g - 1.3).abs() > 0.1,
        "the case no longer needs the grid: golden alone found {g}"
    );
}

/// The overlap found from the line's ends is the frame-by-frame scan's, at whole and fractional
/// offsets, rates either side of 1, edges exactly on a frame, and no overlap at all.
#[test]
fn the_overlap_from_the_line_is_the_scanned_one() {
    let mut x: u64 = 7;
    let mut next = || {
        x = x.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (x >> 11) as f64 / (1u64 << 53) as f64
    };
    for k in 0..20_000 {
        let n = 1 + (next() * 300.0) as usize;
        let m = 1 + (next() * 300.0) as usize;
        let rate = [1.0, 0.5, 2.0, 1.2, 0.8333333333333334][k % 5] * (1.0 + (next() - 0.5) * 0.01 * (k % 3) as f64);
        let offset = if k % 4 == 0 {
            ((next() - 0.5) * 800.0).round()
        } else {
            (next() - 0.5) * 800.0
        };
        let t = AffineTime { offset, rate };
        assert_eq!(t.overlap(n, m), t.overlap_scanned(n, m), "{t:?} n {n} m {m}");
    }
    let t = AffineTime {
        offset: f64::NAN,
        rate: 1.0,
    };
    assert_eq!(t.overlap(10, 10), None);
}

/// Two views of 10 points on a body that moves without repeating (incommensurate tempi and a
/// drift), `n` frames, B `lag` frames behind A.
fn long_views(n: usize, lag: usize) -> (Sequence, Sequence) {
    let (mut a, mut b) = (Vec::new(), Vec::new());
    let at = |f: usize, p: usize| {
        let (u, s) = (p as f64, f as f64 * 0.07);
        nalgebra::Vector3::new(
            (u * 2.3 + s).sin() + 0.4 * (s * 0.37).sin() + 0.01 * s,
            (u * 1.7 + 0.5 + 0.7 * s).cos() * (1.0 + 0.3 * (s * 0.23).cos()),
            6.0 + (u * 0.9 + 0.41 * s).sin(),
        )
    };
    for f in 0..n {
        for p in 0..10 {
            a.push(crate::epipolar::tests::two_views(at(f, p)).0);
            b.push(crate::epipolar::tests::two_views(at(f + lag, p)).1);
        }
    }
    (Sequence::new(10, a, None).unwrap(), Sequence::new(10, b, None).unwrap())
}

/// The search at `rates` with the default screen, and scoring every candidate (the reference).
fn screened_and_whole<'s>(a: &'s Sequence, b: &'s Sequence, rates: &[f64]) -> (AffineSearch<'s>, AffineSearch<'s>) {
    let screened = AffineParams {
        rates: rates.to_vec(),
        ..AffineParams::default()
    };
    let whole = AffineParams {
        screen_from: usize::MAX,
        ..screened.clone()
    };
    (
        search_affine_time(a, b, &screened).unwrap(),
        search_affine_time(a, b, &whole).unwrap(),
    )
}

#[test]
fn the_screened_search_finds_what_scoring_every_candidate_finds() {
    // 320 frames a view (640 in all, screened by default): the same timing, F and objective as
    // the reference that scores every candidate robustly, at one rate and at several.
    let (a, b) = long_views(320, 7);
    for rates in [vec![1.0], vec![1.0, 0.8, 1.25]] {
        assert!(a.len() + b.len() >= AffineParams::default().screen_from);
        let (s, w) = screened_and_whole(&a, &b, &rates);
        assert!(
            s.cands.len() < w.cands.len() / 10,
            "{} of {}",
            s.cands.len(),
            w.cands.len()
        );
        let (s, w) = (s.fit(), w.fit());
        assert_eq!((s.time, s.f, s.objective), (w.time, w.f, w.objective), "{rates:?}");
        assert!(
            (s.time.offset + 7.0).abs() < 0.05 && (s.time.rate - 1.0).abs() < 1e-3,
            "{:?}",
            s.time
        );
    }
}

#[test]
fn the_screen_scores_points_that_both_views_see() {
    // A's most moving points missing from B (a person followed in one camera only, in a joint
    // track): the screen takes points both views see, and finds what the whole search finds.
    let (a, b) = long_views(320, 7);
    let gone = crate::epipolar::long::most_moving_points(&a, 6);
    let np = b.n_points();
    let mut coords = b.coords().to_vec();
    for f in 0..b.len() {
        for &p in &gone {
            coords[f * np + p] = [f64::NAN; 2];
        }
    }
    let b = Sequence::new(np, coords, None).unwrap();
    let seen = crate::epipolar::long::most_moving_points_seen(&a, &b, 6);
    // (10 points, 6 gone: the 4 both see come first.)
    assert!(
        (0..np).filter(|p| !gone.contains(p)).all(|p| seen.contains(&p)),
        "{seen:?} {gone:?}"
    );
    let (s, w) = screened_and_whole(&a, &b, &[1.0]);
    assert_eq!(s.fit().time, w.fit().time);
    assert!((s.fit().time.offset + 7.0).abs() < 0.05, "{:?}", s.fit().time);
}
