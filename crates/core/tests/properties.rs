//! Property tests: every fast path against its plain reference, and the domain invariants.
#![allow(clippy::needless_range_loop)]
use nalgebra::{Matrix3, Matrix3x4};
use proptest::prelude::*;
use viewsync_core::cost::{ByRows, CostMatrix, Euclidean, LocalCost, PathCost, Stateless};
use viewsync_core::dtw::{
    dtw, dtw_linear_memory_with, dtw_path_dependent, dtw_reference, validate_path, DtwOptions, Ends, StepWeights,
    Window,
};
use viewsync_core::geometry::apply_homography;
use viewsync_core::rank::{
    normalize_problem, rank_cost_reference, warm_smallest_eigen, AccumulatedRankCost, RankCost, WarmRankCost,
    WARM_RELATIVE_TOL,
};
use viewsync_core::seq::Sequence;

/// A camera at `dist` from the origin (azimuth `yaw`, elevation `elev`) looking at it: the
/// core's one camera fixture.
fn camera(yaw: f64, elev: f64, dist: f64, f: f64) -> Matrix3x4<f64> {
    let center = [
        dist * yaw.cos() * elev.cos(),
        dist * yaw.sin() * elev.cos(),
        dist * elev.sin(),
    ];
    viewsync_core::geometry::look_at(center, [0.0; 3], f, [320.0, 240.0], 0.0)
}

fn project(p: &Matrix3x4<f64>, x: [f64; 3]) -> [f64; 2] {
    viewsync_core::geometry::project(p, x)
}

fn curve(t: f64) -> [f64; 3] {
    [
        0.8 * (2.0 * t).sin(),
        0.6 * (3.1 * t + 0.4).cos(),
        0.5 * (1.3 * t).sin() + 0.2 * t.cos(),
    ]
}

fn anchors3d() -> Vec<[f64; 3]> {
    (0..10)
        .map(|k| {
            let t = k as f64;
            [
                1.2 * (t * 2.3).sin(),
                1.1 * (t * 1.7 + 0.5).cos(),
                0.9 * (t * 0.9).sin(),
            ]
        })
        .collect()
}

/// A noise-free two-view case with the same timing in both views.
struct Case {
    a: Sequence,
    b: Sequence,
    anchors_a: Vec<[f64; 2]>,
    anchors_b: Vec<[f64; 2]>,
}

fn case(n: usize, yaw_b: f64) -> Case {
    let pa = camera(0.3, 0.2, 6.0, 800.0);
    let pb = camera(0.3 + yaw_b, 0.35, 5.0, 700.0);
    let pts: Vec<[f64; 3]> = (0..n).map(|k| curve(k as f64 * 0.11)).collect();
    let a = Sequence::single_point(&pts.iter().map(|&x| project(&pa, x)).collect::<Vec<_>>());
    let b = Sequence::single_point(&pts.iter().map(|&x| project(&pb, x)).collect::<Vec<_>>());
    let an = anchors3d();
    Case {
        a,
        b,
        anchors_a: an.iter().map(|&x| project(&pa, x)).collect(),
        anchors_b: an.iter().map(|&x| project(&pb, x)).collect(),
    }
}

fn matrix_from(v: &[f64], n: usize, m: usize) -> CostMatrix {
    CostMatrix {
        n,
        m,
        data: v[..n * m].to_vec(),
    }
}

fn to_rows(c: &CostMatrix) -> Vec<Vec<f64>> {
    (0..c.n).map(|i| c.data[i * c.m..(i + 1) * c.m].to_vec()).collect()
}

fn weights() -> impl Strategy<Value = StepWeights> {
    (0.5f64..2.0, 0.5f64..2.0, 0.5f64..2.0, 0.0f64..0.5).prop_map(|(d, a, b, p)| StepWeights {
        diagonal: d,
        a_step: a,
        b_step: b,
        penalty: p,
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    #[test]
    fn banded_dtw_matches_reference(n in 1usize..25, m in 1usize..25, data in prop::collection::vec(0.0f64..10.0, 625), w in weights(), radius in 0.0f64..6.0) {
        let c = matrix_from(&data, n, m);
        // Full window.
        let al = dtw(&c, &DtwOptions { window: Window::full(n, m).unwrap(), weights: w, ends: Ends::Fixed }).unwrap();
        let (total, path) = dtw_reference(&to_rows(&c), w);
        prop_assert!((al.total - total).abs() <= 1e-9 * (1.0 + total));
        prop_assert_eq!(&al.path, &path);
        validate_path(&al.path, n, m).unwrap();
        // Band: the reference sees infinite costs outside it.
        let band = Window::sakoe_chiba(n, m, radius).unwrap();
        let mut rows = to_rows(&c);
        for (i, row) in rows.iter_mut().enumerate() {
            for (j, v) in row.iter_mut().enumerate() {
                if !band.contains(i, j) { *v = f64::INFINITY; }
            }
        }
        let bopts = DtwOptions { window: band, weights: w, ends: Ends::Fixed };
        let al = dtw(&c, &bopts).unwrap();
        // The block-parallel evaluation is the same recursion on the same costs.
        prop_assert_eq!(&viewsync_core::dtw::dtw_parallel(&c, &bopts).unwrap(), &al);
        let (total, path) = dtw_reference(&rows, w);
        prop_assert!((al.total - total).abs() <= 1e-9 * (1.0 + total));
        prop_assert_eq!(&al.path, &path);
        validate_path(&al.path, n, m).unwrap();
    }

    #[test]
    fn linear_memory_dtw_matches_the_full_matrix(n in 1usize..25, m in 1usize..25, data in prop::collection::vec(0.0f64..10.0, 625), w in weights(), base in 4usize..40) {
        let c = matrix_from(&data, n, m);
        let full = dtw(&c, &DtwOptions { window: Window::full(n, m).unwrap(), weights: w, ends: Ends::Fixed }).unwrap();
        let lin = dtw_linear_memory_with(&c, w, base).unwrap();
        validate_path(&lin.path, n, m).unwrap();
        prop_assert!((lin.total - full.total).abs() <= 1e-9 * full.total.abs().max(1.0), "{} vs {}", lin.total, full.total);
        prop_assert_eq!(lin.costs.len(), lin.path.len());
    }

    #[test]
    fn path_dependent_dtw_reduces_to_plain(n in 1usize..20, m in 1usize..20, data in prop::collection::vec(0.0f64..10.0, 400), w in weights(), radius in 0.0f64..5.0) {
        let c = matrix_from(&data, n, m);
        let opts = DtwOptions { window: Window::sakoe_chiba(n, m, radius).unwrap(), weights: w, ends: Ends::Fixed };
        let plain = dtw(&c, &opts).unwrap();
        let dep = dtw_path_dependent(&Stateless(&c), &opts).unwrap();
        prop_assert_eq!(plain.path, dep.path);
        prop_assert!((plain.total - dep.total).abs() <= 1e-9 * (1.0 + plain.total));
    }

    #[test]
    fn windows_from_paths_are_valid(n in 1usize..40, m in 1usize..40, nc in 1usize..20, mc in 1usize..20, data in prop::collection::vec(0.0f64..1.0, 400), r in 0usize..4) {
        let c = matrix_from(&data, nc, mc);
        let coarse = dtw(&c, &DtwOptions::full(nc, mc)).unwrap();
        let w = Window::around_path(&coarse.path, (nc, mc), n, m, r).unwrap();
        // Valid by construction (Window::new checks); DTW inside it yields a valid path.
        let fine = CostMatrix { n, m, data: vec![1.0; n * m] };
        let al = dtw(&fine, &DtwOptions { window: w, weights: StepWeights::default(), ends: Ends::Fixed }).unwrap();
        validate_path(&al.path, n, m).unwrap();
    }

    #[test]
    fn rank_kernel_matches_reference(seed in prop::collection::vec(-1.0f64..1.0, 60), k in 1usize..4) {
        // Random (not epipolar) well-spread correspondences, normalised scale.
        let pt = |u: usize| [seed[u % 60] * 1.5, seed[(u * 7 + 3) % 60] * 1.5];
        let anchors: Vec<([f64; 2], [f64; 2])> = (0..8).map(|q| (pt(q), pt(q + 20))).collect();
        let a: Vec<[f64; 2]> = (0..k).map(|q| pt(q + 40)).collect();
        let b: Vec<[f64; 2]> = (0..k).map(|q| pt(q + 50)).collect();
        let sa = Sequence::new(k, a.clone(), None).unwrap();
        let sb = Sequence::new(k, b.clone(), None).unwrap();
        let (aa, ab): (Vec<_>, Vec<_>) = anchors.iter().copied().unzip();
        let fast = RankCost::new(&sa, &sb, &aa, &ab).unwrap().cost(0, 0);
        let rows: Vec<_> = a.iter().zip(&b).map(|(&p, &q)| (p, q, 1.0)).collect();
        let reference = rank_cost_reference(&anchors, &rows);
        // The moment matrix squares the condition number: σ_min is exact to ~1e-8 of the norm.
        prop_assert!((fast - reference).abs() <= 1e-7 * (1.0 + reference), "fast {} ref {}", fast, reference);
    }

    #[test]
    fn fast_rank_kernel_matches_the_eigensolver(yaw in 0.5f64..2.0, noise in prop::collection::vec(-2.0f64..2.0, 40), anchor_noise in 0.0f64..1.5, extra in 0usize..4) {
        // Real two-view geometry (true and wrong correspondences, noisy anchors, 8–11 of them).
        let c = case(20, yaw);
        let mut an3 = anchors3d();
        an3.truncate(8 + extra.min(2));
        let pa = camera(0.3, 0.2, 6.0, 800.0);
        let pb = camera(0.3 + yaw, 0.35, 5.0, 700.0);
        let aa: Vec<[f64; 2]> = an3.iter().enumerate().map(|(k, &x)| { let p = project(&pa, x); [p[0] + anchor_noise * noise[k], p[1]] }).collect();
        let ab: Vec<[f64; 2]> = an3.iter().enumerate().map(|(k, &x)| { let p = project(&pb, x); [p[0], p[1] + anchor_noise * noise[k + 20]] }).collect();
        let b = c.b.map_coords(|p| [p[0] + noise[(p[0] as usize) % 40], p[1]]);
        let prob = normalize_problem(&c.a, &b, &aa, &ab, true);
        let fast = viewsync_core::rank::FastRankCost::new(&prob.a, &prob.b, &prob.anchors_a, &prob.anchors_b).unwrap();
        let exact = RankCost::new(&prob.a, &prob.b, &prob.anchors_a, &prob.anchors_b).unwrap();
        // ‖r‖² of a row r = ã ⊗ b̃ is (|a|² + 1)(|b|² + 1): the moment matrix's trace.
        let row2 = |p: [f64; 2], q: [f64; 2]| (p[0] * p[0] + p[1] * p[1] + 1.0) * (q[0] * q[0] + q[1] * q[1] + 1.0);
        let anchor_trace: f64 = prob.anchors_a.iter().zip(&prob.anchors_b).map(|(&p, &q)| row2(p, q)).sum();
        for i in 0..20 {
            for j in 0..20 {
                let (x, y) = (fast.cost(i, j), exact.cost(i, j));
                // Both take √ of a smallest eigenvalue exact to a few rounding errors of the
                // trace, so near a zero cost the difference is up to √(64 ε · trace) (~1e-6 here;
                // a fixed 1e-7 failed on an exact correspondence with exact anchors).
                let trace = anchor_trace + row2(prob.a.frame(i)[0], prob.b.frame(j)[0]);
                let floor = (64.0 * f64::EPSILON * trace).sqrt();
                prop_assert!((x - y).abs() <= 1e-9 * y.max(1e-3) + floor, "({}, {}): fast {} exact {}", i, j, x, y);
            }
        }
        // Same alignment.
        let opts = DtwOptions::full(20, 20);
        prop_assert_eq!(dtw(&fast, &opts).unwrap().path, dtw(&exact, &opts).unwrap().path);
        // The row loop solves several cells at once in SIMD lanes: the same costs, bit for bit,
        // also around a missing frame of B (a dead lane) and for rows not a multiple of lanes.
        let mut coords = prob.b.coords().to_vec();
        coords[5] = [f64::NAN, f64::NAN];
        let b_missing = Sequence::single_point(&coords);
        for bseq in [&prob.b, &b_missing] {
            let fast = viewsync_core::rank::FastRankCost::new(&prob.a, bseq, &prob.anchors_a, &prob.anchors_b).unwrap();
            for i in 0..20 {
                for lo in [0usize, 3] {
                    let mut row = vec![0.0; 20 - lo];
                    fast.row(i, lo, &mut row);
                    for (q, &v) in row.iter().enumerate() {
                        prop_assert_eq!(v.to_bits(), fast.cost(i, lo + q).to_bits(), "row {} col {}", i, lo + q);
                    }
                }
            }
        }
    }

    #[test]
    fn affine_rank_kernel_matches_reference(seed in prop::collection::vec(-1.0f64..1.0, 40), k in 1usize..4) {
        let pt = |u: usize| [seed[u % 40] * 1.5, seed[(u * 7 + 3) % 40] * 1.5];
        let (aa, ab): (Vec<_>, Vec<_>) = (0..4).map(|q| (pt(q), pt(q + 10))).unzip();
        let a: Vec<[f64; 2]> = (0..k).map(|q| pt(q + 20)).collect();
        let b: Vec<[f64; 2]> = (0..k).map(|q| pt(q + 30)).collect();
        let (sa, sb) = (Sequence::new(k, a.clone(), None).unwrap(), Sequence::new(k, b.clone(), None).unwrap());
        let fast = viewsync_core::rank::AffineRankCost::new(&sa, &sb, &aa, &ab).unwrap().cost(0, 0);
        let rows: Vec<_> = aa.iter().zip(&ab).map(|(&p, &q)| (p, q, 1.0)).chain(a.iter().zip(&b).map(|(&p, &q)| (p, q, 1.0))).collect();
        let reference = viewsync_core::rank::affine_rank_cost_reference(&rows);
        prop_assert!((fast - reference).abs() <= 1e-7 * (1.0 + reference), "fast {} ref {}", fast, reference);
    }

    #[test]
    fn accumulated_dtw_matches_plain_reference(n in 2usize..9, m in 2usize..9, yaw in 0.6f64..1.8, shift in 0.0f64..0.3) {
        // Plain reference: full grid, each cell stores its path's pairs, costs by stacking rows
        // and taking singular values (no moment matrices, no two-row state).
        let c = case(n.max(m) + 2, yaw);
        let b = Sequence::single_point(&(0..m).map(|j| c.b.frame(j)[0]).map(|p| [p[0] + shift * 10.0, p[1]]).collect::<Vec<_>>());
        let a = Sequence::single_point(&(0..n).map(|i| c.a.frame(i)[0]).collect::<Vec<_>>());
        let prob = normalize_problem(&a, &b, &c.anchors_a, &c.anchors_b, true);
        let cost = AccumulatedRankCost::new(&prob.a, &prob.b, &prob.anchors_a, &prob.anchors_b).unwrap();
        let fast = dtw_path_dependent(&cost, &DtwOptions::full(n, m)).unwrap();
        let anchors: Vec<_> = prob.anchors_a.iter().copied().zip(prob.anchors_b.iter().copied()).collect();
        type Cell = Option<(f64, Vec<([f64; 2], [f64; 2], f64)>, (usize, usize))>;
        let mut grid: Vec<Vec<Cell>> = vec![vec![None; m]; n];
        for i in 0..n {
            for j in 0..m {
                let pair = (prob.a.frame(i)[0], prob.b.frame(j)[0], 1.0);
                let rows_with = |prev: &[([f64; 2], [f64; 2], f64)]| {
                    let mut r = prev.to_vec();
                    r.push(pair);
                    r
                };
                if i == 0 && j == 0 {
                    grid[0][0] = Some((rank_cost_reference(&anchors, &[pair]), vec![pair], (0, 0)));
                    continue;
                }
                let mut best: Cell = None;
                for (pi, pj) in [(i.wrapping_sub(1), j.wrapping_sub(1)), (i.wrapping_sub(1), j), (i, j.wrapping_sub(1))] {
                    if pi >= n || pj >= m { continue; }
                    if let Some((e, rows, _)) = &grid[pi][pj] {
                        let r = rows_with(rows);
                        let total = e + rank_cost_reference(&anchors, &r);
                        if best.as_ref().is_none_or(|b| total < b.0) {
                            best = Some((total, r, (pi, pj)));
                        }
                    }
                }
                grid[i][j] = best;
            }
        }
        let (total, _, _) = grid[n - 1][m - 1].clone().unwrap();
        prop_assert!((fast.total - total).abs() <= 1e-6 * (1.0 + total), "fast {} ref {}", fast.total, total);
        // The warm-started eigenbasis: the same path, the same costs.
        let warm = dtw_path_dependent(&WarmRankCost::new(cost.clone()), &DtwOptions::full(n, m)).unwrap();
        prop_assert_eq!(&warm.path, &fast.path);
        // The certificate bounds the eigenvalue λ = cost² (to 1e-11 of the matrix's scale), not
        // its square root: near a rank deficiency √ magnifies an error of 1e-12 in λ to 1e-6.
        for (x, y) in warm.costs.iter().zip(&fast.costs) {
            prop_assert!((x * x - y * y).abs() <= 1e-9 * (1.0 + y * y), "warm {} exact {}", x, y);
        }
    }

    #[test]
    fn warm_eigenpair_is_certified_or_refused(seed in prop::collection::vec(-1.0f64..1.0, 90), start in prop::collection::vec(-1.0f64..1.0, 9), gap in 0.0f64..1.0) {
        // A random PSD matrix (ten rank-one rows plus a diagonal with a controlled low end).
        let mut a = psd_from_rows(&seed);
        a[(0, 0)] += gap;
        let exact = a.symmetric_eigenvalues().min();
        let v0: [f64; 9] = std::array::from_fn(|k| start[k]);
        if let Some((l, v)) = warm_smallest_eigen(&a, &v0) {
            let scale = a.trace() / 9.0;
            prop_assert!((l - exact).abs() <= 4.0 * WARM_RELATIVE_TOL * scale + 1e-12 * scale, "warm {} exact {}", l, exact);
            let vv = nalgebra::SVector::<f64, 9>::from_column_slice(&v);
            prop_assert!(((a * vv) - vv * l).norm() <= 1e-9 * scale);
        }
    }

    #[test]
    fn interlacing_certificate_bounds_the_second_eigenvalue(seed in prop::collection::vec(-1.0f64..1.0, 90), start in prop::collection::vec(-1.0f64..1.0, 9), reach in 0.5f64..8.0) {
        // The two facts the warm eq. 6 solve relies on, against nalgebra's eigenvalues: a
        // positive-definite A + 2σ v vᵀ − σI (any v) proves λ₂(A) > σ; and with a true lower
        // bound on λ₂ the bounded solve returns the smallest eigenvalue.
        let a = psd_from_rows(&seed);
        let mut ev: Vec<f64> = a.symmetric_eigenvalues().iter().copied().collect();
        ev.sort_by(f64::total_cmp);
        let v0: [f64; 9] = std::array::from_fn(|k| start[k]);
        let scale = a.trace() / 9.0;
        let sigma = reach * ev[0].max(1e-3 * scale);
        let mut lifted = a;
        viewsync_core::geometry::add_outer(&mut lifted, &v0, 2.0 * sigma * (1.0 + 1.0 / v0.iter().map(|x| x * x).sum::<f64>()));
        if viewsync_core::small::ldlt9(&lifted, sigma).is_some() {
            prop_assert!(ev[1] > sigma * (1.0 - 1e-12), "λ₂ {} not above {}", ev[1], sigma);
        }
        if let Some((l, _)) = viewsync_core::rank::warm_smallest_eigen_bounded(&a, &v0, ev[1] * (1.0 - 1e-9)) {
            prop_assert!((l - ev[0]).abs() <= 4.0 * WARM_RELATIVE_TOL * scale + 1e-12 * scale, "warm {} exact {}", l, ev[0]);
        }
    }

    #[test]
    fn kato_temple_certifies_near_eigenvectors(seed in prop::collection::vec(-1.0f64..1.0, 90), dir in prop::collection::vec(-1.0f64..1.0, 9), tilt in -8.0f64..-1.0, slack in 0.0f64..0.9) {
        // The warm solve's usual case: a start near the smallest eigenvector (the path's last
        // one), certified by Kato–Temple, μ − r²/(α − μ) ≤ λ₁ ≤ μ for any α ≤ λ₂ above μ, long
        // before the residual reaches δ. Any such α (here between λ₁ and λ₂) must give λ₁.
        let a = psd_from_rows(&seed);
        let e = a.symmetric_eigen();
        let mut order: Vec<usize> = (0..9).collect();
        order.sort_by(|&x, &y| e.eigenvalues[x].total_cmp(&e.eigenvalues[y]));
        let (l1, l2) = (e.eigenvalues[order[0]], e.eigenvalues[order[1]]);
        let v0: [f64; 9] = std::array::from_fn(|r| e.eigenvectors[(r, order[0])] + 10f64.powf(tilt) * dir[r]);
        let scale = a.trace() / 9.0;
        let alpha = l2 - slack * (l2 - l1);
        let got = viewsync_core::rank::warm_smallest_eigen_bounded(&a, &v0, alpha);
        // Not vacuous: a start within 1e-3 of the eigenvector, with λ₂ well separated and the
        // bound at least half-way up to it, is certified.
        if tilt <= -3.0 && slack <= 0.5 && l2 - l1 > 1e-3 * scale {
            prop_assert!(got.is_some(), "no certificate: λ₁ {} λ₂ {} α {}", l1, l2, alpha);
        }
        if let Some((l, _)) = got {
            prop_assert!((l - l1).abs() <= 4.0 * WARM_RELATIVE_TOL * scale + 1e-12 * scale, "warm {} exact {}", l, l1);
        }
    }

    #[test]
    fn antidiagonal_dtw_matches_rows(n in 1usize..30, m in 1usize..30, data in prop::collection::vec(0u8..4, 900), w in weights(), unit in any::<bool>(), xs in prop::collection::vec((-50.0f64..50.0, -50.0f64..50.0), 1..40), ys in prop::collection::vec((-50.0f64..50.0, -50.0f64..50.0), 1..40)) {
        // Small integer costs: many ties, where the tie-breaking must agree too.
        let c = CostMatrix { n, m, data: data[..n * m].iter().map(|&v| f64::from(v)).collect() };
        let w = if unit { StepWeights::default() } else { w };
        let opts = DtwOptions { window: Window::full(n, m).unwrap(), weights: w, ends: Ends::Fixed };
        let wave = dtw(&c, &opts).unwrap();
        prop_assert_eq!(&wave, &dtw(&ByRows(&c), &opts).unwrap());
        prop_assert_eq!(&wave, &viewsync_core::dtw::dtw_parallel(&c, &opts).unwrap());
        let (total, path) = dtw_reference(&to_rows(&c), w);
        prop_assert!((wave.total - total).abs() <= 1e-9 * (1.0 + total));
        prop_assert_eq!(&wave.path, &path);
        // The Euclidean kernel's own anti-diagonal loop.
        let a = Sequence::single_point(&xs.iter().map(|&(x, y)| [x, y]).collect::<Vec<_>>());
        let b = Sequence::single_point(&ys.iter().map(|&(x, y)| [x, y]).collect::<Vec<_>>());
        let eu = Euclidean::new(&a, &b).unwrap();
        let opts = DtwOptions { window: Window::full(a.len(), b.len()).unwrap(), weights: w, ends: Ends::Fixed };
        prop_assert_eq!(dtw(&eu, &opts).unwrap(), dtw(&ByRows(&eu), &opts).unwrap());
    }

    #[test]
    fn ldlt9_matches_nalgebra(seed in prop::collection::vec(-1.0f64..1.0, 81), shift in -1.0f64..3.0, b in prop::collection::vec(-1.0f64..1.0, 9)) {
        // A symmetric matrix with eigenvalues spread over [0, ~10]; shifts on both sides of them.
        let g = nalgebra::SMatrix::<f64, 9, 9>::from_column_slice(&seed);
        let a = g * g.transpose();
        let shifted = a - nalgebra::SMatrix::<f64, 9, 9>::identity() * shift;
        let eig = shifted.symmetric_eigenvalues();
        let least = eig.min();
        // Away from the boundary, where rounding could decide either way.
        prop_assume!(least.abs() > 1e-9 * eig.amax());
        let f = viewsync_core::small::ldlt9(&a, shift);
        prop_assert_eq!(f.is_some(), shifted.cholesky().is_some());
        prop_assert_eq!(viewsync_core::small::positive_definite9(&shifted), least > 0.0);
        if let Some(f) = f {
            let bb: [f64; 9] = b.clone().try_into().unwrap();
            let x = f.solve(&bb);
            let reference = shifted.lu().solve(&nalgebra::SVector::<f64, 9>::from(bb)).unwrap();
            let cond = eig.amax() / least;
            for k in 0..9 {
                prop_assert!((x[k] - reference[k]).abs() <= 1e-12 * cond * (1.0 + reference.amax()), "{} vs {}", x[k], reference[k]);
            }
        }
    }

    #[test]
    fn euclidean_dtw_paths_are_valid(xs in prop::collection::vec((-100.0f64..100.0, -100.0f64..100.0), 1..40), ys in prop::collection::vec((-100.0f64..100.0, -100.0f64..100.0), 1..40)) {
        let a = Sequence::single_point(&xs.iter().map(|&(x, y)| [x, y]).collect::<Vec<_>>());
        let b = Sequence::single_point(&ys.iter().map(|&(x, y)| [x, y]).collect::<Vec<_>>());
        let al = dtw(&Euclidean::new(&a, &b).unwrap(), &DtwOptions::full(a.len(), b.len())).unwrap();
        validate_path(&al.path, a.len(), b.len()).unwrap();
        prop_assert_eq!(al.costs.len(), al.path.len());
    }
}

#[test]
fn rank_cost_is_zero_exactly_on_true_correspondences() {
    let c = case(60, 1.1);
    let p = normalize_problem(&c.a, &c.b, &c.anchors_a, &c.anchors_b, true);
    let cost = RankCost::new(&p.a, &p.b, &p.anchors_a, &p.anchors_b).unwrap();
    let mut worst_true: f64 = 0.0;
    let mut off = Vec::new();
    for i in 0..60 {
        worst_true = worst_true.max(cost.cost(i, i));
        for j in 0..60 {
            if i.abs_diff(j) >= 3 {
                off.push(cost.cost(i, j));
            }
        }
    }
    off.sort_by(f64::total_cmp);
    let median_off = off[off.len() / 2];
    assert!(worst_true < 1e-6, "true pairs cost up to {worst_true}");
    assert!(
        median_off > 1e3 * worst_true.max(1e-9),
        "median wrong-pair cost {median_off}"
    );
    assert!(
        median_off > 1e-3,
        "wrong pairs must cost clearly more than 0: {median_off}"
    );
}

#[test]
fn rank_zero_set_is_invariant_under_a_homography_of_one_view() {
    let c = case(50, 0.9);
    let h = Matrix3::new(0.9, 0.15, 30.0, -0.1, 1.1, -12.0, 2e-4, -1e-4, 1.0);
    let b_h = c.b.map_coords(|p| apply_homography(&h, p));
    let anchors_b_h: Vec<_> = c.anchors_b.iter().map(|&p| apply_homography(&h, p)).collect();
    let zero_set = |b: &Sequence, ab: &[[f64; 2]]| {
        let p = normalize_problem(&c.a, b, &c.anchors_a, ab, true);
        let cost = RankCost::new(&p.a, &p.b, &p.anchors_a, &p.anchors_b).unwrap();
        let mut all = Vec::new();
        for i in 0..50 {
            for j in 0..50 {
                all.push(cost.cost(i, j));
            }
        }
        let scale = all.iter().cloned().fold(0.0, f64::max);
        all.iter().map(|&v| v < 1e-6 * scale).collect::<Vec<bool>>()
    };
    let before = zero_set(&c.b, &c.anchors_b);
    let after = zero_set(&b_h, &anchors_b_h);
    assert_eq!(before, after);
    // And the zero set is the true correspondence (the diagonal) plus nothing spurious far away.
    for i in 0..50 {
        assert!(before[i * 50 + i]);
    }
}

#[test]
fn a_track_aligned_with_itself_gives_the_diagonal() {
    // For the view-invariant costs "itself" means the same motion with the same timing seen from
    // a second viewpoint: one camera twice has a degenerate epipolar geometry (every skew F fits),
    // which `validate_anchors` refuses.
    let c = case(80, 1.0);
    let p = normalize_problem(&c.a, &c.b, &c.anchors_a, &c.anchors_b, true);
    let rank = RankCost::new(&p.a, &p.b, &p.anchors_a, &p.anchors_b).unwrap();
    let al = dtw(&rank, &DtwOptions::full(80, 80)).unwrap();
    assert!(
        al.path.iter().all(|&(i, j)| i == j),
        "rank self-alignment is not the diagonal"
    );
    let eu = Euclidean::new(&c.a, &c.a).unwrap();
    let al = dtw(&eu, &DtwOptions::full(80, 80)).unwrap();
    assert!(al.path.iter().all(|&(i, j)| i == j));
    let acc = AccumulatedRankCost::new(&p.a, &p.b, &p.anchors_a, &p.anchors_b).unwrap();
    let al = dtw_path_dependent(&acc, &DtwOptions::full(80, 80)).unwrap();
    assert!(
        al.path.iter().all(|&(i, j)| i == j),
        "eq. 6 self-alignment is not the diagonal"
    );
    let _ = acc.initial();
}

#[test]
fn excerpt_search_finds_where_b_lies_in_a() {
    let a: Vec<[f64; 2]> = (0..60)
        .map(|k| [(k as f64 * 0.3).sin() * 50.0, (k as f64 * 0.17).cos() * 40.0])
        .collect();
    let b: Vec<[f64; 2]> = a[20..41].to_vec();
    let (sa, sb) = (Sequence::single_point(&a), Sequence::single_point(&b));
    let cost = Euclidean::new(&sa, &sb).unwrap();
    let opts = DtwOptions {
        ends: Ends::BExcerpt,
        ..DtwOptions::full(60, 21)
    };
    let al = dtw(&cost, &opts).unwrap();
    assert_eq!(al.path.first(), Some(&(20, 0)));
    assert_eq!(al.path.last(), Some(&(40, 20)));
    assert!(al.total < 1e-9);
    // And the other way round.
    let cost = Euclidean::new(&sb, &sa).unwrap();
    let opts = DtwOptions {
        ends: Ends::AExcerpt,
        ..DtwOptions::full(21, 60)
    };
    let al = dtw(&cost, &opts).unwrap();
    assert_eq!(al.path.first(), Some(&(0, 20)));
    assert_eq!(al.path.last(), Some(&(20, 40)));
    // A band and an excerpt search do not mix.
    let opts = DtwOptions {
        ends: Ends::AExcerpt,
        window: Window::sakoe_chiba(21, 60, 3.0).unwrap(),
        weights: StepWeights::default(),
    };
    assert!(dtw(&cost, &opts).is_err());
}

/// `Σ r rᵀ` over the rows of nine values in `seed`: a random positive semi-definite 9×9 matrix.
fn psd_from_rows(seed: &[f64]) -> nalgebra::SMatrix<f64, 9, 9> {
    let mut a = nalgebra::SMatrix::<f64, 9, 9>::zeros();
    for r in seed.chunks_exact(9) {
        let v = nalgebra::SVector::<f64, 9>::from_column_slice(r);
        a += v * v.transpose();
    }
    a
}

/// Every non-decreasing grid sequence of length `n` from 0 to `top` (the brute-force reference
/// of the warp's dynamic programme).
fn grid_sequences(n: usize, top: usize) -> Vec<Vec<usize>> {
    let mut out = Vec::new();
    let mut cur = vec![0usize; n];
    fn rec(i: usize, n: usize, top: usize, cur: &mut Vec<usize>, out: &mut Vec<Vec<usize>>) {
        if i == n - 1 {
            cur[i] = top;
            out.push(cur.clone());
            return;
        }
        for k in cur[i - 1]..=top {
            cur[i] = k;
            rec(i + 1, n, top, cur, out);
        }
    }
    rec(1, n, top, &mut cur, &mut out);
    out
}

proptest! {
    /// The warp's dynamic programme finds the minimum of its energy over every grid warp
    /// (enumerated), jumps and slope changes included, and reports that energy.
    #[test]
    fn smooth_warp_is_the_exhaustive_minimum(
        costs in proptest::collection::vec(0.0f64..10.0, 5 * 7),
        lambda in 0.0f64..30.0,
        cap in 0.5f64..20.0,
        jump in 0.0f64..10.0,
    ) {
        use viewsync_core::warp::{smooth_warp, warp_energy, WarpPrior};
        // n = 5 frames of A, m = 4 of B, half-frame grid (7 times), ordinary steps up to one
        // frame (3 slopes): steps of 1.5 frames or more are jumps.
        let (n, m) = (5, 4);
        let prior = WarpPrior { slope_change: lambda, slope_change_cap: cap, jump, subdivisions: 2, max_slope: 1.0 };
        let data = |i: usize, t: f64| costs[i * 7 + (t * 2.0).round() as usize];
        let w = smooth_warp(n, m, None, &data, &prior).unwrap();
        let best = grid_sequences(n, 6)
            .iter()
            .map(|k| warp_energy(&k.iter().map(|&k| k as f64 / 2.0).collect::<Vec<_>>(), m, &data, &prior))
            .fold(f64::INFINITY, f64::min);
        prop_assert!((w.total - best).abs() <= 1e-9 * (1.0 + best), "dp {} vs exhaustive {}", w.total, best);
        let e = warp_energy(&w.times, m, &data, &prior);
        prop_assert!((e - w.total).abs() <= 1e-9 * (1.0 + e), "energy of the dp's warp {} vs its total {}", e, w.total);
        // A band that holds the optimum changes nothing.
        let band: Vec<(f64, f64)> = w.times.iter().map(|&t| ((t - 0.5).max(0.0), (t + 0.5).min(3.0))).collect();
        let wb = smooth_warp(n, m, Some(&band), &data, &prior).unwrap();
        prop_assert!((wb.total - w.total).abs() <= 1e-9 * (1.0 + w.total));
    }
}

proptest! {
    /// The neighbourhood-limited warp programme gives the plain one's energy bit for bit (only
    /// slope changes the cap already flattens are taken through the best slope), on grids and
    /// priors where the limit bites, with a band and missing frames; and its warp has that
    /// energy.
    #[test]
    fn smooth_warp_matches_the_plain_programme(
        n in 2usize..30,
        m in 2usize..30,
        q in 1usize..9,
        lambda in 0.0f64..200.0,
        cap in 0.0f64..30.0,
        jump in 0.0f64..30.0,
        max_slope in 0.5f64..3.5,
        seed in 0u64..1_000_000,
        half_band in 1.0f64..40.0,
        missing in 0usize..4,
    ) {
        use viewsync_core::warp::{smooth_warp, smooth_warp_reference, warp_energy, WarpPrior};
        let prior = WarpPrior { slope_change: lambda, slope_change_cap: cap, jump, subdivisions: q, max_slope };
        // A rough landscape (hash of the cell) with a few forbidden cells.
        let data = |i: usize, t: f64| {
            let k = (t * q as f64).round() as u64;
            let h = (seed ^ (i as u64).wrapping_mul(0x9E37_79B9) ^ k.wrapping_mul(0x85EB_CA6B)).wrapping_mul(0xC2B2_AE35);
            if missing > 0 && i % 7 == missing && h.is_multiple_of(5) { f64::NAN } else { (h % 1000) as f64 / 100.0 }
        };
        let slope = (m - 1) as f64 / (n - 1) as f64;
        let top = (m - 1) as f64;
        let band: Vec<(f64, f64)> = (0..n)
            .map(|i| ((i as f64 * slope - half_band).max(0.0), (i as f64 * slope + half_band).min(top)))
            .collect();
        let mut band = band;
        band[0].0 = 0.0;
        band[n - 1].1 = top;
        for b in [None, Some(&band[..])] {
            let fast = smooth_warp(n, m, b, &data, &prior);
            let plain = smooth_warp_reference(n, m, b, &data, &prior);
            match (fast, plain) {
                (Ok(f), Ok(p)) => {
                    prop_assert_eq!(f.total.to_bits(), p.total.to_bits(), "fast {} vs plain {}", f.total, p.total);
                    let e = warp_energy(&f.times, m, &data, &prior);
                    prop_assert!((e - f.total).abs() <= 1e-9 * (1.0 + e), "energy {} vs total {}", e, f.total);
                }
                (Err(_), Err(_)) => {}
                (f, p) => prop_assert!(false, "fast {:?} vs plain {:?}", f.map(|w| w.total), p.map(|w| w.total)),
            }
        }
    }
}

proptest! {
    /// The path built from a warp's times is a valid DTW path (monotone, unit steps, spanning
    /// both sequences), and each frame's mean B frame stays between the midpoints to its
    /// neighbours' times (the B frames a step skips go to the nearer frame of A).
    #[test]
    fn path_from_warp_times_is_valid(steps in proptest::collection::vec(0usize..16, 2..40), extra in 0usize..20) {
        use viewsync_core::epipolar::{path_from_times, path_times};
        let mut times = vec![0.0];
        for s in &steps {
            times.push(times.last().unwrap() + *s as f64 * 0.25);
        }
        let m = (times.last().unwrap().ceil() as usize + 1 + extra).max(1);
        *times.last_mut().unwrap() = (m - 1) as f64;
        let n = times.len();
        let path = path_from_times(&times, m);
        prop_assert!(validate_path(&path, n, m).is_ok(), "{:?}", validate_path(&path, n, m));
        for (i, (&t, est)) in times.iter().zip(path_times(&path, n)).enumerate().take(n - 1).skip(1) {
            let (lo, hi) = (0.5 * (times[i - 1] + t), 0.5 * (t + times[i + 1]));
            prop_assert!(
                est >= t.round().min(lo) - 0.5 - 1e-9 && est <= t.round().max(hi) + 0.5 + 1e-9,
                "frame {}: {} vs {}", i, est, t
            );
        }
    }
}

proptest! {
    /// The one-point sub-frame epipolar cost's vectorised rows equal its cells bit for bit,
    /// with missing samples, zero and fractional weights.
    #[test]
    fn segment_epipolar_rows_equal_cells(
        xa in proptest::collection::vec(-500.0f64..500.0, 2..12),
        xb in proptest::collection::vec(-500.0f64..500.0, 2..15),
        missing in 0usize..3,
        f in proptest::collection::vec(-1.0f64..1.0, 9),
        tau in 0.1f64..20.0,
        weight in 0.0f64..1.5,
    ) {
        use viewsync_core::cost::SegmentEpipolar;
        let coords = |x: &[f64]| -> Vec<[f64; 2]> { x.iter().enumerate().map(|(k, &v)| [v, 0.7 * v - 3.0 * k as f64]).collect() };
        let (mut ca, mut cb) = (coords(&xa), coords(&xb));
        let (na, nb) = (ca.len(), cb.len());
        for k in 0..missing {
            ca[k % na] = [f64::NAN; 2];
            cb[(3 * k + 1) % nb] = [f64::NAN, 1.0];
        }
        let wb: Vec<f64> = (0..cb.len()).map(|k| if k % 3 == 0 { weight } else { 1.0 }).collect();
        let a = Sequence::new(1, ca, None).unwrap();
        let b = Sequence::new(1, cb, Some(wb)).unwrap();
        let fm = Matrix3::from_row_slice(&f);
        let cost = SegmentEpipolar::new(&a, &b, &fm, tau).unwrap();
        let (n, m) = cost.shape();
        for i in 0..n {
            for lo in 0..m {
                let mut row = vec![f64::NAN; m - lo];
                cost.row(i, lo, &mut row);
                for (k, &v) in row.iter().enumerate() {
                    let c = cost.cost(i, lo + k);
                    prop_assert!(v.to_bits() == c.to_bits(), "({}, {}): row {} vs cell {}", i, lo + k, v, c);
                }
            }
        }
    }
}

proptest! {
    /// The sub-frame estimates' fast path (B's spline and A's side precomputed) equals the plain
    /// definition bit for bit, with missing points, weights and guesses at the ends.
    #[test]
    fn subframe_estimates_equal_the_reference(
        xa in proptest::collection::vec(-300.0f64..300.0, 6..40),
        xb in proptest::collection::vec(-300.0f64..300.0, 6..50),
        points in 1usize..4,
        missing in 0usize..4,
        f in proptest::collection::vec(-1.0f64..1.0, 9),
        tau in 0.1f64..20.0,
        shift in -3.0f64..3.0,
    ) {
        use viewsync_core::epipolar::{subframe_estimates, subframe_estimates_reference};
        let make = |x: &[f64], miss: usize| {
            let n = x.len() / points;
            let x = &x[..n * points];
            let mut c: Vec<[f64; 2]> = (0..n * points).map(|k| [x[k], 0.6 * x[(k * 7) % x.len()] - k as f64]).collect();
            let len = c.len();
            for k in 0..miss {
                c[(5 * k + 2) % len] = [f64::NAN, 0.0];
            }
            let w: Vec<f64> = (0..c.len()).map(|k| if k % 4 == 1 { 0.5 } else { 1.0 }).collect();
            Sequence::new(points, c, Some(w)).unwrap()
        };
        prop_assume!(xa.len() / points >= 2 && xb.len() / points >= 2);
        let (a, b) = (make(&xa, missing), make(&xb, missing));
        let fm = Matrix3::from_row_slice(&f);
        let (n, m) = (a.len(), b.len());
        let times: Vec<f64> = (0..n).map(|i| i as f64 * (m - 1) as f64 / (n - 1) as f64 + shift).collect();
        let fast = subframe_estimates(&a, &b, &fm, &times, tau, 0);
        let slow = subframe_estimates_reference(&a, &b, &fm, &times, tau, 0);
        for (k, (x, y)) in fast.iter().zip(&slow).enumerate() {
            prop_assert!(x.0.to_bits() == y.0.to_bits() && x.1.to_bits() == y.1.to_bits(), "frame {}: {:?} vs {:?}", k, x, y);
        }
    }

    /// A sequence's precomputed Catmull–Rom pieces interpolate as `interpolate` does, bit for bit.
    #[test]
    fn catmull_rom_pieces_equal_interpolate(
        x in proptest::collection::vec(-300.0f64..300.0, 1..30),
        missing in 0usize..4,
        ts in proptest::collection::vec(-2.0f64..35.0, 1..20),
    ) {
        let mut c: Vec<[f64; 2]> = x.iter().enumerate().map(|(k, &v)| [v, v * 0.3 + k as f64]).collect();
        for k in 0..missing {
            let n = c.len();
            c[(3 * k + 1) % n][k % 2] = f64::NAN;
        }
        let s = Sequence::new(1, c, None).unwrap();
        let spline = s.catmull_rom();
        for &t in &ts {
            let (p, q) = (spline.eval(0, t), s.interpolate(0, t));
            prop_assert!(p[0].to_bits() == q[0].to_bits() && p[1].to_bits() == q[1].to_bits(), "t {}: {:?} vs {:?}", t, p, q);
        }
    }
}
