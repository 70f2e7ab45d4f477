//! `viewsync eval`: methods × noise × seeds on generated cases.
use crate::progress;
use anyhow::{bail, Context, Result};
use clap::Args;
use std::path::PathBuf;
use std::process::ExitCode;
use viewsync_lab::eval::{self, EvalConfig, Suite};
use viewsync_synth::NoiseUnits;

#[derive(Args)]
pub struct EvalArgs {
    /// Case families: curve, mocap-joint (one joint, anchors), joints5 (head, wrists, ankles,
    /// anchors), joints18-noanchors (all 18 joints, no anchors), excerpt, glitches; also affine
    /// (18 joints, no anchors, cameras of one event: affine time, partial overlap), rates (the
    /// same, rates drawn continuously in 0.8–1.25 on even seeds), occlusion (affine cases where
    /// one view misses the body or the legs for 10–60 frames, starts late or ends early),
    /// people (two people in four cameras, each camera listing them in its own order: the
    /// same one must be followed in all), people-real (the demo's cameras, --real, with another
    /// camera's performer pasted into one as a second person), time (cameras at a variable
    /// frame rate or dropping frames, tracks with frame times: aligned in time against frame
    /// numbers taken for time), time-varied (the same at other jitters, drops and runs) and
    /// real (the demo's footage, --real).
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "curve,mocap-joint,joints5,joints18-noanchors,excerpt,glitches"
    )]
    suite: Vec<String>,
    /// Folder of the real-footage suite's camera tracks (`--suite real`).
    #[arg(long, default_value = "data/real/pose2sim_demo/keypoints")]
    pub real: PathBuf,
    /// Noise levels (px, or normalised units with --paper).
    #[arg(long, value_delimiter = ',')]
    noise: Option<Vec<f64>>,
    /// Seeds per cell.
    #[arg(long, default_value_t = 10)]
    seeds: u64,
    /// Method labels, e.g. rank, rank+eq6, rank+eq6+pyr3seed, rank+raw, euclidean, fmatrix, linear.
    #[arg(long, value_delimiter = ',')]
    methods: Option<Vec<String>>,
    /// Folder with the motion clips (as shared/data/motions).
    #[arg(long, default_value = "data/motions")]
    motions: PathBuf,
    /// Reproduce the paper's Table 1 / Fig. 2: the curve, σ = 0 and 1e-5 in normalised units,
    /// the rank and F-matrix methods, with error histograms.
    #[arg(long)]
    paper: bool,
    /// Also write every case's scores as JSON.
    #[arg(long)]
    json: Option<PathBuf>,
    /// Noise-free anchors for the aligners (tracks stay noisy): the ceiling with exact geometry.
    #[arg(long)]
    exact_anchors: bool,
    /// Multiply every coordinate (both views, the anchors) by this before aligning: other
    /// units (1/640 for coordinates in 0..1), for the invariance to them.
    #[arg(long, default_value_t = 1.0, allow_negative_numbers = true)]
    coord_scale: f64,
    /// Then add this to every coordinate (a far origin).
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    coord_shift: f64,
}

pub fn run(mut args: EvalArgs, threads: Option<usize>) -> Result<ExitCode> {
    if !(args.coord_scale.is_finite() && args.coord_scale > 0.0 && args.coord_shift.is_finite()) {
        bail!(
            "--coord-scale must be a positive number and --coord-shift a finite one (got {} and {})",
            args.coord_scale,
            args.coord_shift
        );
    }
    let real = args.suite.iter().any(|s| s == "real");
    if let Some(j) = &args.json {
        // The real suite's cases go beside the file; both are checked before hours of work.
        let beside = j.with_extension("real.json");
        let mut outputs = vec![(j.as_path(), crate::args::Kind::Data)];
        if real {
            outputs.push((beside.as_path(), crate::args::Kind::Data));
        }
        let people = j.with_extension("people.json");
        let time = j.with_extension("time.json");
        if args.suite.iter().any(|s| s == "time" || s == "time-varied") {
            outputs.push((time.as_path(), crate::args::Kind::Data));
        }
        if args.suite.iter().any(|s| s == "people") {
            outputs.push((people.as_path(), crate::args::Kind::Data));
        }
        let people_real = j.with_extension("people-real.json");
        if args.suite.iter().any(|s| s == "people-real") {
            outputs.push((people_real.as_path(), crate::args::Kind::Data));
        }
        crate::args::refuse_outputs(&outputs, &[&args.real, &args.motions])?;
    }
    if real {
        let bar = progress::Progress::new(Some("{bar:40} {pos}/{len} real cases {elapsed}"));
        let t0 = std::time::Instant::now();
        let cases = viewsync_lab::real_eval::run(&args.real, crate::args::par(threads), &|k, n| bar.set(k, n))?;
        bar.finish();
        outln!("{}", viewsync_lab::real_eval::table(&cases));
        eprintln!(
            "viewsync: eval: {} real cases in {:.1} s",
            cases.len(),
            t0.elapsed().as_secs_f64()
        );
        if let Some(j) = &args.json {
            viewsync_io::atomic::write_bytes(
                &j.with_extension("real.json"),
                serde_json::to_string_pretty(&cases)?.as_bytes(),
            )?;
        }
        args.suite.retain(|s| s != "real");
        if args.suite.is_empty() {
            return Ok(ExitCode::SUCCESS);
        }
    }
    if args.suite.iter().any(|s| s == "people-real") {
        let aligner = viewsync_pipeline::Aligner::new(viewsync_pipeline::AlignOptions::default())
            .with_par(crate::args::par(threads));
        let bar = progress::Progress::new(Some("{bar:40} {pos}/{len} people-real cases {elapsed}"));
        let t0 = std::time::Instant::now();
        let cases = viewsync_lab::people_real::run(&args.real, &aligner, &|k, n| bar.set(k, n))?;
        bar.finish();
        outln!("{}", viewsync_lab::people_real::table(&cases));
        eprintln!(
            "viewsync: eval: {} people-real cases in {:.1} s",
            cases.len(),
            t0.elapsed().as_secs_f64()
        );
        if let Some(j) = &args.json {
            viewsync_io::atomic::write_bytes(
                &j.with_extension("people-real.json"),
                serde_json::to_string_pretty(&cases)?.as_bytes(),
            )?;
        }
        args.suite.retain(|s| s != "people-real");
        if args.suite.is_empty() {
            return Ok(ExitCode::SUCCESS);
        }
    }
    if args.suite.iter().any(|s| s == "time" || s == "time-varied") {
        let clips = viewsync_lab::eval::load_clips(&args.motions)?;
        let aligner = viewsync_pipeline::Aligner::new(viewsync_pipeline::AlignOptions::default())
            .with_par(crate::args::par(threads));
        let mut variants = Vec::new();
        if args.suite.iter().any(|s| s == "time") {
            variants.extend(viewsync_lab::time_eval::VARIANTS);
        }
        if args.suite.iter().any(|s| s == "time-varied") {
            variants.extend(viewsync_lab::time_eval::VARIED);
        }
        let noises = args.noise.clone().unwrap_or_else(|| vec![1.0]);
        let mut all = Vec::new();
        for &noise in &noises {
            let bar = progress::Progress::new(Some("{bar:40} {pos}/{len} timed cases {elapsed}"));
            let t0 = std::time::Instant::now();
            let cases =
                viewsync_lab::time_eval::run(&clips, &variants, args.seeds, noise, &aligner, &|k, n| bar.set(k, n))?;
            bar.finish();
            outln!("{}", viewsync_lab::time_eval::table(&cases, noise));
            eprintln!(
                "viewsync: eval: {} timed cases at {noise} px in {:.1} s",
                cases.len(),
                t0.elapsed().as_secs_f64()
            );
            all.push((noise, cases));
        }
        if let Some(j) = &args.json {
            viewsync_io::atomic::write_bytes(
                &j.with_extension("time.json"),
                serde_json::to_string_pretty(&all)?.as_bytes(),
            )?;
        }
        args.suite.retain(|s| s != "time" && s != "time-varied");
        if args.suite.is_empty() {
            return Ok(ExitCode::SUCCESS);
        }
    }
    if args.suite.iter().any(|s| s == "people") {
        let clips = viewsync_lab::eval::load_clips(&args.motions)?;
        let aligner = viewsync_pipeline::Aligner::new(viewsync_pipeline::AlignOptions::default())
            .with_par(crate::args::par(threads));
        let noises = args.noise.clone().unwrap_or_else(|| vec![1.0, 2.0]);
        let mut all = Vec::new();
        for &noise in &noises {
            let bar = progress::Progress::new(Some("{bar:40} {pos}/{len} people cases {elapsed}"));
            let t0 = std::time::Instant::now();
            let cases = viewsync_lab::people_eval::run(&clips, args.seeds, noise, &aligner, &|k, n| bar.set(k, n))?;
            bar.finish();
            outln!("{}", viewsync_lab::people_eval::table(&cases, noise));
            eprintln!(
                "viewsync: eval: {} people cases at {noise} px in {:.1} s",
                cases.len(),
                t0.elapsed().as_secs_f64()
            );
            all.push((noise, cases));
        }
        if let Some(j) = &args.json {
            viewsync_io::atomic::write_bytes(
                &j.with_extension("people.json"),
                serde_json::to_string_pretty(&all)?.as_bytes(),
            )?;
        }
        args.suite.retain(|s| s != "people");
        if args.suite.is_empty() {
            return Ok(ExitCode::SUCCESS);
        }
    }
    let suites: Vec<Suite> = args
        .suite
        .iter()
        .map(|s| {
            Suite::parse(s).with_context(|| {
                format!(
                    "unknown --suite '{s}': use curve, mocap-joint, joints5, joints18-noanchors, excerpt, glitches, affine, rates, occlusion, people, people-real, time, time-varied or real"
                )
            })
        })
        .collect::<Result<_>>()?;
    let cfg = if args.paper {
        EvalConfig {
            suites: vec![Suite::Curve],
            noises: args.noise.unwrap_or_else(|| vec![0.0, 1e-5]),
            noise_units: NoiseUnits::Normalized,
            seeds: args.seeds,
            methods: args.methods.unwrap_or_else(|| {
                ["rank+raw", "rank", "rank+eq6+pyr3seed", "fmatrix"]
                    .map(String::from)
                    .to_vec()
            }),
            motions_dir: args.motions,
            exact_anchors: args.exact_anchors,
            coordinates: (args.coord_scale, args.coord_shift),
        }
    } else {
        EvalConfig {
            suites,
            noises: args.noise.unwrap_or_else(|| vec![0.0, 0.5, 1.0, 2.0, 4.0]),
            noise_units: NoiseUnits::Pixels,
            seeds: args.seeds,
            methods: args
                .methods
                .unwrap_or_else(|| eval::DEFAULT_METHODS.map(String::from).to_vec()),
            motions_dir: args.motions,
            exact_anchors: args.exact_anchors,
            coordinates: (args.coord_scale, args.coord_shift),
        }
    };
    let bar = progress::Progress::new(Some("{bar:40} {pos}/{len} cases {elapsed}"));
    let progress = |k: usize, total: usize| bar.set(k, total);
    let t0 = std::time::Instant::now();
    let results = eval::run(&cfg, crate::args::par(threads), &progress)?;
    bar.finish();
    let rows = eval::summarize(&cfg, &results);
    outln!("{}", eval::table(&rows, cfg.noise_units));
    if let Some(t) = eval::time_model_table(&results) {
        outln!("Time models chosen (the default method's `auto`), and the affine cases' errors:\n");
        outln!("{t}");
    }
    if let Some(t) = eval::reliability_table(&results) {
        outln!("Reliability of the confidence (every case of the methods that estimate one):\n");
        outln!("{t}");
    }
    if args.paper {
        outln!("Error histograms over all seeds (frames of A per integer error, the paper's Fig. 2):\n");
        outln!("{}", eval::error_histograms(&cfg, &results));
    }
    for r in results.iter().filter(|r| r.score.is_err()).take(5) {
        eprintln!(
            "viewsync: note: {} seed {} σ={} {}: {}",
            r.case,
            r.seed,
            r.noise,
            r.method,
            r.score.as_ref().err().map_or("", |s| s)
        );
    }
    eprintln!(
        "viewsync: eval: {} cases × {} methods in {:.1} s",
        results.len() / cfg.methods.len().max(1),
        cfg.methods.len(),
        t0.elapsed().as_secs_f64()
    );
    if let Some(j) = &args.json {
        let text = serde_json::to_string_pretty(&serde_json::json!({ "rows": rows, "cases": results }))?;
        viewsync_io::atomic::write_bytes(j, text.as_bytes())?;
    }
    Ok(ExitCode::SUCCESS)
}
