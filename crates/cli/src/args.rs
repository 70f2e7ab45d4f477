//! Arguments shared by several commands: how inputs are read, and the alignment options as
//! flags (turned into the pipeline's typed options here, refusing flags that do not apply).
use anyhow::{bail, Context, Result};
use clap::Args;
use std::path::Path;
use viewsync_io::pose::{load_any, PoseFormat, PoseOptions};
use viewsync_io::track::{FilledGap, Gaps, LoadedTrack, TrackOptions, DEFAULT_MAX_GAP};
use viewsync_pipeline::options::DEFAULT_PYRAMID_RADIUS;
use viewsync_pipeline::{AlignOptions, Aligner, CameraModel, Method, Par, Pyramid, Search, TimeModel, Warp};
use viewsync_types::Anchors;

/// A choice's unknown name in flag language: `unknown --time 'x': use auto, affine or warp`.
fn flag_name(flag: &str, e: &viewsync_types::UnknownName) -> anyhow::Error {
    anyhow::anyhow!("unknown {flag} '{}': use {}", e.got, e.expected)
}

/// How track inputs are read.
#[derive(Args)]
pub struct InputArgs {
    /// Input format: track, openpose, coco, dlc (default: detected from the path).
    #[arg(long)]
    pub format: Option<String>,
    /// Longest run of missing values per point that is interpolated, for the methods that
    /// need complete frames (rank, euclidean, fmatrix, linear); the default method takes gaps
    /// of any length as missing observations.
    #[arg(long, default_value_t = DEFAULT_MAX_GAP)]
    pub max_gap: usize,
    /// How videos given for tracks are turned into keypoints, and whom to follow.
    #[command(flatten)]
    pub pose: crate::cmd::pose::PoseFlags,
    /// Keep the keypoints found in each video given for a track, as DIR/NAME.csv.
    #[arg(long, value_name = "DIR")]
    pub keep_tracks: Option<std::path::PathBuf>,
}

/// The inputs' frame rates (`--fps`), for the commands that time recordings against each other.
#[derive(Args, Clone, Default)]
pub struct FpsArg {
    /// Frame rates of the inputs, frames per second: one per input in order (comma-separated)
    /// or one for all. With every rate known, the affine time model's rate is their ratio
    /// (50 against 60 fps: 0.8333) instead of one searched among common frame rates. Default: a
    /// video's own rate; a track file's is unknown.
    #[arg(long, value_delimiter = ',', value_name = "FPS")]
    pub fps: Vec<f64>,
}

impl FpsArg {
    /// Sets each track's frame rate from `--fps` (named by `paths` in errors); without it,
    /// keeps what the inputs said.
    pub fn apply(&self, tracks: &mut [&mut viewsync_types::Track], paths: &[&Path]) -> Result<()> {
        if self.fps.is_empty() {
            return Ok(());
        }
        if self.fps.len() != 1 && self.fps.len() != tracks.len() {
            bail!(
                "--fps gives {} frame rates for {} inputs: give one per input, in order, or one for all",
                self.fps.len(),
                tracks.len()
            );
        }
        for (k, t) in tracks.iter_mut().enumerate() {
            let fps = self.fps[if self.fps.len() == 1 { 0 } else { k }];
            t.set_fps(fps)
                .map_err(|e| anyhow::anyhow!("--fps {fps}: {e} (for {})", paths[k].display()))?;
        }
        Ok(())
    }
}

pub use viewsync_io::pose::is_video;

/// What an output file holds, for the checks every command makes before any work.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// Text whose format does not depend on the file's name (CSV, JSON, HTML).
    Data,
    /// A plot, whose format the extension names (`.png` or `.svg`: [`PlotFormat`]).
    ///
    /// [`PlotFormat`]: viewsync_report::plot::PlotFormat
    Plot,
}

/// Every output checked before any work, so that a command that fails leaves none of its
/// outputs behind: its folder exists, its extension suits its [`Kind`], it replaces no input and
/// no special file ([`refuse_overwrite`]), and no two outputs name one file.
pub fn refuse_outputs(outputs: &[(&Path, Kind)], inputs: &[&Path]) -> Result<()> {
    for &(o, kind) in outputs {
        refuse_missing_folder(o)?;
        if kind == Kind::Plot {
            viewsync_report::plot::PlotFormat::of(o)?;
        }
    }
    refuse_files(&outputs.iter().map(|&(o, _)| o).collect::<Vec<_>>(), inputs)
}

/// An output file's folder must exist (the command creates no folder for a file it is given).
fn refuse_missing_folder(output: &Path) -> Result<()> {
    let Some(dir) = output.parent().filter(|d| !d.as_os_str().is_empty()) else {
        return Ok(());
    };
    match std::fs::metadata(dir) {
        Ok(m) if m.is_dir() => Ok(()),
        Ok(_) => bail!("{}: {} is not a folder", output.display(), dir.display()),
        Err(_) => bail!(
            "{}: the folder {} does not exist: create it first",
            output.display(),
            dir.display()
        ),
    }
}

/// [`refuse_overwrite`] for every file, and two files naming one refused too.
fn refuse_files(outputs: &[&Path], inputs: &[&Path]) -> Result<()> {
    for (k, o) in outputs.iter().enumerate() {
        refuse_overwrite(o, inputs)?;
        if outputs[..k].iter().any(|p| p == o) {
            bail!("{}: named for two outputs: give each its own file", o.display());
        }
    }
    Ok(())
}

/// The output-path policy for a command that writes into a folder: `dir` must be a folder
/// (or not exist yet), not a symbolic link, and none of the `files` the command writes there
/// (relative to `dir`) may replace an input or a special file.
pub fn refuse_output_dir(dir: &Path, files: &[std::path::PathBuf], inputs: &[&Path]) -> Result<()> {
    if let Ok(meta) = std::fs::symlink_metadata(dir) {
        if meta.file_type().is_symlink() {
            bail!(
                "{}: is a symbolic link: refusing to write through it (give a folder's path)",
                dir.display()
            );
        }
        if !meta.is_dir() {
            bail!(
                "{}: exists and is not a folder: refusing to write over it",
                dir.display()
            );
        }
    }
    for i in inputs {
        if let (Ok(a), Ok(b)) = (std::fs::canonicalize(i), std::fs::canonicalize(dir)) {
            if a == b {
                bail!("{}: is also an input: write the outputs elsewhere", dir.display());
            }
        }
    }
    // The folder and its subfolders are made by the command: only the files are checked.
    let paths: Vec<std::path::PathBuf> = files.iter().map(|f| dir.join(f)).collect();
    refuse_files(&paths.iter().map(|p| p.as_path()).collect::<Vec<_>>(), inputs)
}

/// Refuses to write `output` when it is one of `inputs` (the same file, by any path) or exists
/// and is not a regular file (a device, a FIFO, a folder, a symbolic link).
pub fn refuse_overwrite(output: &Path, inputs: &[&Path]) -> Result<()> {
    let Ok(meta) = std::fs::symlink_metadata(output) else {
        return Ok(());
    };
    let kind = meta.file_type();
    if kind.is_symlink() {
        bail!(
            "{}: is a symbolic link: refusing to write through it (give a regular file's path)",
            output.display()
        );
    }
    if !kind.is_file() {
        bail!("{}: is not a regular file: refusing to write over it", output.display());
    }
    use std::os::unix::fs::MetadataExt;
    for i in inputs {
        if let Ok(m) = std::fs::metadata(i) {
            if m.dev() == meta.dev() && m.ino() == meta.ino() {
                bail!(
                    "{}: is also an input ({}): refusing to overwrite it",
                    output.display(),
                    i.display()
                );
            }
        }
    }
    Ok(())
}

impl InputArgs {
    /// What reading does with missing values for `method`: kept for the default method,
    /// filled up to `--max-gap` for the methods that need complete frames.
    pub fn gaps_for(&self, method: &Method) -> Gaps {
        if method.needs_complete_frames() {
            Gaps::Fill { max_gap: self.max_gap }
        } else {
            Gaps::Keep
        }
    }

    /// Gaps filled up to `--max-gap` (what the commands that are not alignments read with).
    pub fn filled(&self) -> Gaps {
        Gaps::Fill { max_gap: self.max_gap }
    }

    /// Reads a track in any supported format, missing values as `gaps` says, printing a note
    /// for every interpolated gap.
    pub fn load(&self, path: &Path, gaps: Gaps) -> Result<LoadedTrack> {
        if self.format.is_none() && is_video(path) {
            return self.load_video(path, gaps);
        }
        let format = match &self.format {
            None => None,
            Some(f) => Some(f.parse::<PoseFormat>().map_err(|e| flag_name("--format", &e))?),
        };
        let person = match self.pose.choice()? {
            viewsync_vision::pose::PersonChoice::Auto => 0,
            viewsync_vision::pose::PersonChoice::Rank(k) => k,
        };
        let opts = PoseOptions {
            person,
            track: TrackOptions { gaps },
            ..PoseOptions::default()
        };
        let l = load_any(path, format, &opts)?;
        note_filled(path, &l.filled);
        Ok(l)
    }
}

/// `f(0)`, …, `f(n - 1)` on `workers` threads, each taking the next item when done; the
/// results in item order.
pub fn side_by_side<T: Send>(n: usize, workers: usize, f: impl Fn(usize) -> T + Sync) -> Vec<T> {
    let next = std::sync::atomic::AtomicUsize::new(0);
    let mut results: Vec<(usize, T)> = std::thread::scope(|s| {
        let handles: Vec<_> = (0..workers.clamp(1, n.max(1)))
            .map(|_| {
                s.spawn(|| {
                    let mut mine = Vec::new();
                    loop {
                        let i = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                        if i >= n {
                            break;
                        }
                        mine.push((i, f(i)));
                    }
                    mine
                })
            })
            .collect();
        handles
            .into_iter()
            .flat_map(|h| h.join().unwrap_or_else(|panic| std::panic::resume_unwind(panic)))
            .collect()
    });
    results.sort_by_key(|(i, _)| *i);
    results.into_iter().map(|(_, t)| t).collect()
}

impl InputArgs {
    /// Every video among `paths` posed (everyone in it, as `pose --all-people`), `threads` at a
    /// time; `None` for the inputs that are not videos. Alone, a video keeps its progress bar;
    /// side by side, each says its summary when it is done.
    fn pose_videos(
        &self,
        paths: &[std::path::PathBuf],
        threads: usize,
    ) -> Result<Vec<Option<Vec<viewsync_vision::pose::PoseOutput>>>> {
        let videos: Vec<usize> = (0..paths.len())
            .filter(|&k| self.format.is_none() && is_video(&paths[k]))
            .collect();
        let mut out: Vec<Option<Vec<viewsync_vision::pose::PoseOutput>>> = (0..paths.len()).map(|_| None).collect();
        let workers = threads.clamp(1, videos.len().max(1));
        if workers <= 1 {
            for &k in &videos {
                out[k] = Some(crate::cmd::pose::run_pose_all(&paths[k], &self.pose, true, threads)?);
            }
            return Ok(out);
        }
        // The cores shared among the videos posed side by side.
        let per_video = (threads / workers).max(1);
        let results = side_by_side(videos.len(), workers, |i| {
            crate::cmd::pose::run_pose_all(&paths[videos[i]], &self.pose, false, per_video)
        });
        for (&k, r) in videos.iter().zip(results) {
            out[k] = Some(r?);
        }
        Ok(out)
    }

    /// A posed video's people as tracks, gaps applied (said when filled).
    fn candidates_of(
        &self,
        path: &Path,
        all: Vec<viewsync_vision::pose::PoseOutput>,
        gaps: Gaps,
    ) -> Result<Vec<viewsync_types::Track>> {
        let mut out = Vec::with_capacity(all.len());
        for o in all {
            let mut track = o.track;
            let filled = viewsync_io::track::apply_gaps(&mut track, &path.display().to_string(), gaps)?;
            note_filled(path, &filled);
            out.push(track);
        }
        Ok(out)
    }

    /// Every person of an input, each a track: a video's people as `pose --all-people` finds
    /// them, a multi-person pose file's people linked across frames, a track file's one.
    pub fn load_candidates(&self, path: &Path, gaps: Gaps) -> Result<Vec<viewsync_types::Track>> {
        if self.format.is_none() && is_video(path) {
            let all = crate::cmd::pose::run_pose_all(path, &self.pose, true, 0)?;
            return self.candidates_of(path, all, gaps);
        }
        let format = match &self.format {
            None => None,
            Some(f) => Some(f.parse::<PoseFormat>().map_err(|e| flag_name("--format", &e))?),
        };
        let opts = PoseOptions {
            track: TrackOptions { gaps },
            ..PoseOptions::default()
        };
        let people = viewsync_io::pose::load_people(path, format, &opts)?;
        Ok(people
            .into_iter()
            .map(|l| {
                note_filled(path, &l.filled);
                l.track
            })
            .collect())
    }

    /// The inputs' tracks (`names` their cameras), the same person followed in every one:
    /// where an input holds several people, each camera's candidates are matched by the
    /// geometry ([`viewsync_pipeline::people::identify`]) and the choice is printed per camera
    /// with its evidence; `--person` overrides it (one K for all, or NAME=K per camera).
    pub fn load_same_person(
        &self,
        paths: &[std::path::PathBuf],
        names: &[String],
        gaps: Gaps,
        par: Par,
    ) -> Result<Vec<viewsync_types::Track>> {
        use crate::cmd::pose::PersonSpec;
        use viewsync_pipeline::people::{identify, Candidates};
        use viewsync_vision::pose::PersonChoice;
        let spec = self.pose.spec()?;
        let overrides: Vec<Option<usize>> = match &spec {
            PersonSpec::All(PersonChoice::Auto) => vec![None; paths.len()],
            PersonSpec::All(PersonChoice::Rank(k)) => vec![Some(*k); paths.len()],
            PersonSpec::PerCamera(list) => {
                for (n, _) in list {
                    if !names.contains(n) {
                        bail!(
                            "--person {n}=…: no input is named '{n}' (names are file stems: {})",
                            names.join(", ")
                        );
                    }
                }
                names
                    .iter()
                    .map(|n| list.iter().find(|(m, _)| m == n).map(|(_, k)| *k))
                    .collect()
            }
        };
        // Videos are posed side by side, as many at a time as there are threads (each pose
        // runtime keeps about one core busy); then the inputs are read, side by side (long
        // track files take seconds each), the first error in input order reported.
        let posed = self.pose_videos(paths, par.threads())?;
        let read: Vec<Result<_>> = par.install(|| {
            use rayon::prelude::*;
            paths
                .par_iter()
                .zip(posed.into_par_iter())
                .map(|(p, posed)| match posed {
                    Some(all) => self.candidates_of(p, all, gaps),
                    None => self.load_candidates(p, gaps),
                })
                .collect()
        });
        let mut cameras = Vec::with_capacity(paths.len());
        for (n, people) in names.iter().zip(read) {
            cameras.push(Candidates {
                name: n.clone(),
                people: people?,
            });
        }
        let single = cameras.iter().all(|c| c.people.len() == 1);
        if single && overrides.iter().all(|o| o.is_none_or(|k| k == 0)) {
            return self.keep(
                paths,
                cameras
                    .into_iter()
                    .map(|c| c.people.into_iter().next().expect("one"))
                    .collect(),
            );
        }
        let aligner = Aligner::new(AlignOptions::default()).with_par(par);
        let bar = crate::progress::Progress::new(Some("{bar:40} {pos}/{len} who is who {elapsed}"));
        let ids = identify(&cameras, &overrides, &aligner, &bar);
        bar.finish();
        let ids = ids?;
        let hub = &cameras[ids.hub].name;
        let mut chosen = Vec::with_capacity(cameras.len());
        for (c, (cam, ch)) in cameras.iter().zip(&ids.cameras).enumerate() {
            let k = ch.chosen.expect("identify chooses in every camera");
            if ch.unmatched {
                eprintln!(
                    "viewsync: warning: people: {}: none of its {} people is matched to the one followed elsewhere; person {k} (the one who moves most) is followed",
                    cam.name,
                    cam.people.len()
                );
            }
            let fit = |m: &viewsync_pipeline::people::MatchingScore| {
                let who: Vec<String> = m
                    .matching
                    .iter()
                    .enumerate()
                    .filter_map(|(i, id)| id.map(|id| format!("{i}→{id}")))
                    .collect();
                format!(
                    "{} (epipolar distance {:.2} per person: {})",
                    who.join(" "),
                    m.score,
                    m.slots.iter().map(|d| format!("{d:.2}")).collect::<Vec<_>>().join(", ")
                )
            };
            let evidence = if ch.forced {
                "as asked".to_string()
            } else if c == ids.hub {
                format!("its people name the identities ({} found)", cam.people.len())
            } else {
                match (&ch.best, &ch.runner_up) {
                    (Some(b), Some(r)) => format!(
                        "people matched to {hub}'s by one geometry: {}; runner-up {}",
                        fit(b),
                        fit(r)
                    ),
                    (Some(b), None) => format!("people matched to {hub}'s by one geometry: {}", fit(b)),
                    _ => "one person on both sides".to_string(),
                }
            };
            eprintln!(
                "viewsync: people: {}: person {k} of {} (identity {}){}: {evidence}",
                cam.name,
                cam.people.len(),
                ch.identity
                    .get(k)
                    .copied()
                    .flatten()
                    .map_or("-".into(), |i| i.to_string()),
                if ch.identity.get(k).copied().flatten() == Some(ids.performer) {
                    ""
                } else {
                    " (not the identity followed elsewhere)"
                }
            );
            if ch.is_close() && !ch.forced {
                eprintln!(
                    "viewsync: warning: people: {}: the choice was close (the runner-up matching fits within {:.0} % as well); --person {}=K chooses",
                    cam.name,
                    100.0 * viewsync_pipeline::people::CLOSE_MARGIN,
                    cam.name
                );
            }
            chosen.push(cam.people[k].clone());
        }
        let chosen = self.keep(paths, chosen)?;
        // The default method times on every person matched in several cameras (missing where
        // a camera does not see them); the methods that need complete frames, on the one followed.
        if gaps != Gaps::Keep {
            return Ok(chosen);
        }
        let Some(shared) = viewsync_pipeline::people::timing_tracks(&cameras, &ids)? else {
            return Ok(chosen);
        };
        eprintln!(
            "viewsync: people: the timing uses the {} people matched in several cameras (identities {}), not the one followed alone",
            shared.identities.len(),
            shared.identities.iter().map(|s| s.to_string()).collect::<Vec<_>>().join(", ")
        );
        Ok(shared.tracks)
    }

    /// `--keep-tracks`: the tracks found in the videos among `paths`, as DIR/NAME.csv.
    fn keep(
        &self,
        paths: &[std::path::PathBuf],
        tracks: Vec<viewsync_types::Track>,
    ) -> Result<Vec<viewsync_types::Track>> {
        if let Some(dir) = &self.keep_tracks {
            if !dir.is_dir() {
                bail!("--keep-tracks {}: not a folder", dir.display());
            }
            for (p, t) in paths.iter().zip(&tracks) {
                if self.format.is_none() && is_video(p) {
                    let stem = p
                        .file_stem()
                        .map_or("track".into(), |s| s.to_string_lossy().into_owned());
                    let file = dir.join(format!("{stem}.csv"));
                    refuse_overwrite(&file, &[p])?;
                    viewsync_io::track::write_track(&file, t)?;
                }
            }
        }
        Ok(tracks)
    }

    /// Keypoints from a video (as `viewsync pose` finds them), gaps as when the track CSV is
    /// read, kept under `--keep-tracks` when asked.
    fn load_video(&self, path: &Path, gaps: Gaps) -> Result<LoadedTrack> {
        let out = crate::cmd::pose::run_pose(path, &self.pose)?;
        if let Some(dir) = &self.keep_tracks {
            let stem = path
                .file_stem()
                .map_or("track".into(), |s| s.to_string_lossy().into_owned());
            if !dir.is_dir() {
                bail!("--keep-tracks {}: not a folder", dir.display());
            }
            let file = dir.join(format!("{stem}.csv"));
            refuse_overwrite(&file, &[path])?;
            viewsync_io::track::write_track(&file, &out.track)?;
        }
        let mut track = out.track;
        let filled = viewsync_io::track::apply_gaps(&mut track, &path.display().to_string(), gaps)?;
        note_filled(path, &filled);
        Ok(LoadedTrack { track, filled })
    }
}

/// Prints a note for every gap that was interpolated while reading `file`.
pub fn note_filled(file: &Path, filled: &[FilledGap]) {
    for g in filled {
        eprintln!(
            "viewsync: note: {}: interpolated point '{}' over missing frames {}..={}",
            file.display(),
            g.point,
            g.first_frame,
            g.last_frame
        );
    }
}

/// Reads an anchors file and checks it for the camera model (errors name the file).
pub fn load_anchors(path: &Path, camera: CameraModel) -> Result<Anchors> {
    let an = viewsync_io::anchors::load_anchors(path)?;
    viewsync_pipeline::check_anchors(&an, camera).map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
    Ok(an)
}

/// The alignment options as flags.
#[derive(Args, Clone)]
pub struct Tuning {
    /// Eq. 6: accumulate the rows of the pairs matched on the path (rank).
    #[arg(long)]
    pub accumulate: bool,
    /// Temporal pyramid levels (sec. 2.3; rank, euclidean, fmatrix); 1 = none.
    #[arg(long)]
    pub pyramid: Option<usize>,
    /// Frames around the propagated path searched at each finer pyramid level.
    #[arg(long)]
    pub pyramid_radius: Option<usize>,
    /// Seed eq. 6 at each finer level with the coarser level's matches (sec. 2.3 step 3).
    #[arg(long)]
    pub pyramid_seed: bool,
    /// Use pixel coordinates as they are (the paper, literally; rank, linear); default is
    /// Hartley normalisation.
    #[arg(long)]
    pub no_normalize: bool,
    /// Sakoe–Chiba band: search only within R frames of B of the straight diagonal.
    #[arg(long, value_name = "R")]
    pub band: Option<f64>,
    /// Step weights diagonal,a_step,b_step (a_step: A advances while B waits; rank, euclidean,
    /// fmatrix).
    #[arg(long, value_name = "D,A,B")]
    pub weights: Option<String>,
    /// Additive penalty on each non-diagonal step (rank, euclidean, fmatrix).
    #[arg(long)]
    pub penalty: Option<f64>,
    /// Partial overlap: the shorter track is an excerpt of the longer (open begin and end); the
    /// summary reports where it starts and ends.
    #[arg(long)]
    pub subsequence: bool,
    /// Camera model: perspective, or affine for distant or zoomed cameras (rank test on rows
    /// [x', y', x, y, 1]; 4 anchors suffice).
    #[arg(long, default_value = "perspective")]
    pub camera: String,
    /// Moving camera: subtract this static point's track from the other points of each view
    /// (the point must be tracked in both).
    #[arg(long, value_name = "POINT")]
    pub stabilize: Option<String>,
    /// Temporal prior of epipolar: penalty K·c² per non-diagonal step, c the noise scale.
    #[arg(long, value_name = "K")]
    pub prior: Option<f64>,
    /// Time model of epipolar: `affine` (cameras filming one event: offset and rate, partial
    /// overlap found on its own), `warp` (a free warp: different performances), `auto` (the
    /// default: chosen by the evidence, said in the summary).
    #[arg(long, value_name = "auto|affine|warp")]
    pub time: Option<String>,
    /// The shortest overlap accepted (affine time), as a fraction of the shorter track.
    #[arg(long, value_name = "FRACTION")]
    pub min_overlap: Option<f64>,
    /// Epipolar on noisy tracks: `smooth` finds the warp under a prior on changes of
    /// tempo (the default, measured better), `dtw` keeps the DTW path.
    #[arg(long, value_name = "smooth|dtw")]
    pub warp: Option<String>,
}

impl Tuning {
    /// The typed options: `--method` (a method name or a label such as `rank+eq6+pyr3seed`)
    /// refined by the flags; a flag that does not apply to the method is refused.
    pub fn options(&self, method: Option<&str>) -> Result<AlignOptions> {
        let mut o: AlignOptions = match method {
            None => AlignOptions::default(),
            Some(m) => m.parse().map_err(|e| anyhow::anyhow!("unknown --method '{m}': {e}"))?,
        };
        let name = o.method.name();
        let refuse =
            |flag: &str, applies: &str| -> Result<()> { bail!("{flag} applies to {applies}, not method {name}") };
        o.subsequence |= self.subsequence;
        if self.stabilize.is_some() {
            o.stabilize = self.stabilize.clone();
        }
        // `perspective`, the default, leaves the method's own camera (the label's `+affine`).
        o.camera = match self
            .camera
            .parse::<CameraModel>()
            .map_err(|e| flag_name("--camera", &e))?
        {
            CameraModel::Perspective => o.camera,
            c => c,
        };
        if let Some(p) = self.prior {
            if !(p.is_finite() && p >= 0.0) {
                bail!("--prior must be a finite number >= 0, got {p}");
            }
        }
        let weights = match &self.weights {
            None => None,
            Some(w) => {
                let v: Vec<f64> = w
                    .split(',')
                    .map(|s| s.trim().parse::<f64>())
                    .collect::<Result<_, _>>()
                    .ok()
                    .filter(|v: &Vec<f64>| v.len() == 3 && v.iter().all(|x| x.is_finite() && *x >= 0.0))
                    .with_context(|| format!("--weights must be three numbers D,A,B >= 0, got '{w}'"))?;
                Some(v)
            }
        };
        if let Some(p) = self.penalty {
            if !(p.is_finite() && p >= 0.0) {
                bail!("--penalty must be a finite number >= 0, got {p}");
            }
        }
        let pyramid = match self.pyramid {
            Some(0) => bail!("--pyramid must be at least 1 (1 = no pyramid)"),
            Some(l) if l > 1 => Some(l),
            _ => None,
        };
        if pyramid.is_some() && self.band.is_some() {
            bail!("--band and --pyramid cannot be combined: the pyramid already limits the search");
        }
        match &mut o.method {
            Method::Epipolar(e) => {
                if self.accumulate || pyramid.is_some() {
                    bail!("--pyramid and --accumulate apply to method rank, not epipolar");
                }
                if self.no_normalize {
                    refuse("--no-normalize", "methods rank and linear")?;
                }
                if self.weights.is_some() || self.penalty.is_some() {
                    refuse("--weights and --penalty", "methods rank, euclidean and fmatrix")?;
                }
                if let Some(p) = self.prior {
                    e.prior = p;
                }
                if let Some(w) = &self.warp {
                    e.warp = w.parse::<Warp>().map_err(|e| flag_name("--warp", &e))?;
                }
                if self.band.is_some() {
                    e.band = self.band;
                }
                if let Some(t) = &self.time {
                    e.time = t.parse::<TimeModel>().map_err(|e| flag_name("--time", &e))?;
                }
                if let Some(f) = self.min_overlap {
                    e.min_overlap = f;
                }
            }
            Method::Linear(l) => {
                if self.accumulate {
                    bail!("--accumulate (eq. 6) applies to method rank, not linear");
                }
                if pyramid.is_some() || self.band.is_some() || self.weights.is_some() || self.penalty.is_some() {
                    refuse("--pyramid, --band, --weights and --penalty", "the DTW methods")?;
                }
                l.normalize &= !self.no_normalize;
            }
            m => {
                if self.accumulate {
                    match m {
                        Method::Rank(r) => r.accumulate = true,
                        _ => bail!("--accumulate (eq. 6) applies to method rank, not {name}"),
                    }
                }
                if self.no_normalize {
                    match m {
                        Method::Rank(r) => r.normalize = false,
                        _ => refuse("--no-normalize", "methods rank and linear")?,
                    }
                }
                let d = m.dtw_mut().context("a DTW method")?;
                if let Some(levels) = pyramid {
                    let radius = self.pyramid_radius.unwrap_or(DEFAULT_PYRAMID_RADIUS);
                    let mut p = Pyramid::new(levels);
                    p.radius = radius;
                    p.seed = self.pyramid_seed;
                    d.search = Search::Pyramid(p);
                } else if let Some(r) = self.band {
                    d.search = Search::Band(r);
                }
                if let Some(w) = weights {
                    d.weights.diagonal = w[0];
                    d.weights.a_step = w[1];
                    d.weights.b_step = w[2];
                }
                if let Some(p) = self.penalty {
                    d.weights.penalty = p;
                }
            }
        }
        if !matches!(o.method, Method::Epipolar(_))
            && (self.prior.is_some() || self.warp.is_some() || self.time.is_some() || self.min_overlap.is_some())
        {
            refuse("--prior, --warp, --time and --min-overlap", "method epipolar")?;
        }
        if o.method.pyramid().is_none() && (self.pyramid_seed || self.pyramid_radius.is_some()) {
            bail!("--pyramid-seed and --pyramid-radius need --pyramid N (N >= 2)");
        }
        o.validate()?;
        Ok(o)
    }

    /// An aligner with these options and `threads` threads.
    pub fn aligner(&self, method: Option<&str>, threads: Option<usize>) -> Result<Aligner> {
        Ok(Aligner::builder()
            .options(self.options(method)?)
            .par(par(threads))
            .build()?)
    }
}

/// The threads to use: all cores by default, never more than the cores.
pub fn par(threads: Option<usize>) -> Par {
    Par::rayon(threads.unwrap_or(0))
}
