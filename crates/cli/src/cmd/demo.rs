//! `viewsync demo`: the main job on bundled data, end to end.
use anyhow::{Context, Result};
use clap::Args;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use viewsync_io::anchors::write_anchors;
use viewsync_io::motion::parse_motion;
use viewsync_io::path::{write_alignment, write_ground_truth, write_mapping};
use viewsync_io::track::write_track;
use viewsync_lab::score::{errors, score_spanning_path};
use viewsync_pipeline::{AlignOptions, Aligner, Method, Par};
use viewsync_report::plot;
use viewsync_synth::{synthesize, NoiseUnits, Source, SynthOptions, DEFAULT_ANCHORS};

/// Arguments of `viewsync demo`.
#[derive(Args)]
pub struct DemoArgs {
    /// Output folder.
    #[arg(short = 'o', long = "output", default_value = "demo-out")]
    pub output: PathBuf,
    /// Random seed of the generated case.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
}

/// The bundled clip (DeepMimic `dance_a`, MIT; see data/motions/README.md).
pub static CLIP: &str = include_str!("../../../../data/motions/dance_a.csv");
/// The demo's points and noise: what a coach would mark (head, wrists, ankles) with 2 px of
/// tracker noise.
const JOINTS: [&str; 5] = ["head", "left_wrist", "right_wrist", "left_ankle", "right_ankle"];
const NOISE_PX: f64 = 2.0;

/// `viewsync demo`.
pub fn run(dir: &Path, seed: u64, par: Par) -> Result<ExitCode> {
    let motion = parse_motion(CLIP.as_bytes(), "bundled dance_a.csv")?;
    let case = synthesize(&SynthOptions {
        source: Source::Motion {
            motion,
            points: JOINTS.map(String::from).to_vec(),
        },
        seed,
        noise: NOISE_PX,
        noise_units: NoiseUnits::Pixels,
        anchors: DEFAULT_ANCHORS,
        pause: true,
        excerpt: None,
        glitches: (0.0, 0.0),
        focal_scale: 1.0,
        deviation: None,
        affine: false,
        continuous_rate: false,
        rate: None,
        timing: Default::default(),
    })?;
    std::fs::create_dir_all(dir).with_context(|| format!("{}: cannot create folder", dir.display()))?;
    write_track(&dir.join("A.csv"), &case.a)?;
    write_track(&dir.join("B.csv"), &case.b)?;
    write_anchors(&dir.join("anchors.csv"), &case.anchors)?;
    write_ground_truth(&dir.join("gt.csv"), &case.truth)?;
    outln!(
        "demo: dance_a ({}) seen from two cameras {:.0}° apart, A {} frames, B {} frames (time-warped, with a pause), {NOISE_PX} px noise, {} anchors",
        JOINTS.join(", "),
        case.view_angle_deg,
        case.a.len(),
        case.b.len(),
        case.anchors.a.len()
    );
    let mut report = String::from("| method | ≤1 frame % | ≤2 frames % | MAE (frames) |\n|---|---|---|---|\n");
    let methods = [
        ("default", AlignOptions::default()),
        ("rank", AlignOptions::with_method(Method::Rank(Default::default()))),
        (
            "euclidean",
            AlignOptions::with_method(Method::Euclidean(Default::default())),
        ),
    ];
    for (name, opts) in methods {
        let out = Aligner::new(opts.clone())
            .with_par(par)
            .align(&case.a, &case.b, Some(&case.anchors))?;
        let score = score_spanning_path(&out.rows, &case.truth)?;
        write_alignment(&dir.join(format!("path_{name}.csv")), &out.rows)?;
        write_mapping(&dir.join(format!("mapping_{name}.csv")), &out.mapping)?;
        super::align::draw_alignment_plot(
            &dir.join(format!("cost_{name}.png")),
            &case.a,
            &case.b,
            Some(&case.anchors),
            &out,
            Some(&case.truth),
        )?;
        let e = errors(&out.mapping, &case.truth)?;
        plot::histogram(
            &dir.join(format!("errors_{name}.png")),
            &format!("{} error histogram", opts.label()),
            &e,
        )?;
        viewsync_io::atomic::write_bytes(
            &dir.join(format!("score_{name}.json")),
            serde_json::to_string_pretty(&score)?.as_bytes(),
        )?;
        report.push_str(&format!(
            "| {} | {:.1} | {:.1} | {:.2} |\n",
            opts.label(),
            score.within_1,
            score.within_2,
            score.mean_abs_error
        ));
    }
    outln!("{report}");
    outln!(
        "wrote {}: A.csv B.csv anchors.csv gt.csv, path_*.csv, mapping_*.csv, cost_*.png, errors_*.png, score_*.json",
        dir.display()
    );
    match video(dir, &case) {
        Ok(line) => report.push_str(&format!("\n{line}\n")),
        Err(e) if crate::errors::is_tool_missing(&e) => {
            outln!("demo: skipping the video part: {e:#}");
        }
        Err(e) => return Err(e),
    }
    match real(dir) {
        Ok(Some(text)) => report.push_str(&format!("\n{text}\n")),
        Ok(None) => outln!("demo: skipping the real footage: data/real/pose2sim_demo/ not found"),
        Err(e) if crate::errors::is_tool_missing(&e) || crate::errors::is_pose_runtime_missing(&e) => {
            outln!("demo: skipping the real footage: {e:#}");
        }
        Err(e) => return Err(e),
    }
    viewsync_io::atomic::write_bytes(&dir.join("summary.md"), report.as_bytes())?;
    Ok(ExitCode::SUCCESS)
}

/// The bundled real footage (the Pose2Sim demo: four synchronous 60 fps cameras), found beside
/// the sources or under the working directory.
pub fn real_footage() -> Option<PathBuf> {
    let rel = Path::new("data/real/pose2sim_demo");
    [
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..").join(rel),
        rel.to_path_buf(),
    ]
    .into_iter()
    .find(|d| d.join("cam01.mp4").is_file())
    .map(|d| d.canonicalize().unwrap_or(d))
}

/// Real footage end to end, as a user runs it: the four videos → body keypoints (`pose`) →
/// `sync` → `real/synced.mp4` and `real/offsets.csv`; the figures against the truth (the
/// cameras are synchronous: every offset 0).
fn real(dir: &Path) -> Result<Option<String>> {
    use clap::{Args, FromArgMatches};
    let Some(src) = real_footage() else { return Ok(None) };
    let out = dir.join("real");
    let videos: Vec<PathBuf> = (1..=4).map(|k| src.join(format!("cam0{k}.mp4"))).collect();
    outln!(
        "demo: real footage: {} (4 cameras, 60 fps, one performer; truth: offset 0)",
        src.display()
    );
    let mut argv: Vec<String> = vec!["sync".into()];
    argv.extend(videos.iter().map(|v| v.display().to_string()));
    argv.extend(["-o".into(), out.display().to_string()]);
    argv.extend(["--keep-tracks".into(), out.display().to_string()]);
    std::fs::create_dir_all(&out).with_context(|| format!("{}: cannot create folder", out.display()))?;
    let cmd = super::sync::SyncArgs::augment_args(clap::Command::new("sync"));
    let args = super::sync::SyncArgs::from_arg_matches(&cmd.get_matches_from(argv))?;
    super::sync::run(args, None)?;
    let offsets = std::fs::read_to_string(out.join("offsets.csv"))?;
    let to_ref = std::fs::read_to_string(out.join("to_reference.csv"))?;
    let mut within: std::collections::BTreeMap<String, (usize, usize)> = Default::default();
    for l in to_ref.lines().skip(1) {
        let f: Vec<&str> = l.split(',').collect();
        if let (Some(name), Some(Ok(fr)), Some(Ok(r))) = (
            f.first(),
            f.get(1).map(|v| v.parse::<f64>()),
            f.get(2).map(|v| v.parse::<f64>()),
        ) {
            let e = within.entry(name.to_string()).or_default();
            e.1 += 1;
            if (r - fr).abs() <= 1.0 {
                e.0 += 1;
            }
        }
    }
    let offs: Vec<String> = offsets
        .lines()
        .skip(1)
        .filter_map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            Some(format!("{} {:+.2}", f.first()?, f.get(1)?.parse::<f64>().ok()?))
        })
        .collect();
    let pct: Vec<String> = within
        .iter()
        .map(|(n, (k, t))| format!("{n} {:.0} %", 100.0 * *k as f64 / (*t).max(1) as f64))
        .collect();
    let line = format!(
        "real footage: offsets (frames; truth 0) {}; frames within 1 frame of the truth {}; {}/synced.mp4",
        offs.join(", "),
        pct.join(", "),
        out.display()
    );
    outln!("{line}");
    Ok(Some(line))
}

/// The same case as videos: render both views (H.264), track the markers with mean shift,
/// align the tracked points, score, and render the synchronized pair and a key-frame strip.
fn video(dir: &Path, case: &viewsync_synth::SynthCase) -> Result<String> {
    use viewsync_lab::video_eval::{quantile, track_case};
    use viewsync_vision::render::{render, RenderOptions, VideoInput};
    let tc = track_case(case, dir)?;
    let [ta, tb] = &tc.tracked;
    for (name, tv) in [("A", ta), ("B", tb)] {
        write_track(&dir.join(format!("tracked_{name}.csv")), &tv.track)?;
    }
    let out = Aligner::new(AlignOptions::default()).align(&ta.track, &tb.track, Some(&case.anchors))?;
    let path = dir.join("path_tracked.csv");
    write_alignment(&path, &out.rows)?;
    let score = score_spanning_path(&out.rows, &case.truth)?;
    let median = quantile(&mut tc.errors.clone(), 0.5);
    let written = &tc.videos;
    let summary = render(
        &RenderOptions {
            reference: written[0].clone(),
            reference_track: Some(ta.track.clone()),
            videos: vec![VideoInput {
                video: written[1].clone(),
                path: path.clone(),
                track: Some(tb.track.clone()),
            }],
            output: Some(dir.join("synced.mp4")),
            strip: Some((6, dir.join("strip.png"))),
            mosaic_size: Default::default(),
        },
        &|_, _| {},
    )?;
    let line = format!(
        "video: A.mp4 and B.mp4 (H.264), markers tracked with mean shift: median error {median:.2} px; tracked points aligned: {:.1} % of frames within 1 frame; synced.mp4 ({} frames, {}×{}) and strip.png",
        score.within_1, summary.frames, summary.size.0, summary.size.1
    );
    outln!("{line}");
    outln!(
        "wrote {}: A.mp4 B.mp4 tracked_A.csv tracked_B.csv path_tracked.csv synced.mp4 strip.png summary.md",
        dir.display()
    );
    Ok(line)
}
