//! Body keypoints from real video, offline: MediaPipe Pose (`pose_landmark_full.tflite` and its
//! person detector `pose_detection.tflite`, shipped inside the `mediapipe` 0.10.21 wheel,
//! Apache-2.0) run in its own runtime as a helper program, the way ffmpeg is run for video.
//!
//! Why a helper and not inference in Rust: the landmark model is only half of MediaPipe Pose;
//! the graph around it (detection, the region of interest from the previous frame's landmarks,
//! the letterboxing and the decoding of 195 outputs into 33 landmarks) is what makes its
//! keypoints good, and the helper runs exactly that graph: on the demo's videos it reproduces the
//! bundled keypoints (made with the same graph) to the hundredth of a pixel.
//!
//! The steps:
//! 1. **Who is there** ([`people`]): key frames are searched on the whole frame and, one in
//!    four (the first among them), on half-overlapping tiles (people far in the background are
//!    too small for the detector on the whole frame), each person found painted out before the
//!    next search. Detections are linked across key frames into people ([`people::people`]).
//! 2. **Following each person** (at most [`MAX_FOLLOWED`]): when a person is the one the
//!    whole-frame tracker finds by itself, the whole frame is tracked in video mode (the
//!    detector runs only when the tracker loses them); otherwise a square crop follows them, the
//!    others painted out. The video is decoded once for everyone, each person followed on a
//!    thread of their own (the runtime releases Python's lock while it infers, so two people
//!    use both cores); a clip of 480 frames or more is cut into fixed segments (about 1800
//!    frames, at least two, each started 30 frames early) that run side by side when there are
//!    cores to spare ([`PoseParams::workers`]); a person gone for 8 frames is looked for on
//!    every 4th only. Asked for the automatic choice alone ([`estimate`]), the key frames'
//!    favourite is followed on every frame and the others are probed on every 5th: when none
//!    of them could clearly move most (a bound of their motion,
//!    [`viewsync_pipeline::people::motion_bound`]), the ranking of everyone would put the
//!    favourite first, and its keypoints are those of following everyone, to the byte;
//!    otherwise everyone is followed after all. The landmark model takes about 19 ms a person and frame on this machine's
//!    cores, three quarters of the time: [`PoseStages`] says where the rest goes.
//! 3. **Checking**: a frame whose landmarks are not where the person is (the tracker jumped to
//!    someone else) is written as missing, as is every landmark whose visibility is below
//!    [`PoseParams::min_visibility`]; where two followers landed on one person (one passing in
//!    front of the other), the one whose path does not lead there loses the frame
//!    ([`people::separate`]): nothing is invented, nobody is written under another's name.
//! 4. **Ranking**: the person who moves most relative to their own body size over the clip
//!    first ([`viewsync_pipeline::people::motion`]), not the one the detector prefers (a still,
//!    high-contrast bystander).
//!
//! The runtime is a Python environment with `mediapipe` installed (`scripts/setup.sh` makes
//! one under `~/.local/share/viewsync/pose`); [`runtime`] finds it.
use crate::VisionError;
use std::io::{BufRead, BufReader, Read};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use viewsync_pipeline::Progress;
use viewsync_types::Track;

pub mod cache;
pub mod people;

pub use cache::{CacheStatus, CacheUse};

pub use people::{Detection, Person};

/// The helper program (run with `python -c`).
const HELPER: &str = include_str!("helper.py");

/// MediaPipe's 33 landmark names, in its order (the track CSV names with `all_landmarks`).
pub const MEDIAPIPE_LANDMARKS: [&str; 33] = [
    "nose",
    "left_eye_inner",
    "left_eye",
    "left_eye_outer",
    "right_eye_inner",
    "right_eye",
    "right_eye_outer",
    "left_ear",
    "right_ear",
    "mouth_left",
    "mouth_right",
    "left_shoulder",
    "right_shoulder",
    "left_elbow",
    "right_elbow",
    "left_wrist",
    "right_wrist",
    "left_pinky",
    "right_pinky",
    "left_index",
    "right_index",
    "left_thumb",
    "right_thumb",
    "left_hip",
    "right_hip",
    "left_knee",
    "right_knee",
    "left_ankle",
    "right_ankle",
    "left_heel",
    "right_heel",
    "left_foot_index",
    "right_foot_index",
];

/// The 17 COCO keypoints (the default output), as indices into [`MEDIAPIPE_LANDMARKS`]: the
/// names are the same.
pub const COCO17: [usize; 17] = [0, 2, 5, 7, 8, 11, 12, 13, 14, 15, 16, 23, 24, 25, 26, 27, 28];

/// Below this visibility a landmark is written as missing (as in the demo's bundled keypoints).
pub const DEFAULT_MIN_VISIBILITY: f64 = 0.5;
/// Key frames searched for people: one per this many frames, within [`MIN_KEYFRAMES`] and
/// [`MAX_KEYFRAMES`] (one costs a detector run, one with tiles about twenty).
const FRAMES_PER_KEYFRAME: usize = 30;
/// At least this many key frames (the first, the last and one between).
const MIN_KEYFRAMES: usize = 3;
/// At most this many key frames.
const MAX_KEYFRAMES: usize = 12;
/// The environment variable naming the runtime's Python, overriding the default location.
pub const RUNTIME_ENV: &str = "VIEWSYNC_POSE_PYTHON";

/// Whom to follow when several people are in view.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum PersonChoice {
    /// The person who moves most relative to their own body size over the clip.
    #[default]
    Auto,
    /// The K-th of the ranking (0 = the automatic choice).
    Rank(usize),
}

/// Settings of [`estimate`].
#[derive(Debug, Clone, PartialEq)]
pub struct PoseParams {
    /// Whom to follow.
    pub person: PersonChoice,
    /// Every N-th frame only (1 = all); the track's frame numbers stay the video's.
    pub every: usize,
    /// All 33 landmarks instead of the 17 COCO keypoints.
    pub all_landmarks: bool,
    /// Below this visibility a landmark is missing.
    pub min_visibility: f64,
    /// The runtime's Python (`None`: [`runtime`] finds it).
    pub python: Option<PathBuf>,
    /// Whether and where the keypoints are cached ([`cache`]).
    pub cache: CacheUse,
    /// Threads the runtime keeps busy (0: every core). It schedules the work only: the
    /// keypoints are the same whatever it is (the segments of a long clip are fixed by its
    /// length), so it is not part of the cache's key.
    pub workers: usize,
}

impl Default for PoseParams {
    fn default() -> Self {
        Self {
            person: PersonChoice::Auto,
            every: 1,
            all_landmarks: false,
            min_visibility: DEFAULT_MIN_VISIBILITY,
            python: None,
            cache: CacheUse::Default,
            workers: 0,
        }
    }
}

/// What [`estimate`] found.
#[derive(Debug, Clone)]
pub struct PoseOutput {
    /// The keypoints (pixels; confidence = MediaPipe's visibility).
    pub track: Track,
    /// Everyone followed, ranked (the one who moves most first).
    pub people: Vec<PersonSummary>,
    /// The index into `people` of this output's person.
    pub chosen: usize,
    /// Frames processed.
    pub frames: usize,
    /// Frames with the person found.
    pub frames_with_person: usize,
    /// The video's frame rate (0 when unknown).
    pub fps: f64,
    /// The video's size.
    pub size: (u32, u32),
    /// Whether the whole frame was tracked (`true`) or a crop following the person.
    pub whole_frame: bool,
    /// Seconds spent starting the runtime and finding the people on the key frames.
    pub discover_seconds: f64,
    /// Seconds spent following the person through the frames (both as measured when the
    /// keypoints were computed, also when they come from the cache).
    pub track_seconds: f64,
    /// Where the time went, stage by stage (as measured when the keypoints were computed).
    pub stages: PoseStages,
    /// What the cache did ([`cache`]).
    pub cache: CacheStatus,
}

/// Where a pose's time went: seconds of each stage as the runtime measured it, summed over its
/// threads (decoding runs beside the searchers and the followers, so the sums can exceed the
/// elapsed [`PoseOutput::discover_seconds`] and [`PoseOutput::track_seconds`]).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct PoseStages {
    /// Decoding the video for the key frames (in turn, or each sought in a long clip).
    pub discover_decode: f64,
    /// The searches of the key frames (whole frame and tiles: detector and landmark model).
    pub discover_model: f64,
    /// Decoding the video for the followers (once for all of them).
    pub decode: f64,
    /// Colour conversion, cropping and painting out the others.
    pub prepare: f64,
    /// The landmark model (and the detector when the tracker lost the person), all people.
    pub model: f64,
}

impl PoseStages {
    /// The stage a helper's `stat NAME SECONDS` line names.
    fn slot(&mut self, name: &str) -> Option<&mut f64> {
        match name {
            "discover_decode" => Some(&mut self.discover_decode),
            "discover_model" => Some(&mut self.discover_model),
            "decode" => Some(&mut self.decode),
            "prepare" => Some(&mut self.prepare),
            "model" => Some(&mut self.model),
            _ => None,
        }
    }

    /// The stages in field order (the cache keeps them so).
    pub(crate) fn to_array(self) -> [f64; 5] {
        [
            self.discover_decode,
            self.discover_model,
            self.decode,
            self.prepare,
            self.model,
        ]
    }

    pub(crate) fn from_array([discover_decode, discover_model, decode, prepare, model]: [f64; 5]) -> Self {
        Self {
            discover_decode,
            discover_model,
            decode,
            prepare,
            model,
        }
    }
}

/// One person of the ranking, for a summary.
#[derive(Debug, Clone, PartialEq)]
pub struct PersonSummary {
    /// How much they move relative to their body size over the clip (the ranking's key:
    /// [`viewsync_pipeline::people::motion`]).
    pub motion: f64,
    /// Frames where they were found.
    pub frames_with_person: usize,
    /// Key frames present.
    pub present: usize,
    /// Key frames present and moving.
    pub active: usize,
    /// Key frames searched.
    pub keyframes: usize,
    /// The box on the first key frame where the person is present.
    pub first_box: [f64; 4],
    /// 1 when followed on every frame; `S` for a probe on every `S`-th frame only (the
    /// favourite clearly first without them: `motion` is then an upper bound,
    /// [`viewsync_pipeline::people::motion_bound`], and `frames_with_person` counts the probed
    /// frames).
    pub probed: usize,
}

/// The Python of the pose runtime: `$VIEWSYNC_POSE_PYTHON`, else the environment that
/// `scripts/setup.sh` makes (`$XDG_DATA_HOME/viewsync/pose`, by default
/// `~/.local/share/viewsync/pose`).
pub fn runtime() -> Result<PathBuf, VisionError> {
    if let Some(p) = std::env::var_os(RUNTIME_ENV) {
        return Ok(PathBuf::from(p));
    }
    let base = std::env::var_os("XDG_DATA_HOME")
        .map(PathBuf::from)
        .or_else(|| std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".local/share")));
    let py = base.map(|b| b.join("viewsync/pose/bin/python"));
    match py {
        Some(p) if p.exists() => Ok(p),
        Some(p) => Err(VisionError::PoseRuntimeMissing(format!(
            "the pose runtime is not installed ({} not found; `bash scripts/setup.sh` installs it, or set {RUNTIME_ENV})",
            p.display()
        ))),
        None => Err(VisionError::PoseRuntimeMissing(format!(
            "the pose runtime cannot be found without HOME: set {RUNTIME_ENV}"
        ))),
    }
}

/// The key frames searched for people in a video of `n` frames.
pub fn keyframes(n: usize) -> Vec<usize> {
    if n == 0 {
        return Vec::new();
    }
    let k = (n / FRAMES_PER_KEYFRAME).clamp(MIN_KEYFRAMES, MAX_KEYFRAMES).min(n);
    let mut v: Vec<usize> = (0..k).map(|i| if k == 1 { 0 } else { i * (n - 1) / (k - 1) }).collect();
    v.dedup();
    v
}

/// A running helper: its output lines, its standard error kept for the message on failure.
struct Helper {
    last_error: Option<String>,
    child: std::process::Child,
    stdin: Option<std::process::ChildStdin>,
    lines: std::io::Lines<BufReader<std::process::ChildStdout>>,
    stderr: std::thread::JoinHandle<String>,
}

impl Helper {
    fn start(python: &Path, args: &[&str]) -> Result<Self, VisionError> {
        let mut child = Command::new(python)
            .arg("-c")
            .arg(HELPER)
            .args(args)
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .map_err(|e| {
                VisionError::PoseRuntimeMissing(format!(
                    "cannot run the pose runtime {}: {e} (`bash scripts/setup.sh` installs it, or set {RUNTIME_ENV})",
                    python.display()
                ))
            })?;
        let stdin = child.stdin.take();
        let stdout = child.stdout.take().expect("piped");
        let mut stderr = child.stderr.take().expect("piped");
        // Drained on a thread: MediaPipe logs a lot, and a full pipe would stall it.
        let stderr = std::thread::spawn(move || {
            let mut s = String::new();
            let _ = stderr.read_to_string(&mut s);
            s
        });
        Ok(Self {
            last_error: None,
            child,
            stdin,
            lines: BufReader::new(stdout).lines(),
            stderr,
        })
    }

    /// The next result line, `None` at the end. The helper's `error` lines are kept for
    /// [`Helper::finish`]; a cancelled `progress` stops the helper.
    fn next(&mut self, progress: &dyn Progress) -> Result<Option<String>, VisionError> {
        loop {
            if progress.cancelled() {
                self.kill();
                return Err(VisionError::Cancelled);
            }
            match self.lines.next() {
                None => return Ok(None),
                Some(Ok(l)) => match l.strip_prefix("error ") {
                    Some(msg) => self.last_error = Some(msg.to_string()),
                    None => return Ok(Some(l)),
                },
                Some(Err(e)) => {
                    return Err(VisionError::PoseRuntime(format!(
                        "reading the pose runtime's output: {e}"
                    )))
                }
            }
        }
    }

    /// Sends the next command (after its first step the helper reads one line per person).
    fn send(&mut self, line: &str) -> Result<(), VisionError> {
        use std::io::Write;
        let w = self
            .stdin
            .as_mut()
            .ok_or_else(|| VisionError::PoseRuntime("the pose runtime's input is closed".into()))?;
        writeln!(w, "{line}")
            .and_then(|_| w.flush())
            .map_err(|e| VisionError::PoseRuntime(format!("writing to the pose runtime: {e}")))?;
        Ok(())
    }

    fn kill(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }

    /// Waits for the end; a failure carries the helper's own message or its last log line.
    fn finish(mut self) -> Result<(), VisionError> {
        let last_error = self.last_error.take();
        drop(self.stdin.take());
        let status = self
            .child
            .wait()
            .map_err(|e| VisionError::PoseRuntime(format!("pose runtime: {e}")))?;
        let log = self.stderr.join().unwrap_or_default();
        if let Some(msg) = last_error {
            return Err(VisionError::PoseRuntime(msg));
        }
        if !status.success() {
            let tail = log
                .lines()
                .rev()
                .find(|l| !l.trim().is_empty())
                .unwrap_or("no message")
                .to_string();
            return Err(VisionError::PoseRuntime(format!(
                "the pose runtime failed ({status}): {tail}"
            )));
        }
        Ok(())
    }
}

fn parse_landmarks(v: &[&str]) -> Option<Vec<[f64; 3]>> {
    if v.len() != 99 {
        return None;
    }
    let nums: Vec<f64> = v.iter().map(|s| s.parse::<f64>().ok()).collect::<Option<_>>()?;
    Some(nums.chunks(3).map(|c| [c[0], c[1], c[2]]).collect())
}

fn video_error(video: &Path, e: VisionError) -> VisionError {
    VisionError::Video {
        file: video.display().to_string(),
        source: Box::new(e),
    }
}

/// Body keypoints of one person through a video: the one [`PoseParams::person`] names in the
/// ranking of [`estimate_all`]. Errors name the video.
pub fn estimate(video: &Path, params: &PoseParams, progress: &dyn Progress) -> Result<PoseOutput, VisionError> {
    let mut all = estimate_people(video, params, progress, false)?;
    Ok(all.remove(0))
}

/// Body keypoints of every person found in a video (at most [`MAX_FOLLOWED`], the ones present
/// and moving on most key frames), each followed through the clip with a track of their own,
/// ranked by how much they move relative to their own body size over the clip
/// ([`viewsync_pipeline::people::motion`]): the performer first. `PoseOutput::chosen` is each
/// one's rank. Where two people's keypoints coincide (one passes in front of the other and both
/// followers landed on the same person), the one whose own path does not lead there has the
/// frame missing: nobody's keypoints are written under another's name. Errors name the video.
pub fn estimate_all(
    video: &Path,
    params: &PoseParams,
    progress: &dyn Progress,
) -> Result<Vec<PoseOutput>, VisionError> {
    estimate_people(video, params, progress, true)
}

fn estimate_people(
    video: &Path,
    params: &PoseParams,
    progress: &dyn Progress,
    all: bool,
) -> Result<Vec<PoseOutput>, VisionError> {
    // The automatic choice alone: the others only probed ([`PROBE_STRIDE`]).
    let chosen_only = !all && params.person == PersonChoice::Auto;
    cached(video, params, progress, chosen_only)
        .and_then(|ranked| timed(video, ranked))
        .and_then(|ranked| choose(ranked, &params.person, all))
        .map_err(|e| match e {
            e @ (VisionError::Cancelled | VisionError::Io(_)) => e,
            e => video_error(video, e),
        })
}

/// The tracks with every frame's presentation time from the container ([`attach_times`]).
fn timed(video: &Path, mut outs: Vec<PoseOutput>) -> Result<Vec<PoseOutput>, VisionError> {
    let Some(times) = viewsync_io::video::frame_times(video)? else {
        return Ok(outs);
    };
    for o in &mut outs {
        put_times(&mut o.track, &times)?;
    }
    Ok(outs)
}

/// A track made from `video` (its frame numbers the video's frames, from 0) with each frame's
/// presentation time from the container ([`viewsync_io::video::frame_times`]), when the
/// container has them for every frame of the track; refused when they go backwards.
pub fn attach_times(video: &Path, track: &mut Track) -> Result<(), VisionError> {
    if let Some(times) = viewsync_io::video::frame_times(video)? {
        put_times(track, &times)?;
    }
    Ok(())
}

fn put_times(track: &mut Track, times: &[f64]) -> Result<(), VisionError> {
    let at: Option<Vec<f64>> = track.frames.iter().map(|&f| times.get(f as usize).copied()).collect();
    if let Some(at) = at {
        viewsync_types::track::check_times(&track.frames, &at)?;
        track.times = Some(at);
    }
    Ok(())
}

/// Everyone in the video, ranked: from the cache when it holds them, else computed (and kept).
/// `chosen_only`: the first of the ranking is enough (everyone's entry serves too; one with the
/// others probed is kept under a key of its own).
fn cached(
    video: &Path,
    params: &PoseParams,
    progress: &dyn Progress,
    chosen_only: bool,
) -> Result<Vec<PoseOutput>, VisionError> {
    // Inputs the estimator refuses are refused by it, with its messages, before any hashing.
    let valid = params.every >= 1
        && (0.0..=1.0).contains(&params.min_visibility)
        && std::fs::metadata(video).is_ok_and(|m| m.is_file());
    let python = params.python.clone().or_else(|| runtime().ok());
    let (Some(dir), Some(python), true) = (cache::pose_dir(&params.cache), python, valid) else {
        return estimate_inner(video, params, progress, chosen_only);
    };
    let key = cache::key(video, params, &python)?;
    let mut replaced = match cache::read(&dir, &key) {
        Ok(Some(outs)) => return Ok(outs),
        Ok(None) => None,
        Err(why) => Some(why),
    };
    let key_chosen = cache::key_chosen(&key);
    if chosen_only {
        match cache::read(&dir, &key_chosen) {
            Ok(Some(outs)) => return Ok(outs),
            Ok(None) => {}
            Err(why) => replaced = replaced.or(Some(why)),
        }
    }
    let mut outs = estimate_inner(video, params, progress, chosen_only)?;
    let probed = outs[0].people.iter().any(|p| p.probed > 1);
    let status = match cache::write(&dir, if probed { &key_chosen } else { &key }, &outs) {
        Ok(()) => replaced.map_or(CacheStatus::Stored, CacheStatus::Replaced),
        Err(why) => CacheStatus::NotStored(why),
    };
    for o in &mut outs {
        o.cache = status.clone();
    }
    Ok(outs)
}

/// The person asked for out of the ranking (`all`: everyone).
fn choose(mut ranked_out: Vec<PoseOutput>, person: &PersonChoice, all: bool) -> Result<Vec<PoseOutput>, VisionError> {
    if all {
        return Ok(ranked_out);
    }
    let chosen = match *person {
        PersonChoice::Auto => 0,
        PersonChoice::Rank(k) if k < ranked_out.len() => k,
        PersonChoice::Rank(k) => {
            return Err(VisionError::options(
                "person",
                format!(
                    "{k}: {} {} found (choose 0..={})",
                    ranked_out.len(),
                    if ranked_out.len() == 1 { "person" } else { "people" },
                    ranked_out.len() - 1
                ),
            ));
        }
    };
    Ok(vec![ranked_out.swap_remove(chosen)])
}

/// One frame's result for one person: the frame and its 33 landmarks, if found.
type Landmarks = (usize, Option<Vec<[f64; 3]>>);

/// At most this many people are followed through a clip (each costs a pass over it).
pub const MAX_FOLLOWED: usize = 4;

/// The person who moves most comes first when they move at least this much (body heights over
/// the clip, `people::motion`) ...
const MOTION_FLOOR: f64 = 0.2;
/// ... and this many times anyone else: the demo's performers 2.5–10 times their bystanders over
/// 100 frames; over cam02's first ten frames the bystander's correlated jitter "moved" 2.7
/// times the performer, both below the floor.
const MOTION_CLEAR: f64 = 1.5;

/// A person followed on fewer than this fraction of the frames (or 5 frames) is not a
/// candidate.
pub const MIN_PRESENCE: f64 = 0.1;

/// Two followers whose keypoints are within this many body heights of each other (median over
/// the keypoints both have) are on the same person.
const SAME_PERSON_HEIGHTS: f64 = 0.1;

/// Everyone in the video, ranked (the performer first); `chosen_only`, the first alone when the
/// others' probes say that they cannot be first.
fn estimate_inner(
    video: &Path,
    params: &PoseParams,
    progress: &dyn Progress,
    chosen_only: bool,
) -> Result<Vec<PoseOutput>, VisionError> {
    if params.every == 0 {
        return Err(VisionError::options("every", "must be at least 1"));
    }
    if !(0.0..=1.0).contains(&params.min_visibility) {
        return Err(VisionError::options("min_visibility", "must be within 0..1"));
    }
    let meta = std::fs::metadata(video).map_err(|e| viewsync_io::IoError::io(video, e))?;
    if !meta.is_file() {
        return Err(VisionError::Input("not a regular file".into()));
    }
    let python = match &params.python {
        Some(p) => p.clone(),
        None => runtime()?,
    };
    if python.components().count() > 1 && !python.exists() {
        return Err(VisionError::PoseRuntimeMissing(format!(
            "the pose runtime is not installed ({} not found; `bash scripts/setup.sh` installs it, or set {RUNTIME_ENV})",
            python.display()
        )));
    }
    let path = video
        .to_str()
        .ok_or_else(|| VisionError::Input("the path is not UTF-8".into()))?;
    // 1. Who is there. The frame count from the container (ffprobe) places the key frames.
    let info = viewsync_io::video::probe(video)?;
    let (w, hgt, fps) = (info.width, info.height, info.fps);
    let n_hint = info.frames.unwrap_or(1).max(1);
    let keys = keyframes(n_hint);
    let key_list = keys.iter().map(|k| k.to_string()).collect::<Vec<_>>().join(",");
    let clock = std::time::Instant::now();
    let mut h = Helper::start(&python, &["discover", path, &key_list])?;
    let mut dets: Vec<Detection> = Vec::new();
    let total_work = (keys.len() * 10 + n_hint.div_ceil(params.every)) as u64;
    let mut seen_keys = 0usize;
    while let Some(line) = h.next(progress)? {
        let v: Vec<&str> = line.split_whitespace().collect();
        match v.first().copied() {
            Some("det") if v.len() == 102 => {
                let (Ok(k), Some(lms)) = (v[1].parse::<usize>(), parse_landmarks(&v[3..])) else {
                    continue;
                };
                if dets.last().is_none_or(|d| d.keyframe != k) {
                    seen_keys += 1;
                    progress.set((seen_keys * 10) as u64, total_work);
                }
                dets.push(Detection {
                    keyframe: k,
                    whole_frame: v[2] == "full",
                    landmarks: lms,
                });
            }
            Some("done") => break,
            _ => {}
        }
    }
    if let Some(e) = h.last_error.take() {
        h.kill();
        return Err(VisionError::PoseRuntime(e));
    }
    let ranked = people::people(&dets);
    if ranked.is_empty() {
        h.kill();
        return Err(VisionError::Target(format!(
            "nobody found: no person on any of the {} key frames searched",
            keys.len()
        )));
    }
    // 2. Follow each person (the ones ranked first on the key frames): one decoding of the
    // video, a thread per person in the runtime. Asked for the first of the ranking alone, the
    // key frames' favourite is followed on every frame and the others probed on every
    // PROBE_STRIDE-th: when the favourite clearly moves most even against the probes' bounds,
    // the ranking of everyone would put them first too, and the others are not followed.
    let followed: Vec<usize> = (0..ranked.len().min(MAX_FOLLOWED)).collect();
    let probing = chosen_only && params.every == 1 && followed.len() > 1;
    let strides: Vec<usize> = followed
        .iter()
        .map(|&pi| if probing && pi != 0 { PROBE_STRIDE } else { 1 })
        .collect();
    let frames_each = n_hint.div_ceil(params.every);
    let discover_seconds = clock.elapsed().as_secs_f64();
    let workers = if params.workers == 0 {
        std::thread::available_parallelism().map_or(1, |n| n.get())
    } else {
        params.workers
    };
    let whole_frame: Vec<bool> = followed
        .iter()
        .map(|&pi| {
            // The whole frame when the tracker would find this person by itself (the
            // whole-frame detection on every key frame where there was one); otherwise a crop
            // follows them.
            ranked[pi].whole_frame
                && (0..dets.len())
                    .filter(|&i| dets[i].whole_frame)
                    .all(|i| ranked[pi].detections.contains(&i))
        })
        .collect();
    let mut run = FollowRun {
        helper: &mut h,
        ranked: &ranked,
        dets: &dets,
        every: params.every,
        workers,
        progress,
        done: keys.len() as u64 * 10,
        total: (keys.len() * 10) as u64 + strides.iter().map(|&s| frames_each.div_ceil(s) as u64).sum::<u64>(),
        stages: PoseStages::default(),
    };
    let slots: Vec<(usize, bool, usize)> = (0..followed.len())
        .map(|i| (followed[i], whole_frame[i], strides[i]))
        .collect();
    let mut passes: Vec<Vec<Landmarks>> = run.follow(&slots)?;
    let mut probed: Vec<usize> = strides;
    let names: Vec<usize> = if params.all_landmarks {
        (0..33).collect()
    } else {
        COCO17.to_vec()
    };
    let need = presence_needed(frames_each);
    let (mut outs, track_seconds) = loop {
        if passes.iter().any(|f| f.is_empty()) {
            run.helper.kill();
            return Err(VisionError::Input("no frame could be decoded".into()));
        }
        let track_seconds = clock.elapsed().as_secs_f64() - discover_seconds;
        let tracks = Tracks {
            ranked: &ranked,
            dets: &dets,
            names: &names,
            min_visibility: params.min_visibility,
            fps: info.fps_known.then_some(fps),
        }
        .build(&followed, &passes, &probed)?;
        let outs: Vec<(f64, PoseOutput)> = tracks
            .into_iter()
            .enumerate()
            .map(|(slot, (motion, track, with_person))| {
                let frames = track.len();
                (
                    motion,
                    PoseOutput {
                        track,
                        people: Vec::new(),
                        chosen: slot,
                        frames,
                        frames_with_person: with_person,
                        fps,
                        size: (w, hgt),
                        whole_frame: whole_frame[slot],
                        discover_seconds,
                        track_seconds,
                        stages: run.stages,
                        cache: CacheStatus::Off,
                    },
                )
            })
            .collect();
        // Probed: someone who could clearly move most (their bound at least the floor and
        // MOTION_CLEAR times the favourite's motion), or a favourite too rarely found, and
        // everyone is followed on every frame after all.
        if probed.iter().any(|&s| s > 1) {
            let seen: Vec<(f64, usize)> = (0..outs.len())
                .map(|i| (outs[i].0, outs[i].1.frames_with_person * probed[i]))
                .collect();
            if !favourite_stays_first(seen[0], &seen[1..], need) {
                let rest: Vec<(usize, bool, usize)> =
                    (1..followed.len()).map(|i| (followed[i], whole_frame[i], 1)).collect();
                run.total += (frames_each * rest.len()) as u64;
                for (i, pass) in run.follow(&rest)?.into_iter().enumerate() {
                    passes[i + 1] = pass;
                }
                probed = vec![1; followed.len()];
                continue;
            }
        }
        break (outs, track_seconds);
    };
    let stages = run.stages;
    h.finish()?;
    for o in &mut outs {
        o.1.stages = stages;
        o.1.track_seconds = track_seconds;
    }
    // Someone followed on too few frames is not a candidate (a figure the detector saw once,
    // that the tracker never finds): the first of the ranking always stays.
    let best = outs
        .iter()
        .map(|o| o.1.frames_with_person * probed[o.1.chosen])
        .max()
        .unwrap_or(0);
    outs.retain(|o| {
        let seen = o.1.frames_with_person * probed[o.1.chosen];
        seen >= need || seen == best
    });
    // The ranking: the one who clearly moves most relative to their body first (by
    // `MOTION_CLEAR`, and at least `MOTION_FLOOR`); the others, and everyone when nobody
    // clearly moves most (a short clip, jitter correlated in time), in the key-frame ranking's
    // order (present and moving on most key frames, then the whole-frame tracker's, then the
    // largest). Probed, the favourite is first (nobody else could clearly move most).
    let order: Vec<usize> = {
        let mut o: Vec<usize> = (0..outs.len()).collect();
        let best = (0..outs.len()).max_by(|&x, &y| outs[x].0.total_cmp(&outs[y].0));
        if let (Some(b), false) = (best, probed.iter().any(|&s| s > 1)) {
            let clear =
                outs[b].0 >= MOTION_FLOOR && (0..outs.len()).all(|i| i == b || outs[b].0 >= MOTION_CLEAR * outs[i].0);
            if clear {
                o.retain(|&i| i != b);
                o.insert(0, b);
            }
        }
        o
    };
    let summaries: Vec<PersonSummary> = order
        .iter()
        .map(|&i| {
            let slot = outs[i].1.chosen;
            let p = &ranked[followed[slot]];
            PersonSummary {
                present: p.present,
                active: p.active,
                keyframes: keys.len(),
                first_box: p.boxes(&dets).first().map_or([f64::NAN; 4], |b| b.1),
                motion: outs[i].0,
                frames_with_person: outs[i].1.frames_with_person,
                probed: probed[slot],
            }
        })
        .collect();
    let mut ranked_out: Vec<PoseOutput> = Vec::with_capacity(order.len());
    let mut by_slot: Vec<Option<PoseOutput>> = outs.into_iter().map(|(_, o)| Some(o)).collect();
    for (rank, &slot) in order.iter().enumerate() {
        let mut o = by_slot[slot].take().expect("each slot once");
        o.chosen = rank;
        o.people = summaries.clone();
        ranked_out.push(o);
    }
    if ranked_out[0].frames_with_person == 0 {
        return Err(VisionError::Target("nobody found: no person on any frame".into()));
    }
    // A probe's keypoints are nobody's answer: the favourite alone is given.
    if summaries.iter().any(|p| p.probed > 1) {
        ranked_out.truncate(1);
    }
    Ok(ranked_out)
}

/// Others probed on every this many frames while the favourite of the key frames is followed on
/// every one (`estimate` of the automatic choice): a fifth of the work a person; the bound of a
/// still bystander stays below the performer's motion (the demo's: 0.8–3.9 against 5.6–7.2).
const PROBE_STRIDE: usize = 5;

/// Whether the favourite of the key frames (its motion and the frames it was found on) is first
/// of the ranking of everyone whatever the probed others' motion below their bounds (each its
/// bound and its frames found times its stride): found often enough, and nobody else could
/// clearly move most (a bound at least [`MOTION_FLOOR`] and [`MOTION_CLEAR`] times the
/// favourite's motion). Nobody clearly first, the ranking keeps the key frames' order: the
/// favourite first again.
fn favourite_stays_first(favourite: (f64, usize), probes: &[(f64, usize)], need: usize) -> bool {
    favourite.1 >= need
        && probes
            .iter()
            .all(|&(bound, seen)| seen < need || bound < MOTION_FLOOR || bound < MOTION_CLEAR * favourite.0)
}

/// Frames a person must be found on (of `frames` followed) to be a candidate.
fn presence_needed(frames: usize) -> usize {
    ((MIN_PRESENCE * frames as f64).ceil() as usize).max(5).min(frames)
}

/// The followers' passes made tracks: [`Tracks::build`].
struct Tracks<'a> {
    ranked: &'a [Person],
    dets: &'a [Detection],
    names: &'a [usize],
    min_visibility: f64,
    fps: Option<f64>,
}

impl Tracks<'_> {
    /// Each follower's track (`followed[s]`'s pass `passes[s]`, on every `probed[s]`-th frame):
    /// landmarks away from the person's own path are someone else's, and where two followers
    /// landed on the same person the one whose path does not lead there loses the frame
    /// ([`people::separate`], on the frames both have). Per follower: its motion
    /// ([`viewsync_pipeline::people::motion`], a probe's [`viewsync_pipeline::people::motion_bound`]),
    /// the track, and the frames with the person.
    fn build(
        &self,
        followed: &[usize],
        passes: &[Vec<Landmarks>],
        probed: &[usize],
    ) -> Result<Vec<(f64, Track, usize)>, VisionError> {
        let (ranked, dets) = (self.ranked, self.dets);
        // Every frame any follower said, and each follower's landmarks there (None elsewhere).
        let mut all: Vec<usize> = passes.iter().flatten().map(|x| x.0).collect();
        all.sort_unstable();
        all.dedup();
        let mut kept: Vec<Vec<Option<Vec<[f64; 3]>>>> = passes
            .iter()
            .zip(followed)
            .map(|(frames, &pi)| {
                let mut row = vec![None; all.len()];
                for (k, lms) in frames {
                    let at = all.binary_search(k).expect("a frame said");
                    row[at] = lms.clone().filter(|l| {
                        ranked[pi]
                            .box_at(dets, *k)
                            .is_none_or(|b| people::box_distance(&b, &people::bbox(l)) < people::LINK_HEIGHTS)
                    });
                }
                row
            })
            .collect();
        let paths: Vec<Vec<Option<[f64; 4]>>> = followed
            .iter()
            .map(|&pi| all.iter().map(|&k| ranked[pi].box_at(dets, k)).collect())
            .collect();
        people::separate(&mut kept, &paths, SAME_PERSON_HEIGHTS);
        let np = self.names.len();
        let mut out = Vec::with_capacity(followed.len());
        for slot in 0..followed.len() {
            let frames: Vec<usize> = passes[slot].iter().map(|x| x.0).collect();
            let mut coords = Vec::with_capacity(frames.len() * np);
            let mut conf = Vec::with_capacity(frames.len() * np);
            let mut with_person = 0;
            for k in &frames {
                match &kept[slot][all.binary_search(k).expect("a frame said")] {
                    Some(l) => {
                        with_person += 1;
                        for &i in self.names {
                            let [x, y, vis] = l[i];
                            let keep = vis >= self.min_visibility && x.is_finite() && y.is_finite();
                            coords.push(if keep { [x, y] } else { [f64::NAN; 2] });
                            conf.push(vis.clamp(0.0, 1.0));
                        }
                    }
                    None => {
                        coords.extend(std::iter::repeat_n([f64::NAN; 2], np));
                        conf.extend(std::iter::repeat_n(0.0, np));
                    }
                }
            }
            let mut track = Track::new(
                frames.iter().map(|&k| k as i64).collect(),
                self.names.iter().map(|&i| MEDIAPIPE_LANDMARKS[i].to_string()).collect(),
                coords,
                Some(conf),
            )?;
            // The container's frame rate times the track against another video's (a stream
            // without one leaves it unknown).
            track.fps = self.fps;
            let motion = if probed[slot] > 1 {
                viewsync_pipeline::people::motion_bound(&track, probed[slot])
            } else {
                viewsync_pipeline::people::motion(&track)
            };
            out.push((motion, track, with_person));
        }
        Ok(out)
    }
}

/// One run of the helper's followers: `follow` sends a spec and reads the passes.
struct FollowRun<'a> {
    helper: &'a mut Helper,
    ranked: &'a [Person],
    dets: &'a [Detection],
    every: usize,
    workers: usize,
    progress: &'a dyn Progress,
    /// Work done and in all (the progress bar's units: a key frame 10, a person's frame 1).
    done: u64,
    total: u64,
    stages: PoseStages,
}

impl FollowRun<'_> {
    /// Follows `slots` (person index, on the whole frame, stride): each one's frames in order.
    fn follow(&mut self, slots: &[(usize, bool, usize)]) -> Result<Vec<Vec<Landmarks>>, VisionError> {
        let (ranked, dets) = (self.ranked, self.dets);
        let mut spec = String::new();
        for &(pi, whole_frame, stride) in slots {
            if whole_frame {
                spec.push_str(&format!("person {pi} full {stride}\n"));
            } else {
                spec.push_str(&format!("person {pi} crop {stride}\n"));
                for (f, b) in ranked[pi].boxes(dets) {
                    spec.push_str(&format!("box {pi} {f} {} {} {} {}\n", b[0], b[1], b[2], b[3]));
                }
                // The others, painted out of the crop: the detector takes the most prominent
                // person.
                for (id, other) in ranked.iter().enumerate().filter(|(i, _)| *i != pi) {
                    for (f, b) in other.boxes(dets) {
                        spec.push_str(&format!("mask {pi} {id} {f} {} {} {} {}\n", b[0], b[1], b[2], b[3]));
                    }
                }
            }
        }
        let spec_file =
            tempfile::NamedTempFile::new().map_err(|e| viewsync_io::IoError::io(Path::new("(temporary)"), e))?;
        std::fs::write(spec_file.path(), spec).map_err(|e| viewsync_io::IoError::io(spec_file.path(), e))?;
        self.helper.send(&format!(
            "follow {} {} {}",
            self.every,
            spec_file.path().to_str().expect("temporary paths are UTF-8"),
            self.workers
        ))?;
        let mut passes: Vec<Vec<Landmarks>> = vec![Vec::new(); slots.len()];
        while let Some(line) = self.helper.next(self.progress)? {
            let v: Vec<&str> = line.split_whitespace().collect();
            match v.first().copied() {
                Some("f") if v.len() >= 4 => {
                    let (Ok(id), Ok(k)) = (v[1].parse::<usize>(), v[2].parse::<usize>()) else {
                        continue;
                    };
                    let Some(slot) = slots.iter().position(|s| s.0 == id) else {
                        continue;
                    };
                    passes[slot].push((k, parse_landmarks(&v[3..])));
                    self.done += 1;
                    self.progress.set(self.done, self.total.max(self.done));
                }
                Some("stat") if v.len() == 3 => {
                    if let (Some(slot), Ok(x)) = (self.stages.slot(v[1]), v[2].parse::<f64>()) {
                        *slot = x;
                    }
                }
                Some("done") => break,
                _ => {}
            }
        }
        if let Some(e) = self.helper.last_error.take() {
            self.helper.kill();
            return Err(VisionError::PoseRuntime(e));
        }
        // The segments of a long clip arrive side by side: in frame order again.
        for frames in &mut passes {
            frames.sort_by_key(|(k, _)| *k);
            if frames.windows(2).any(|w| w[0].0 == w[1].0) {
                return Err(VisionError::PoseRuntime("the pose runtime said a frame twice".into()));
            }
        }
        Ok(passes)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn key_frames_span_the_clip() {
        assert_eq!(keyframes(0), Vec::<usize>::new());
        assert_eq!(keyframes(1), vec![0]);
        assert_eq!(keyframes(100), vec![0, 49, 99]);
        let k = keyframes(100_000);
        assert_eq!(k.len(), MAX_KEYFRAMES);
        assert_eq!((k[0], *k.last().unwrap()), (0, 99_999));
    }

    #[test]
    fn a_probe_that_could_move_most_has_everyone_followed() {
        let need = presence_needed(600);
        assert_eq!(need, 60);
        // The demo's looped cam01 and cam04: the performer against a still bystander's bound,
        // and against a figure's.
        assert!(favourite_stays_first((5.89, 600), &[(0.87, 600)], need));
        assert!(favourite_stays_first((5.65, 600), &[(3.00, 275)], need));
        // A probe that may clearly move most, or a favourite found too rarely: everyone.
        assert!(!favourite_stays_first((1.0, 600), &[(1.6, 600)], need));
        assert!(!favourite_stays_first((5.0, 59), &[(0.1, 600)], need));
        // Unless the probe itself is too rarely found, or its bound below the floor.
        assert!(favourite_stays_first((1.0, 600), &[(1.6, 55)], need));
        assert!(favourite_stays_first((0.05, 600), &[(0.15, 600)], need));
        assert!(!favourite_stays_first((1.0, 600), &[(0.5, 600), (2.0, 600)], need));
    }

    #[test]
    fn coco_names_are_mediapipe_names() {
        let names: Vec<&str> = COCO17.iter().map(|&i| MEDIAPIPE_LANDMARKS[i]).collect();
        assert_eq!(names, viewsync_io::pose::COCO_17);
    }

    #[test]
    fn helper_lines_parse() {
        let v: Vec<String> = (0..99).map(|i| i.to_string()).collect();
        let r: Vec<&str> = v.iter().map(|s| s.as_str()).collect();
        let l = parse_landmarks(&r).unwrap();
        assert_eq!(l[1], [3.0, 4.0, 5.0]);
        assert!(parse_landmarks(&r[1..]).is_none());
    }

    #[test]
    fn a_missing_runtime_is_a_clear_error() {
        let p = PoseParams {
            python: Some(PathBuf::from("/nonexistent/python")),
            ..PoseParams::default()
        };
        let dir = tempfile::tempdir().unwrap();
        let v = dir.path().join("v.mp4");
        std::fs::write(&v, b"x").unwrap();
        let e = estimate(&v, &p, &viewsync_pipeline::Silent).unwrap_err().to_string();
        assert!(e.contains("v.mp4") && e.contains("pose runtime"), "{e}");
    }
}
