//! `viewsync pose`: body keypoints from a real video (MediaPipe Pose, offline), one person
//! chosen and followed through the clip, written as a track CSV.
use crate::progress::Progress;
use anyhow::{bail, Result};
use clap::Args;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use viewsync_vision::pose::{estimate, PersonChoice, PoseOutput, PoseParams, DEFAULT_MIN_VISIBILITY};

/// The pose options shared by `pose` and by every command that accepts a video for a track.
#[derive(Args, Clone, Debug)]
pub struct PoseFlags {
    /// Whom to follow when several people are in view: `auto` (the person present and moving
    /// most of the time) or K, the K-th of the ranking printed by `pose` (0 = auto's choice).
    /// For pose files (OpenPose, COCO): the person's index in the file (auto = 0).
    #[arg(long, default_value = "auto", value_name = "auto|K")]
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
}

impl PoseFlags {
    /// `--person` as a choice.
    pub fn choice(&self) -> Result<PersonChoice> {
        match self.person.trim() {
            "auto" => Ok(PersonChoice::Auto),
            k => match k.parse::<usize>() {
                Ok(k) => Ok(PersonChoice::Rank(k)),
                Err(_) => bail!("--person '{k}': use auto or a number (0, 1, …)"),
            },
        }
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
        })
    }
}

#[derive(Args)]
pub struct PoseArgs {
    /// The video (any format ffmpeg reads).
    pub video: PathBuf,
    /// Output track CSV (frame,point,x,y,confidence; 17 COCO names by default).
    #[arg(short = 'o', long = "output")]
    pub output: PathBuf,
    #[command(flatten)]
    pub pose: PoseFlags,
}

/// Runs the estimator on `video` with a progress bar and prints a one-line summary.
pub fn run_pose(video: &Path, flags: &PoseFlags) -> Result<PoseOutput> {
    let params = flags.params()?;
    let bar = Progress::new(Some("{bar:40} {pos}/{len} pose {elapsed}"));
    let out = estimate(video, &params, &bar);
    bar.finish();
    let out = out?;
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
                if out.chosen == 0 {
                    "the one present and moving most"
                } else {
                    "as asked"
                },
                out.people
                    .iter()
                    .enumerate()
                    .map(|(i, p)| format!(
                        "{i}: present on {}/{} key frames, moving on {}, first at x {:.0}..{:.0} y {:.0}..{:.0}",
                        p.present,
                        p.keyframes,
                        p.active,
                        p.first_box[0],
                        p.first_box[2],
                        p.first_box[1],
                        p.first_box[3]
                    ))
                    .collect::<Vec<_>>()
                    .join("; ")
            )
        } else {
            String::new()
        },
        if out.whole_frame { "" } else { "; followed in a crop" }
    );
    Ok(out)
}

pub fn run(args: PoseArgs) -> Result<ExitCode> {
    crate::args::refuse_outputs(&[(&args.output, crate::args::Kind::Data)], &[&args.video])?;
    let out = run_pose(&args.video, &args.pose)?;
    viewsync_io::track::write_track(&args.output, &out.track)?;
    outln!("{}", args.output.display());
    Ok(ExitCode::SUCCESS)
}
