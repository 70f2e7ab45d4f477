use super::*;

#[test]
fn whittaker_smoother_solves_its_system() {
    // No smoothing: the estimates come back. A line is kept exactly for any smoothing.
    let est: Vec<(f64, f64)> = (0..30).map(|i| (1.5 * i as f64 + 2.0, 1.0)).collect();
    for lam in [1e-9, 1.0, 100.0] {
        let t = smooth_mapping(&est, 100, lam, 1.0);
        for (i, v) in t.iter().enumerate() {
            assert!((v - (1.5 * i as f64 + 2.0)).abs() < 1e-6, "{lam}: {i} {v}");
        }
    }
    // Noise is reduced.
    let noisy: Vec<(f64, f64)> = (0..60)
        .map(|i| (i as f64 + if i % 2 == 0 { 0.4 } else { -0.4 }, 1.0))
        .collect();
    let t = smooth_mapping(&noisy, 100, 5.0, 1.0);
    let err: f64 = t
        .iter()
        .enumerate()
        .skip(3)
        .take(54)
        .map(|(i, v)| (v - i as f64).abs())
        .fold(0.0, f64::max);
    assert!(err < 0.15, "{err}");
}

#[test]
fn smoothing_keeps_cubics_and_glitches_are_dropped() {
    let cubic: Vec<[f64; 2]> = (0..40)
        .map(|t| {
            let t = t as f64 * 0.1;
            [t * t * t - 2.0 * t, 3.0 * t * t]
        })
        .collect();
    let seq = Sequence::single_point(&cubic);
    let sm = savitzky_golay(&seq, 4);
    for (p, q) in seq.coords().iter().zip(sm.coords()) {
        assert!((p[0] - q[0]).abs() < 1e-9 && (p[1] - q[1]).abs() < 1e-9);
    }
    let mut bad = cubic.clone();
    bad[17] = [bad[17][0] + 40.0, bad[17][1] - 30.0];
    let (clean, dropped) = reject_glitches(&Sequence::single_point(&bad), 1.0);
    assert_eq!(dropped, 1);
    assert!(clean.frame(17)[0][0].is_nan());
    // A noise estimate from the data: smooth motion + 2 px noise gives about 2 px.
    let mut state = 12345u64;
    let mut gauss = || {
        let mut s = 0.0;
        for _ in 0..12 {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            s += (state >> 11) as f64 / (1u64 << 53) as f64;
        }
        s - 6.0
    };
    let noisy: Vec<[f64; 2]> = (0..400)
        .map(|t| {
            let t = t as f64 * 0.05;
            [100.0 * t.sin() + 2.0 * gauss(), 80.0 * (0.7 * t).cos() + 2.0 * gauss()]
        })
        .collect();
    let est = track_noise(&Sequence::single_point(&noisy));
    assert!((est - 2.0).abs() < 0.3, "noise estimate {est}");
}

#[test]
fn a_missing_sample_next_to_a_match_leaves_the_mapping_finite() {
    // Regression: B's point missing at frame 1 made the energy infinite on one side of the
    // first frame's minimum, and the parabola through it poisoned the whole smoother.
    let f = Matrix3::new(0.0, 0.0, 0.0, 0.0, 0.0, -1.0, 0.0, 1.0, 0.0); // same row: y' = y
    let pts: Vec<[f64; 2]> = (0..12).map(|i| [i as f64, 3.0 * i as f64]).collect();
    let a = Sequence::single_point(&pts);
    let mut with_gap = pts.clone();
    with_gap[1] = [f64::NAN; 2];
    let b = Sequence::single_point(&with_gap);
    let guess: Vec<f64> = (0..12).map(|i| i as f64).collect();
    let t = subframe_mapping(&a, &b, &f, &guess, 3.0, 0.5);
    assert!(t.iter().all(|v| v.is_finite()), "{t:?}");
    assert!(t.iter().zip(&guess).all(|(x, g)| (x - g).abs() < 0.5), "{t:?}");
}

#[test]
fn isotonic_fits() {
    assert_eq!(isotonic(&[1.0, 3.0, 2.0, 4.0]), vec![1.0, 2.5, 2.5, 4.0]);
    assert_eq!(isotonic(&[3.0, 2.0, 1.0]), vec![2.0, 2.0, 2.0]);
    assert_eq!(path_times(&[(0, 0), (1, 1), (1, 2), (2, 3)], 3), vec![0.0, 1.5, 3.0]);
}

/// A point's images in two cameras: A at the origin, B turned 40° (0.7 rad) about the vertical
/// and moved aside.
pub(super) fn two_views(x: nalgebra::Vector3<f64>) -> Pair {
    let k = Matrix3::new(800.0, 0.0, 320.0, 0.0, 800.0, 240.0, 0.0, 0.0, 1.0);
    let r = nalgebra::Rotation3::from_axis_angle(&nalgebra::Vector3::y_axis(), 0.7);
    let t = nalgebra::Vector3::new(-3.0, 0.2, 1.0);
    let project = |x: nalgebra::Vector3<f64>| {
        let v = k * x;
        [v[0] / v[2], v[1] / v[2]]
    };
    (project(x), project(r * x + t))
}

/// Eight anchors seen by [`two_views`].
fn exact_anchors() -> Vec<Pair> {
    (0..8)
        .map(|i| {
            let u = i as f64;
            two_views(nalgebra::Vector3::new(
                (u * 2.3).sin(),
                (u * 1.7 + 0.5).cos(),
                6.0 + (u * 0.9).sin(),
            ))
        })
        .collect()
}

fn unit(f: &Matrix3<f64>) -> Matrix3<f64> {
    let g = f / f.norm();
    if g[(2, 2)] < 0.0 {
        -g
    } else {
        g
    }
}

#[test]
fn offset_search_reaches_a_nearby_geometry_and_never_worsens() {
    let anchors = exact_anchors();
    let ones = vec![1.0; anchors.len()];
    let model = CameraModel::Perspective;
    let f = model.fit(&anchors, &ones);
    // The target: the anchors' B points moved 0.3–0.5 px off their lines, so the target
    // is in the search's family but not at its start.
    let moved: Vec<Pair> = anchors
        .iter()
        .enumerate()
        .map(|(i, &(p, q))| {
            let l = epipolar_line(&f, p);
            let n = l[0].hypot(l[1]);
            let o = if i % 2 == 0 { 0.4 } else { -0.3 } + 0.02 * i as f64;
            (p, [q[0] + o * l[0] / n, q[1] + o * l[1] / n])
        })
        .collect();
    let target = unit(&model.fit(&moved, &ones));
    let energy = |g: &Matrix3<f64>| Ok((unit(g) - target).norm_squared() * 1e8);
    let start = energy(&f).unwrap();
    let found = search_offsets(&anchors, f, 0.35, model, energy).unwrap();
    let end = energy(&found).unwrap();
    assert!(end <= start, "the search returned a worse geometry: {end} > {start}");
    assert!(
        end < 0.1 * start,
        "the search did not approach the target: {end} vs {start}"
    );
    // A start that is already the minimum comes back unchanged.
    let at_target = search_offsets(&moved, target, 0.35, model, |g| Ok((unit(g) - target).norm_squared())).unwrap();
    assert_eq!(unit(&at_target), target);
}

#[test]
fn a_cluster_whose_jitter_is_shared_counts_as_about_one_point() {
    use rand::{Rng, SeedableRng};
    // Five points spread over a body, five within 4 px of one head; the head's points share
    // their jitter (one estimate of one small region) or not.
    let case = |shared: bool| {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let mut coords = Vec::new();
        for i in 0..120 {
            let t = i as f64 * 0.05;
            let head = [rng.gen_range(-1.0..1.0), rng.gen_range(-1.0..1.0)];
            for p in 0..10 {
                let jit = if shared && p >= 5 {
                    head
                } else {
                    [rng.gen_range(-1.0..1.0), rng.gen_range(-1.0..1.0)]
                };
                let base = if p < 5 {
                    let k = p as f64;
                    [
                        40.0 * k - 80.0 + 10.0 * (t + k).sin(),
                        60.0 * (k % 2.0) - 30.0 + 5.0 * (2.0 * t).cos(),
                    ]
                } else {
                    [(p - 5) as f64 + 3.0 * t.sin(), -100.0 + 2.0 * t.cos()]
                };
                coords.push([base[0] + jit[0], base[1] + jit[1]]);
            }
        }
        cluster_weights(&Sequence::new(10, coords, None).unwrap())
    };
    let w = case(true);
    assert!(w.iter().all(|&x| x > 0.0 && x <= 1.0), "{w:?}");
    assert!(w[..5].iter().all(|&x| x > 0.9), "{w:?}");
    assert!(w[5..].iter().all(|&x| x < 0.35), "{w:?}");
    // The head's five points together weigh about one point.
    let head: f64 = w[5..].iter().sum();
    assert!((0.8..1.6).contains(&head), "{head}");
    // Independent jitter: close points are not one estimate, and keep their weight.
    let w = case(false);
    assert!(w.iter().all(|&x| x > 0.75), "{w:?}");
}

#[test]
fn only_motion_across_the_epipolar_lines_times_a_frame() {
    // Epipolar lines horizontal in both views (`ãᵀ F b̃ = a_y − b_y`): Sampson's distance is
    // `(a_y − b_y) / √2`, so a point moving vertically at `v` px per frame gives `v² / 2σ²`.
    let f = Matrix3::new(0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, -1.0, 0.0);
    let moving = |vx: f64, vy: f64| {
        let coords = (0..20)
            .flat_map(|i| (0..3).map(move |p| [p as f64 * 30.0 + vx * i as f64, p as f64 * 7.0 + vy * i as f64]))
            .collect();
        Sequence::new(3, coords, None).unwrap()
    };
    let times: Vec<f64> = (0..20).map(|i| i as f64 + 0.3).collect();
    let (a, b) = (moving(0.0, 2.0), moving(0.0, 2.0));
    let info = timing_information(&a, &b, &f, &times, 1.0);
    // Interior frames (Catmull–Rom is exact on linear motion away from the clamped ends).
    for &x in &info[2..17] {
        assert!((x - 3.0 * 4.0 / 2.0).abs() < 1e-9, "{x}");
    }
    // Twice the noise, a quarter of the information.
    let info2 = timing_information(&a, &b, &f, &times, 2.0);
    assert!((info2[5] - info[5] / 4.0).abs() < 1e-9);
    // Along the lines, nothing.
    let (a, b) = (moving(2.0, 0.0), moving(2.0, 0.0));
    assert!(timing_information(&a, &b, &f, &times, 1.0)
        .iter()
        .all(|&x| x.abs() < 1e-12));
    // An undefined time has no information.
    let mut t = times.clone();
    t[4] = f64::NAN;
    assert_eq!(timing_information(&a, &b, &f, &t, 1.0)[4], 0.0);
}
