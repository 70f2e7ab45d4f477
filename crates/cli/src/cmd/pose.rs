//! `viewsync pose`: body keypoints from a real video (MediaPipe Pose, offline), one person
//! chosen and followed through the clip, written as a track CSV.
use crate::progress::Progress;
use anyhow::{bail, Result};
use clap::Args;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use viewsync_vision::pose::{
    estimate, estimate_all, CacheStatus, CacheUse, PersonChoice, PoseOutput, PoseParams, DEFAULT_MIN_VISIBILITY,
};

/// The pose options shared by `pose` and by every command that accepts a video for a track.
#[derive(Args, Clone, Debug)]
pub struct PoseFlags {
    /// Whom to follow when several people are in view: `auto` (the person who moves most
    /// relative to their body size; `sync` and `align` make it the same person in every camera,
    /// by the geometry) or K, the K-th of the ranking printed by `pose` (0 = auto's choice).
    /// `sync` and `align` also take one per camera, `NAME=K,NAME=K` (the others auto). For
    /// pose files (OpenPose, COCO) read alone: the person's index in the file (auto = 0).
    #[arg(long, default_value = "auto", value_name = "auto|K|NAME=K,...")]
    pub person: String,
    /// Videos: estimate every N-th frame only (faster; the track keeps the video's frame numbers).
    #[arg(long, default_value_t = 1, value_name = "N")]
    pub every: usize,
    /// Videos: all 33 MediaPipe landmarks instead of the 17 COCO keypoints.
    #[arg(long)]
    pub all_landmarks: bool,
    /// Videos: landmarks below this visibility are written as missing.
    #[arg(long, default_value_t = DEFAULT_MIN_VISIBILITY)]
    pub min_visibility: f64,
    /// Videos: compute the keypoints again instead of reading them from the cache
    /// ($VIEWSYNC_CACHE_DIR, else $XDG_CACHE_HOME/viewsync or ~/.cache/viewsync; `viewsync
    /// cache clear` empties it), and do not keep them.
    #[arg(long)]
    pub no_cache: bool,
}

/// `--person` as written: one choice for every input, or one per camera.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum PersonSpec {
    /// The same choice for every input (`auto` or `K`).
    All(PersonChoice),
    /// `NAME=K` per camera (the others automatic).
    PerCamera(Vec<(String, usize)>),
}

impl PoseFlags {
    /// `--person` parsed.
    pub fn spec(&self) -> Result<PersonSpec> {
        let s = self.person.trim();
        if !s.contains('=') {
            return Ok(PersonSpec::All(match s {
                "auto" => PersonChoice::Auto,
                k => match k.parse::<usize>() {
                    Ok(k) => PersonChoice::Rank(k),
                    Err(_) => bail!("--person '{k}': use auto, a number (0, 1, …) or NAME=K,NAME=K"),
                },
            }));
        }
        let mut out: Vec<(String, usize)> = Vec::new();
        for part in s.split(',').map(str::trim).filter(|p| !p.is_empty()) {
            let Some((name, k)) = part.split_once('=') else {
                bail!("--person '{part}': each camera's choice is NAME=K (e.g. cam01=1)");
            };
            let Ok(k) = k.trim().parse::<usize>() else {
                bail!("--person '{part}': K must be a number (0, 1, …)");
            };
            let name = name.trim().to_string();
            if out.iter().any(|(n, _)| *n == name) {
                bail!("--person: '{name}' is given twice");
            }
            out.push((name, k));
        }
        Ok(PersonSpec::PerCamera(out))
    }

    /// `--person` as one choice (the commands that read one input at a time).
    pub fn choice(&self) -> Result<PersonChoice> {
        match self.spec()? {
            PersonSpec::All(c) => Ok(c),
            PersonSpec::PerCamera(_) => bail!(
                "--person '{}': a choice per camera (NAME=K) is for sync and align; use auto or K",
                self.person
            ),
        }
    }

    /// The library's parameters for finding everyone (the choice is made afterwards).
    pub fn params_for_all(&self) -> Result<PoseParams> {
        self.spec()?;
        PoseFlags {
            person: "auto".into(),
            ..self.clone()
        }
        .params()
    }

    /// The library's parameters.
    pub fn params(&self) -> Result<PoseParams> {
        if self.every == 0 {
            bail!("--every must be at least 1");
        }
        if !(0.0..=1.0).contains(&self.min_visibility) {
            bail!("--min-visibility must be within 0..1");
        }
        Ok(PoseParams {
            person: self.choice()?,
            every: self.every,
            all_landmarks: self.all_landmarks,
            min_visibility: self.min_visibility,
            python: None,
            cache: if self.no_cache {
                CacheUse::Off
            } else {
                CacheUse::Default
            },
            workers: 0,
        })
    }
}

#[derive(Args)]
pub struct PoseArgs {
    /// The video (any format ffmpeg reads).
    pub video: PathBuf,
    /// Output track CSV (frame,point,x,y,confidence; 17 COCO names by default): the person
    /// chosen.
    #[arg(short = 'o', long = "output")]
    pub output: PathBuf,
    /// Also write every person followed as DIR/<video>_p<K>.csv, K their rank (0 = the one who
    /// moves most).
    #[arg(long, value_name = "DIR")]
    pub all_people: Option<PathBuf>,
    #[command(flatten)]
    pub pose: PoseFlags,
}

/// What the cache did, said when it matters: keypoints read back, or a cache that could not be
/// used.
fn say_cache(video: &Path, status: &CacheStatus) {
    match status {
        CacheStatus::Hit => eprintln!(
            "viewsync: pose: {}: keypoints read from the cache (--no-cache computes them again)",
            video.display()
        ),
        CacheStatus::NotStored(why) => eprintln!(
            "viewsync: note: the keypoints of {} are not kept: the pose cache cannot be written ({why})",
            video.display()
        ),
        CacheStatus::Replaced(why) => {
            eprintln!("viewsync: note: a pose cache file failed its check and was recomputed ({why})")
        }
        _ => {}
    }
}

/// The one-line summary of a video's people (`chosen` followed).
fn say_people(video: &Path, out: &PoseOutput, asked: bool) {
    say_cache(video, &out.cache);
    let others = out.people.len() - 1;
    // The frame rate is said: a track file does not keep it (give it back with --fps).
    let rate = out.track.fps.map_or(String::new(), |f| format!(" at {f:.3} fps"));
    eprintln!(
        "viewsync: pose: {}: {} frame(s){rate}, a person on {} ({:.1} %); person {} of {} found{}{}",
        video.display(),
        out.frames,
        out.frames_with_person,
        100.0 * out.frames_with_person as f64 / out.frames.max(1) as f64,
        out.chosen,
        out.people.len(),
        if others > 0 {
            format!(
                " ({}: {})",
                if asked {
                    "as asked"
                } else {
                    "the one who moves most for their size"
                },
                out.people
                    .iter()
                    .enumerate()
                    .map(|(i, p)| if p.probed > 1 {
                        format!(
                            "{i}: probed on every {}th frame, motion at most {:.2} body heights, seen on {} of those, first at x {:.0}..{:.0} y {:.0}..{:.0}",
                            p.probed, p.motion, p.frames_with_person, p.first_box[0], p.first_box[2], p.first_box[1], p.first_box[3]
                        )
                    } else {
                        format!(
                            "{i}: motion {:.2} body heights, seen on {} frames, first at x {:.0}..{:.0} y {:.0}..{:.0}",
                            p.motion, p.frames_with_person, p.first_box[0], p.first_box[2], p.first_box[1], p.first_box[3]
                        )
                    })
                    .collect::<Vec<_>>()
                    .join("; ")
            )
        } else {
            String::new()
        },
        if out.whole_frame { "" } else { "; followed in a crop" }
    );
    if out.cache != CacheStatus::Hit {
        let st = &out.stages;
        let total = out.discover_seconds + out.track_seconds;
        eprintln!(
            "viewsync: pose: {}: {total:.1} s, {:.1} frames/s (people found on the key frames in {:.1} s; followed in {:.1} s, summed over threads: landmark model {:.1} s, decoding {:.1} s, conversion and crops {:.1} s)",
            video.display(),
            out.frames as f64 / total.max(1e-9),
            out.discover_seconds,
            out.track_seconds,
            st.model,
            st.decode,
            st.prepare
        );
    }
}

/// The pose bar of one video: its name, the work done, the time spent and the time left.
fn bar_template(video: &Path) -> String {
    let name = video.file_name().map_or("video".into(), |n| {
        n.to_string_lossy().replace('{', "{{").replace('}', "}}")
    });
    format!("{{bar:40}} {{pos}}/{{len}} pose {name} {{elapsed}} (eta {{eta}})")
}

/// Runs the estimator on `video` with a progress bar and prints a one-line summary.
pub fn run_pose(video: &Path, flags: &PoseFlags) -> Result<PoseOutput> {
    let params = flags.params()?;
    let bar = Progress::new(Some(&bar_template(video)));
    let out = estimate(video, &params, &bar);
    bar.finish();
    let out = out?;
    say_people(video, &out, params.person != PersonChoice::Auto);
    Ok(out)
}

/// Every person of `video`, ranked (as `pose --all-people`), with a progress bar; the summary
/// names the first.
/// Every person of a video, posed with `workers` threads (0: every core).
pub fn run_pose_all(video: &Path, flags: &PoseFlags, bar: bool, workers: usize) -> Result<Vec<PoseOutput>> {
    let mut params = flags.params_for_all()?;
    params.person = PersonChoice::Auto;
    params.workers = workers;
    let bar = if bar {
        Progress::new(Some(&bar_template(video)))
    } else {
        Progress::hidden()
    };
    let out = estimate_all(video, &params, &bar);
    bar.finish();
    let out = out?;
    say_people(video, &out[0], false);
    Ok(out)
}

pub fn run(args: PoseArgs) -> Result<ExitCode> {
    let stem = args
        .video
        .file_stem()
        .map_or("video".into(), |s| s.to_string_lossy().into_owned());
    if let Some(dir) = &args.all_people {
        if !dir.is_dir() {
            bail!("--all-people {}: not a folder", dir.display());
        }
    }
    crate::args::refuse_outputs(&[(&args.output, crate::args::Kind::Data)], &[&args.video])?;
    let Some(dir) = &args.all_people else {
        let out = run_pose(&args.video, &args.pose)?;
        viewsync_io::track::write_track(&args.output, &out.track)?;
        outln!("{}", args.output.display());
        return Ok(ExitCode::SUCCESS);
    };
    let mut all = run_pose_all(&args.video, &args.pose, true, 0)?;
    let k = match args.pose.choice()? {
        PersonChoice::Auto => 0,
        PersonChoice::Rank(k) if k < all.len() => k,
        PersonChoice::Rank(k) => bail!(
            "{}: --person {k}: {} found (choose 0..={})",
            args.video.display(),
            all.len(),
            all.len() - 1
        ),
    };
    // Every file checked before any is written: none may replace an input.
    let files: Vec<PathBuf> = (0..all.len()).map(|i| dir.join(format!("{stem}_p{i}.csv"))).collect();
    for f in &files {
        crate::args::refuse_outputs(&[(f, crate::args::Kind::Data)], &[&args.video, &args.output])?;
    }
    for (f, o) in files.iter().zip(&all) {
        viewsync_io::track::write_track(f, &o.track)?;
        outln!("{}", f.display());
    }
    let chosen = all.swap_remove(k);
    viewsync_io::track::write_track(&args.output, &chosen.track)?;
    outln!("{}", args.output.display());
    Ok(ExitCode::SUCCESS)
}
