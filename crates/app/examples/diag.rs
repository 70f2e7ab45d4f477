use viewsync_app::align::{epipolar_inputs, prepare};
use viewsync_app::eval::{case_options, load_clips, Suite};
use viewsync_app::synth::{synthesize, SynthOptions};
use viewsync_core::epipolar::{refine, RefineOptions};
use viewsync_core::geometry::{sampson, CameraModel};
use viewsync_core::warp::{smooth_warp, WarpPrior};

fn main() {
    let clips = load_clips(std::path::Path::new("../shared/data/motions")).unwrap();
    let seeds: u64 = std::env::var("SEEDS").map(|s| s.parse().unwrap()).unwrap_or(40);
    let exact = std::env::var("EXACT").is_ok();
    let suite = if std::env::var("CURVE").is_ok() { Suite::Curve } else { Suite::MocapJoint };
    for seed in 0..seeds {
        let (name, opts) = case_options(suite, seed, 1.0, viewsync_app::synth::NoiseUnits::Pixels, &clips);
        let mut case = synthesize(&opts).unwrap();
        let clean = synthesize(&SynthOptions { noise: 0.0, ..opts.clone() }).unwrap();
        let exact_an = clean.anchors.clone();
        if exact {
            case.anchors = clean.anchors.clone();
        }
        let prep = prepare(&case.a, &case.b, Some(&case.anchors), true).unwrap();
        let (a, b, noise) = epipolar_inputs(&prep);
        let an: Vec<_> = prep.anchors_px.as_ref().unwrap().a.iter().copied().zip(prep.anchors_px.as_ref().unwrap().b.iter().copied()).collect();
        let ex: Vec<_> = exact_an.a.iter().copied().zip(exact_an.b.iter().copied()).collect();
        let ftrue = CameraModel::Perspective.from_anchors(&ex).unwrap();
        let f0 = CameraModel::Perspective.from_anchors(&an).unwrap();
        let ropts = RefineOptions { noise_px: Some(noise), ..RefineOptions::default() };
        let r = refine(&a, &b, &an, f0, &ropts, 3.0).unwrap();
        let (n, m) = (a.len(), b.len());
        let truth: Vec<f64> = case.truth.frame_b.clone();
        let acc = |t: &[f64]| t.iter().zip(&truth).filter(|(x, y)| (*x - *y).abs() <= 1.0).count() as f64 / n as f64 * 100.0;
        let prior = WarpPrior::default();
        let energy = |f: &nalgebra::Matrix3<f64>, band: Option<&[(f64, f64)]>| {
            let sigma = noise.max(0.05);
            let (t2, s2) = ((3.0 * sigma).powi(2), 2.0 * sigma * sigma);
            let data = |i: usize, t: f64| {
                let (pa, pb) = (a.frame(i)[0], b.interpolate(0, t));
                sampson(f, pa, pb).powi(2).min(t2) / s2
            };
            smooth_warp(n, m, band, &data, &prior).unwrap()
        };
        let top = (m - 1) as f64;
        let tb: Vec<(f64, f64)> = truth.iter().enumerate().map(|(i, &t)| if i == 0 { (0.0, 0.0) } else if i + 1 == n { (top, top) } else { ((t - 0.6).max(0.0), (t + 0.6).min(top)) }).collect();
        let full_r = energy(&r.f, None);
        let tr_r = energy(&r.f, Some(&tb));
        let full_t = energy(&ftrue, None);
        let tr_t = energy(&ftrue, Some(&tb));
        // F error: mean sampson of clean track pairs at truth under r.f
        let fe = |f: &nalgebra::Matrix3<f64>| {
            let ca = prepare(&clean.a, &clean.b, None, false).unwrap();
            let mut s = 0.0;
            for i in 0..n { s += sampson(f, ca.a_px.frame(i)[0], ca.b_px.interpolate(0, truth[i])).abs(); }
            s / n as f64
        };
        println!("{name:28} acc {:5.1} | F_r: full {:7.1} acc {:5.1} truthband {:7.1} | F_true: full {:7.1} acc {:5.1} truthband {:7.1} | ferr r {:.2} f0 {:.2}",
            acc(&r.times), full_r.total, acc(&full_r.times), tr_r.total, full_t.total, acc(&full_t.times), tr_t.total, fe(&r.f), fe(&f0));
    }
}
