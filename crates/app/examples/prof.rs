use std::time::Instant;
use viewsync_app::synth::{synthesize, Source, SynthOptions};
use viewsync_core::cost::LocalCost;
use viewsync_core::dtw::{dtw, DtwOptions};
use viewsync_core::rank::FastRankCost;
fn main() {
    let which = std::env::args().nth(1).unwrap_or("dtw".into());
    let c = synthesize(&SynthOptions::new(Source::Curve { frames: 1000 }, 1, 0.0)).unwrap();
    let p = viewsync_app::align::prepare(&c.a, &c.b, Some(&c.anchors), true).unwrap();
    let fast = FastRankCost::new(&p.a, &p.b, &p.anchors_a, &p.anchors_b).unwrap();
    let (n, m) = fast.shape();
    let full = DtwOptions::full(n, m);
    let mut best = f64::MAX;
    for _ in 0..150 {
        let t = Instant::now();
        if which == "dtw" {
            let al = dtw(&fast, &full).unwrap();
            std::hint::black_box(al.total);
        } else {
            let mut out = vec![0.0; m];
            let mut s = 0.0;
            for i in 0..n {
                fast.row(i, 0, &mut out);
                s += out[m / 2];
            }
            std::hint::black_box(s);
        }
        let e = t.elapsed().as_secs_f64();
        best = best.min(e);
    }
    {
        let e = best;
        println!("{which}: best {:.3} s  {:.3e} cells/s", e, (n * m) as f64 / e);
    }
}
#[allow(dead_code)]
fn hist() {}
