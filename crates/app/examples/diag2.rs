use rand::SeedableRng;
use rand_distr::{Distribution, Normal};
use rayon::prelude::*;
use viewsync_app::align::{epipolar_inputs, prepare};
use viewsync_app::eval::{case_options, load_clips, Suite};
use viewsync_app::synth::{synthesize, SynthOptions};
use viewsync_core::epipolar::{refine, RefineOptions};
use viewsync_core::geometry::{sampson, CameraModel};
use viewsync_core::warp::{smooth_warp, WarpPrior};

fn env<T: std::str::FromStr>(k: &str, d: T) -> T {
    std::env::var(k).ok().and_then(|v| v.parse().ok()).unwrap_or(d)
}

fn main() {
    let clips = load_clips(std::path::Path::new("../shared/data/motions")).unwrap();
    let seeds: u64 = env("SEEDS", 40);
    let suite = if std::env::var("CURVE").is_ok() { Suite::Curve } else { Suite::MocapJoint };
    let rounds: usize = env("ROUNDS", 6);
    let popn: usize = env("POP", 16);
    let elite_n: usize = env("ELITE", 4);
    let aw: f64 = env("AW", 1.0);
    let bandw: f64 = env("BAND", 12.0);
    let sq: usize = env("SQ", 4);
    let res: Vec<(String, f64, f64, f64, f64)> = (0..seeds).into_par_iter().map(|seed| {
        let (name, opts) = case_options(suite, seed, 1.0, viewsync_app::synth::NoiseUnits::Pixels, &clips);
        let case = synthesize(&opts).unwrap();
        let clean = synthesize(&SynthOptions { noise: 0.0, ..opts.clone() }).unwrap();
        let prep = prepare(&case.a, &case.b, Some(&case.anchors), true).unwrap();
        let (a, b, noise) = epipolar_inputs(&prep);
        let raw_noise = noise / 0.6;
        let an: Vec<_> = prep.anchors_px.as_ref().unwrap().a.iter().copied().zip(prep.anchors_px.as_ref().unwrap().b.iter().copied()).collect();
        let ex: Vec<_> = clean.anchors.a.iter().copied().zip(clean.anchors.b.iter().copied()).collect();
        let ftrue = CameraModel::Perspective.from_anchors(&ex).unwrap();
        let f0 = CameraModel::Perspective.from_anchors(&an).unwrap();
        let ropts = RefineOptions { noise_px: Some(noise), ..RefineOptions::default() };
        let r = refine(&a, &b, &an, f0, &ropts, 3.0).unwrap();
        let (n, m) = (a.len(), b.len());
        let truth: Vec<f64> = case.truth.frame_b.clone();
        let acc = |t: &[f64]| t.iter().zip(&truth).filter(|(x, y)| (x.round() - *y).abs() <= 1.0).count() as f64 / n as f64 * 100.0;
        let top = (m - 1) as f64;
        let band: Vec<(f64, f64)> = r.times.iter().map(|&t| ((t - bandw).max(0.0), (t + bandw).min(top))).collect();
        let mut band = band; band[0].0 = 0.0; band[n-1].1 = top;
        let sprior = WarpPrior { subdivisions: sq, ..WarpPrior::default() };
        let sigma = noise.max(0.05);
        let (t2, s2) = ((3.0 * sigma).powi(2), 2.0 * sigma * sigma);
        let sa2 = 2.0 * raw_noise * raw_noise;
        let energy = |f: &nalgebra::Matrix3<f64>, prior: &WarpPrior| {
            let data = |i: usize, t: f64| {
                let (pa, pb) = (a.frame(i)[0], b.interpolate(0, t));
                sampson(f, pa, pb).powi(2).min(t2) / s2
            };
            let w = smooth_warp(n, m, Some(&band), &data, prior).unwrap();
            let anc: f64 = an.iter().map(|&(p, q)| sampson(f, p, q).powi(2) / sa2).sum();
            (w.total + aw * anc, w)
        };
        // CE search
        let k = an.len();
        let flat: Vec<f64> = an.iter().flat_map(|&(p, q)| [p[0], p[1], q[0], q[1]]).collect();
        let mut mean = flat.clone();
        let sig0 = 1.5 * raw_noise.max(0.5);
        let mut spread = vec![sig0; flat.len()];
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let nd = Normal::new(0.0, 1.0).unwrap();
        let mut best = (energy(&r.f, &sprior).0, r.f);
        let ones = vec![1.0; k];
        let mode_normal = std::env::var("NORMAL").is_ok();
        // normal-offset parametrisation around r.f
        let ft = r.f.transpose();
        let base: Vec<([f64;2],[f64;2],[f64;2])> = an.iter().map(|&(p, q)| {
            let l = ft * nalgebra::Vector3::new(p[0], p[1], 1.0);
            let nn = l[0].hypot(l[1]);
            let nv = [l[0]/nn, l[1]/nn];
            let d = (l[0]*q[0] + l[1]*q[1] + l[2]) / nn;
            (p, [q[0] - d*nv[0], q[1] - d*nv[1]], nv)
        }).collect();
        if mode_normal {
            mean = vec![0.0; k];
            spread = vec![sig0; k];
        }
        for _ in 0..rounds {
            if mode_normal {
                let mut pop: Vec<(f64, Vec<f64>, nalgebra::Matrix3<f64>)> = (0..popn).map(|_| {
                    let v: Vec<f64> = mean.iter().zip(&spread).map(|(m, s)| m + s * nd.sample(&mut rng)).collect();
                    let pairs: Vec<_> = (0..k).map(|i| { let (p, c, nv) = base[i]; (p, [c[0] + v[i]*nv[0], c[1] + v[i]*nv[1]]) }).collect();
                    let f = CameraModel::Perspective.fit(&pairs, &ones);
                    (energy(&f, &sprior).0, v, f)
                }).collect();
                pop.sort_by(|x, y| x.0.total_cmp(&y.0));
                if pop[0].0 < best.0 { best = (pop[0].0, pop[0].2); }
                let el = &pop[..elite_n];
                for d in 0..mean.len() {
                    let mu = el.iter().map(|e| e.1[d]).sum::<f64>() / el.len() as f64;
                    let var = el.iter().map(|e| (e.1[d] - mu).powi(2)).sum::<f64>() / el.len() as f64;
                    mean[d] = mu; spread[d] = var.sqrt().max(0.05 * sig0);
                }
                continue;
            }
            let mut pop: Vec<(f64, Vec<f64>, nalgebra::Matrix3<f64>)> = (0..popn).map(|_| {
                let v: Vec<f64> = mean.iter().zip(&spread).map(|(m, s)| m + s * nd.sample(&mut rng)).collect();
                let pairs: Vec<_> = (0..k).map(|i| ([v[4*i], v[4*i+1]], [v[4*i+2], v[4*i+3]])).collect();
                let f = CameraModel::Perspective.fit(&pairs, &ones);
                (energy(&f, &sprior).0, v, f)
            }).collect();
            pop.sort_by(|x, y| x.0.total_cmp(&y.0));
            if pop[0].0 < best.0 { best = (pop[0].0, pop[0].2); }
            let el = &pop[..elite_n];
            for d in 0..mean.len() {
                let mu = el.iter().map(|e| e.1[d]).sum::<f64>() / el.len() as f64;
                let var = el.iter().map(|e| (e.1[d] - mu).powi(2)).sum::<f64>() / el.len() as f64;
                mean[d] = mu; spread[d] = var.sqrt().max(0.05 * sig0);
            }
        }
        let fprior = WarpPrior::default();
        let (_, wr) = energy(&r.f, &fprior);
        let (_, wb) = energy(&best.1, &fprior);
        let (et, wt) = energy(&ftrue, &fprior);
        let er = energy(&r.f, &fprior).0; let eb = energy(&best.1, &fprior).0;
        eprintln!("{name} E r.f {er:.1} (w {:.1}) best {eb:.1} true {et:.1} (w {:.1})", wr.total, wt.total);
        let pt = viewsync_core::epipolar::path_times(&r.alignment.path, n); let path_acc = acc(&pt); eprintln!("{name} subframe {:.1} path {:.1}", acc(&r.times), path_acc);
        (name, path_acc, acc(&wr.times), acc(&wb.times), acc(&wt.times))
    }).collect();
    let mut cols = [vec![], vec![], vec![], vec![]];
    for (name, x, y, z, w) in &res {
        println!("{name:28} refine {x:5.1} warp(r.f) {y:5.1} searched {z:5.1} true {w:5.1}");
        cols[0].push(*x); cols[1].push(*y); cols[2].push(*z); cols[3].push(*w);
    }
    for c in cols.iter_mut() {
        c.sort_by(|a, b| a.total_cmp(b));
        let med = (c[c.len() / 2] + c[(c.len() - 1) / 2]) / 2.0;
        let mean = c.iter().sum::<f64>() / c.len() as f64;
        print!("median {med:5.1} mean {mean:5.1} | ");
    }
    println!();
}
