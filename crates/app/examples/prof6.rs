use std::time::Instant;
use viewsync_app::synth::{synthesize, Source, SynthOptions};
use viewsync_core::cost::PathCost;
use viewsync_core::dtw::{dtw_path_dependent, DtwOptions};
use viewsync_core::rank::{AccumulatedRankCost, WarmRankCost};
fn main() {
    let frames: usize = std::env::args().nth(1).map(|s| s.parse().unwrap()).unwrap_or(300);
    let reps: usize = std::env::args().nth(2).map(|s| s.parse().unwrap()).unwrap_or(20);
    let c = synthesize(&SynthOptions::new(Source::Curve { frames }, 1, 0.0)).unwrap();
    let p = viewsync_app::align::prepare(&c.a, &c.b, Some(&c.anchors), true).unwrap();
    let acc = AccumulatedRankCost::new(&p.a, &p.b, &p.anchors_a, &p.anchors_b).unwrap();
    let warm = WarmRankCost::new(acc);
    let (n, m) = warm.shape();
    let full = DtwOptions::full(n, m);
    let mut best = f64::MAX;
    for _ in 0..reps {
        let t = Instant::now();
        let al = dtw_path_dependent(&warm, &full).unwrap();
        std::hint::black_box(al.total);
        best = best.min(t.elapsed().as_secs_f64());
    }
    println!("eq6: best {:.4} s  {:.3e} cells/s", best, (n * m) as f64 / best);
}
