//! Kernel benchmarks: the rank cost (moment-matrix kernel against the stacked-SVD reference)
//! and DTW (windowed against the plain reference) across sizes.
//! Run with `cargo bench -p viewsync-core`.
use criterion::{black_box, criterion_group, criterion_main, BenchmarkId, Criterion};
use viewsync_core::cost::{ByRows, CostMatrix, Euclidean, LocalCost};
use viewsync_core::dtw::{dtw, dtw_reference, DtwOptions, Ends, StepWeights, Window};
#[allow(unused_imports)]
use viewsync_core::rank::FastRankCost;
use viewsync_core::rank::{rank_cost_reference, RankCost};
use viewsync_core::seq::Sequence;

fn track(n: usize, phase: f64) -> Sequence {
    Sequence::single_point(
        &(0..n)
            .map(|k| {
                let t = k as f64 * 0.05 + phase;
                [t.sin() * 1.2, (1.7 * t).cos()]
            })
            .collect::<Vec<_>>(),
    )
}

fn anchors() -> (Vec<[f64; 2]>, Vec<[f64; 2]>) {
    let a = (0..8)
        .map(|k| [(k as f64 * 1.3).sin(), (k as f64 * 0.7).cos()])
        .collect();
    let b = (0..8)
        .map(|k| [(k as f64 * 1.1).cos(), (k as f64 * 2.1).sin()])
        .collect();
    (a, b)
}

fn rank_kernel(c: &mut Criterion) {
    let (aa, ab) = anchors();
    let a = track(64, 0.0);
    let b = track(64, 0.3);
    let cost = RankCost::new(&a, &b, &aa, &ab).unwrap();
    let pairs: Vec<_> = aa.iter().copied().zip(ab.iter().copied()).collect();
    let mut g = c.benchmark_group("rank_cell");
    g.bench_function("moment_eigen", |bch| {
        bch.iter(|| black_box(cost.cost(black_box(10), black_box(20))))
    });
    let fast = viewsync_core::rank::FastRankCost::new(&a, &b, &aa, &ab).unwrap();
    g.bench_function("fast_secular", |bch| {
        bch.iter(|| black_box(fast.cost(black_box(10), black_box(20))))
    });
    // A row: the four-lane SIMD path (per cell: divide by 64).
    let mut row = vec![0.0; 64];
    g.bench_function("fast_secular_row64", |bch| {
        bch.iter(|| {
            fast.row(black_box(10), 0, &mut row);
            black_box(row[63])
        })
    });
    g.bench_function("reference_svd", |bch| {
        bch.iter(|| black_box(rank_cost_reference(&pairs, &[(a.frame(10)[0], b.frame(20)[0], 1.0)])))
    });
    g.finish();
}

fn dtw_sizes(c: &mut Criterion) {
    let mut g = c.benchmark_group("dtw_euclidean");
    g.sample_size(10);
    for n in [100usize, 300, 1000] {
        let a = track(n, 0.0);
        let b = track(n + n / 3, 0.2);
        let cost = Euclidean::new(&a, &b).unwrap();
        let m = b.len();
        g.bench_with_input(BenchmarkId::new("windowed_full", n), &n, |bch, _| {
            bch.iter(|| black_box(dtw(&cost, &DtwOptions::full(n, m)).unwrap().total))
        });
        // The same recursion by rows (the cost's anti-diagonal loop hidden).
        g.bench_with_input(BenchmarkId::new("full_by_rows", n), &n, |bch, _| {
            bch.iter(|| black_box(dtw(&ByRows(&cost), &DtwOptions::full(n, m)).unwrap().total))
        });
        g.bench_with_input(BenchmarkId::new("band_10pct", n), &n, |bch, _| {
            let opts = DtwOptions {
                window: Window::sakoe_chiba(n, m, m as f64 * 0.1).unwrap(),
                weights: StepWeights::default(),
                ends: Ends::Fixed,
            };
            bch.iter(|| black_box(dtw(&cost, &opts).unwrap().total))
        });
        if n <= 300 {
            let d = CostMatrix::from_cost(&cost);
            let rows: Vec<Vec<f64>> = (0..n).map(|i| (0..m).map(|j| d.cost(i, j)).collect()).collect();
            g.bench_with_input(BenchmarkId::new("reference", n), &n, |bch, _| {
                bch.iter(|| black_box(dtw_reference(&rows, StepWeights::default()).0))
            });
        }
    }
    g.finish();
}

criterion_group!(benches, rank_kernel, dtw_sizes);
criterion_main!(benches);
