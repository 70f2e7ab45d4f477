//! Pose-estimator outputs read as tracks: OpenPose JSON folders (BODY_25 and COCO-18), COCO-style
//! keypoint JSON (results lists or datasets with `images`/`annotations`), and DeepLabCut CSV
//! (single animal, three header rows). Keypoints are named as the tracks of viewsync name body
//! points (`right_wrist`, `left_ankle`, …), so the same point in two estimators' outputs pairs up.
//! Keypoints with zero confidence become missing values; the confidence goes to the track's
//! `confidence` column.
use crate::error::IoError;
use crate::track::{apply_gaps, LoadedTrack, Track, TrackOptions};
use serde_json::Value;
use std::path::Path;

/// OpenPose BODY_25 keypoint order.
pub const BODY_25: [&str; 25] = [
    "nose",
    "neck",
    "right_shoulder",
    "right_elbow",
    "right_wrist",
    "left_shoulder",
    "left_elbow",
    "left_wrist",
    "mid_hip",
    "right_hip",
    "right_knee",
    "right_ankle",
    "left_hip",
    "left_knee",
    "left_ankle",
    "right_eye",
    "left_eye",
    "right_ear",
    "left_ear",
    "left_big_toe",
    "left_small_toe",
    "left_heel",
    "right_big_toe",
    "right_small_toe",
    "right_heel",
];

/// OpenPose COCO-18 keypoint order.
pub const COCO_18: [&str; 18] = [
    "nose",
    "neck",
    "right_shoulder",
    "right_elbow",
    "right_wrist",
    "left_shoulder",
    "left_elbow",
    "left_wrist",
    "right_hip",
    "right_knee",
    "right_ankle",
    "left_hip",
    "left_knee",
    "left_ankle",
    "right_eye",
    "left_eye",
    "right_ear",
    "left_ear",
];

/// COCO-17 keypoint order (COCO keypoint JSON).
pub const COCO_17: [&str; 17] = [
    "nose",
    "left_eye",
    "right_eye",
    "left_ear",
    "right_ear",
    "left_shoulder",
    "right_shoulder",
    "left_elbow",
    "right_elbow",
    "left_wrist",
    "right_wrist",
    "left_hip",
    "right_hip",
    "left_knee",
    "right_knee",
    "left_ankle",
    "right_ankle",
];

/// Input formats.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PoseFormat {
    /// viewsync's track CSV.
    Track,
    /// A folder of OpenPose `*_keypoints.json`.
    OpenPose,
    /// COCO keypoint JSON.
    Coco,
    /// DeepLabCut CSV.
    DeepLabCut,
}

/// Video files that stand in for tracks, by extension (a folder of frames is not one here):
/// the command line and the Python package pose them for their keypoints.
pub const VIDEO_EXTENSIONS: [&str; 9] = ["mp4", "mov", "avi", "mkv", "webm", "m4v", "mpg", "mpeg", "wmv"];

/// Whether `path` names a video file (by its extension, in any case).
pub fn is_video(path: &Path) -> bool {
    path.extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| VIDEO_EXTENSIONS.iter().any(|v| v.eq_ignore_ascii_case(e)))
}

// A `--format` name: `track` (or `csv`), `openpose`, `coco`, `dlc` (or `deeplabcut`).
viewsync_types::choice_names!(
    PoseFormat,
    "format",
    "track, openpose, coco or dlc",
    [
        ("track", PoseFormat::Track),
        ("csv", PoseFormat::Track),
        ("openpose", PoseFormat::OpenPose),
        ("coco", PoseFormat::Coco),
        ("dlc", PoseFormat::DeepLabCut),
        ("deeplabcut", PoseFormat::DeepLabCut),
    ]
);

impl PoseFormat {
    /// Guesses the format of a path: a folder is OpenPose, `.json` COCO, a CSV whose first
    /// field is `scorer` DeepLabCut, any other file a track.
    pub fn detect(path: &Path) -> Self {
        if path.is_dir() {
            return Self::OpenPose;
        }
        if path.extension().is_some_and(|e| e.eq_ignore_ascii_case("json")) {
            return Self::Coco;
        }
        // Standard input (`-`), a pipe or a device: a track, and nothing read here (what is
        // read from a pipe is gone for the reader).
        if path == Path::new(crate::track::STDIN_PATH) || !std::fs::metadata(path).is_ok_and(|m| m.is_file()) {
            return Self::Track;
        }
        let mut head = Vec::with_capacity(64);
        if let Ok(f) = std::fs::File::open(path) {
            use std::io::Read;
            let _ = f.take(64).read_to_end(&mut head);
        }
        let head = String::from_utf8_lossy(&head)
            .trim_start_matches('\u{feff}')
            .to_ascii_lowercase();
        if head.starts_with("scorer") {
            Self::DeepLabCut
        } else {
            Self::Track
        }
    }
}

/// Options for pose inputs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PoseOptions {
    /// Which person of a multi-person frame (0 = the first listed).
    pub person: usize,
    /// Keypoints below this confidence become missing values.
    pub min_confidence: f64,
    /// Gap filling, as for tracks.
    pub track: TrackOptions,
}

impl Default for PoseOptions {
    fn default() -> Self {
        Self {
            person: 0,
            // OpenPose reports 0 for undetected keypoints; anything above is a detection.
            min_confidence: 1e-6,
            track: TrackOptions::default(),
        }
    }
}

fn read_json(path: &Path) -> Result<Value, IoError> {
    let text = std::fs::read_to_string(path).map_err(|e| IoError::io(path, e))?;
    serde_json::from_str(&text).map_err(|e| {
        IoError::at(
            &path.display().to_string(),
            Some(e.line() as u64),
            format!("invalid JSON: {e}"),
        )
    })
}

/// Builds a track from per-frame flat `[x, y, c, …]` keypoint lists (`None` = nobody).
/// `numbered`: the frame numbers are a video's (skipped numbers become missing frames); COCO's
/// image ids need not be, and are kept as they are.
fn track_from_frames(
    file: &str,
    frames: Vec<i64>,
    names: &[&str],
    per_frame: Vec<Option<Vec<f64>>>,
    opts: &PoseOptions,
    numbered: bool,
) -> Result<LoadedTrack, IoError> {
    let np = names.len();
    let mut coords = Vec::with_capacity(frames.len() * np);
    let mut conf = Vec::with_capacity(frames.len() * np);
    for kp in &per_frame {
        for p in 0..np {
            let (x, y, c) = match kp {
                Some(v) => (v[3 * p], v[3 * p + 1], v[3 * p + 2]),
                None => (f64::NAN, f64::NAN, 0.0),
            };
            if c >= opts.min_confidence && x.is_finite() && y.is_finite() {
                coords.push([x, y]);
            } else {
                coords.push([f64::NAN; 2]);
            }
            conf.push(c.clamp(0.0, 1.0));
        }
    }
    if frames.is_empty() {
        return Err(IoError::file(file, "no frames"));
    }
    let mut track = Track::new(
        frames,
        names.iter().map(|s| s.to_string()).collect(),
        coords,
        Some(conf),
    )
    .map_err(|e| IoError::file(file, e.to_string()))?;
    // Keypoints never detected at all are dropped rather than refused: estimators list every
    // keypoint of their model, and a side view never sees the far ear.
    let keep: Vec<usize> = (0..np)
        .filter(|&p| (0..track.len()).any(|f| track.coords[f * np + p][0].is_finite()))
        .collect();
    if keep.is_empty() {
        return Err(IoError::file(file, "no keypoint is detected in any frame"));
    }
    if keep.len() < np {
        track = track.select_points(&keep);
    }
    let numbers = track.frames.clone();
    let max_jump = crate::track::MAX_FRAME_JUMP;
    let contiguous = |t: Track| {
        if numbered {
            t.with_missing_frames(max_jump)
        } else {
            Ok(t)
        }
    };
    let mut track = contiguous(track).map_err(|(k, jump)| {
        IoError::file(
            file,
            format!(
                "frame {} follows frame {} ({jump} numbers later, more than {}): not one recording's frames",
                numbers[k],
                numbers[k - 1],
                crate::track::MAX_FRAME_JUMP
            ),
        )
    })?;
    let filled = apply_gaps(&mut track, file, opts.track.gaps)?;
    Ok(LoadedTrack { track, filled })
}

fn numbers(file: &str, v: &Value, what: &str) -> Result<Vec<f64>, IoError> {
    let arr = v
        .as_array()
        .ok_or_else(|| IoError::file(file, format!("{what} is not a list of numbers")))?;
    arr.iter()
        .map(|x| {
            x.as_f64()
                .ok_or_else(|| IoError::file(file, format!("{what} holds a non-number: {x}")))
        })
        .collect()
}

/// The frame number in an OpenPose file name (`name_000000000012_keypoints.json` → 12).
fn openpose_frame(name: &str) -> Option<i64> {
    let stem = name.strip_suffix("_keypoints.json")?;
    let digits: String = stem.chars().rev().take_while(|c| c.is_ascii_digit()).collect();
    digits.chars().rev().collect::<String>().parse().ok()
}

/// An OpenPose output folder's `*_keypoints.json` files with their frame numbers, in frame
/// order.
pub fn openpose_files(dir: &Path) -> Result<Vec<(i64, std::path::PathBuf)>, IoError> {
    let mut files = Vec::new();
    for e in std::fs::read_dir(dir).map_err(|e| IoError::io(dir, e))? {
        let p = e.map_err(|e| IoError::io(dir, e))?.path();
        let name = p.file_name().and_then(|n| n.to_str()).unwrap_or("").to_string();
        if let Some(f) = openpose_frame(&name) {
            files.push((f, p));
        }
    }
    files.sort();
    Ok(files)
}

/// Every person of every frame of an OpenPose output folder: the folder's name, the frame
/// numbers, the keypoint model's names, and per frame the people's flat `[x, y, c, …]` lists.
type Frames = (String, Vec<i64>, &'static [&'static str], Vec<Vec<Vec<f64>>>);

fn openpose_frames(dir: &Path) -> Result<Frames, IoError> {
    let dname = dir.display().to_string();
    let mut files: Vec<(i64, std::path::PathBuf)> = Vec::new();
    for e in std::fs::read_dir(dir).map_err(|e| IoError::io(dir, e))? {
        let p = e.map_err(|e| IoError::io(dir, e))?.path();
        let name = p.file_name().and_then(|n| n.to_str()).unwrap_or("").to_string();
        if name.ends_with("_keypoints.json") {
            let f = openpose_frame(&name)
                .ok_or_else(|| IoError::file(&p.display().to_string(), "no frame number before _keypoints.json"))?;
            files.push((f, p));
        }
    }
    if files.is_empty() {
        return Err(IoError::file(
            &dname,
            "no *_keypoints.json files (is this a folder of OpenPose JSON output?)",
        ));
    }
    files.sort();
    if let Some(w) = files.windows(2).find(|w| w[0].0 == w[1].0) {
        return Err(IoError::file(
            &dname,
            format!(
                "two files for frame {}: {} and {}",
                w[0].0,
                w[0].1.display(),
                w[1].1.display()
            ),
        ));
    }
    let mut names: Option<&'static [&'static str]> = None;
    let mut per_frame = Vec::with_capacity(files.len());
    for (_, p) in &files {
        let file = p.display().to_string();
        let v = read_json(p)?;
        let people = v
            .get("people")
            .and_then(|x| x.as_array())
            .ok_or_else(|| IoError::file(&file, "no \"people\" list"))?;
        let mut here = Vec::with_capacity(people.len());
        for person in people {
            let kp = numbers(
                &file,
                person.get("pose_keypoints_2d").unwrap_or(&Value::Null),
                "pose_keypoints_2d",
            )?;
            let model: &'static [&'static str] = match kp.len() {
                75 => &BODY_25,
                54 => &COCO_18,
                k => {
                    return Err(IoError::file(
                        &file,
                        format!("pose_keypoints_2d has {k} numbers: expected 75 (BODY_25) or 54 (COCO-18)"),
                    ));
                }
            };
            if names.is_some_and(|n| n.len() != model.len()) {
                return Err(IoError::file(&file, "the keypoint model changes between frames"));
            }
            names = Some(model);
            here.push(kp);
        }
        per_frame.push(here);
    }
    let names = names.ok_or_else(|| IoError::file(&dname, "nobody appears in any frame"))?;
    Ok((dname, files.iter().map(|f| f.0).collect(), names, per_frame))
}

/// Reads an OpenPose output folder (`*_keypoints.json`, one per frame): the person listed
/// `opts.person`-th in each frame.
pub fn load_openpose(dir: &Path, opts: &PoseOptions) -> Result<LoadedTrack, IoError> {
    let (dname, frames, names, people) = openpose_frames(dir)?;
    if people.iter().all(|p| p.len() <= opts.person) {
        return Err(IoError::file(
            &dname,
            format!("person {} appears in no frame", opts.person),
        ));
    }
    let per_frame = people.into_iter().map(|p| p.into_iter().nth(opts.person)).collect();
    track_from_frames(&dname, frames, names, per_frame, opts, true)
}

/// Every person of every image of a COCO keypoint JSON file (see [`load_coco`]).
fn coco_frames(path: &Path) -> Result<Frames, IoError> {
    let file = path.display().to_string();
    let v = read_json(path)?;
    let anns: &Vec<Value> = match &v {
        Value::Array(a) => a,
        Value::Object(o) => o
            .get("annotations")
            .and_then(|a| a.as_array())
            .ok_or_else(|| IoError::file(&file, "expected a list of results or an object with \"annotations\""))?,
        _ => {
            return Err(IoError::file(
                &file,
                "expected a list of results or an object with \"annotations\"",
            ))
        }
    };
    let mut images: Vec<i64> = match v.get("images").and_then(|i| i.as_array()) {
        Some(imgs) => imgs
            .iter()
            .filter_map(|i| i.get("id").and_then(|x| x.as_i64()))
            .collect(),
        None => Vec::new(),
    };
    let mut by_image: std::collections::BTreeMap<i64, Vec<(f64, Vec<f64>)>> = Default::default();
    for (k, a) in anns.iter().enumerate() {
        let id = a
            .get("image_id")
            .and_then(|x| x.as_i64())
            .ok_or_else(|| IoError::file(&file, format!("annotation {} has no integer image_id", k + 1)))?;
        if id < 0 {
            return Err(IoError::file(
                &file,
                format!(
                    "annotation {}: image_id {id} is negative (frames are numbered from 0)",
                    k + 1
                ),
            ));
        }
        let kp = numbers(
            &file,
            a.get("keypoints").unwrap_or(&Value::Null),
            &format!("keypoints of annotation {}", k + 1),
        )?;
        if kp.len() != 51 {
            return Err(IoError::file(
                &file,
                format!(
                    "annotation {} has {} keypoint numbers, expected 51 (17 COCO keypoints)",
                    k + 1,
                    kp.len()
                ),
            ));
        }
        // Dataset visibilities are 0/1/2; results carry a score per person.
        let score = a.get("score").and_then(|x| x.as_f64());
        let kp: Vec<f64> = kp
            .chunks(3)
            .flat_map(|c| {
                let conf = match score {
                    Some(s) => {
                        if c[2] > 0.0 {
                            s.clamp(0.0, 1.0)
                        } else {
                            0.0
                        }
                    }
                    None => {
                        if c[2] > 0.0 {
                            1.0
                        } else {
                            0.0
                        }
                    }
                };
                [c[0], c[1], conf]
            })
            .collect();
        by_image.entry(id).or_default().push((score.unwrap_or(1.0), kp));
    }
    if images.is_empty() {
        images = by_image.keys().copied().collect();
    }
    images.sort();
    images.dedup();
    let per_frame = images
        .iter()
        .map(|id| {
            by_image
                .get(id)
                .map_or_else(Vec::new, |people| people.iter().map(|p| p.1.clone()).collect())
        })
        .collect();
    Ok((file, images, &COCO_17, per_frame))
}

/// Reads COCO keypoint JSON: a results list `[{"image_id", "keypoints", "score"}, …]` or a
/// dataset `{"images": […], "annotations": […]}`; frames are image ids in increasing order.
/// The person listed `opts.person`-th in each image.
pub fn load_coco(path: &Path, opts: &PoseOptions) -> Result<LoadedTrack, IoError> {
    let (file, images, names, people) = coco_frames(path)?;
    // A person index no image has that many people for is the user's mistake, not an
    // estimator that found no keypoint.
    let most = people.iter().map(|p| p.len()).max().unwrap_or(0);
    if opts.person >= most {
        return Err(IoError::file(
            &file,
            format!(
                "person {} appears in no image: at most {most} per image (persons are numbered from 0)",
                opts.person
            ),
        ));
    }
    let per_frame = people.into_iter().map(|p| p.into_iter().nth(opts.person)).collect();
    track_from_frames(&file, images, names, per_frame, opts, false)
}

/// Reads a DeepLabCut CSV (header rows `scorer`, `bodyparts`, `coords`, then one row per frame:
/// index, then x, y, likelihood per body part).
pub fn load_deeplabcut(path: &Path, opts: &PoseOptions) -> Result<LoadedTrack, IoError> {
    let file = path.display().to_string();
    let f = std::fs::File::open(path).map_err(|e| IoError::io(path, e))?;
    let mut rdr = csv::ReaderBuilder::new()
        .has_headers(false)
        .flexible(true)
        .from_reader(std::io::BufReader::new(f));
    let mut rows = rdr.records();
    let mut header = |want: &str, line: u64| -> Result<csv::StringRecord, IoError> {
        let r = rows
            .next()
            .ok_or_else(|| IoError::at(&file, Some(line), format!("missing header row `{want},…`")))?
            .map_err(|e| crate::error::csv_error(&file, e))?;
        let first = r
            .get(0)
            .unwrap_or("")
            .trim_start_matches('\u{feff}')
            .to_ascii_lowercase();
        if first == "individuals" {
            return Err(IoError::at(
                &file,
                Some(line),
                "multi-animal DeepLabCut files (an `individuals` row) are not supported: export one individual",
            ));
        }
        if first != want {
            return Err(IoError::at(
                &file,
                Some(line),
                format!(
                    "expected the DeepLabCut header row `{want},…`, found `{}`",
                    r.get(0).unwrap_or("")
                ),
            ));
        }
        Ok(r)
    };
    header("scorer", 1)?;
    let parts = header("bodyparts", 2)?;
    let coords = header("coords", 3)?;
    if parts.len() != coords.len() || (parts.len() - 1) % 3 != 0 || parts.len() < 4 {
        return Err(IoError::at(
            &file,
            Some(3),
            "the header must list x, y, likelihood for every body part",
        ));
    }
    let mut names: Vec<String> = Vec::new();
    for k in (1..parts.len()).step_by(3) {
        let trio = [coords.get(k), coords.get(k + 1), coords.get(k + 2)];
        if trio != [Some("x"), Some("y"), Some("likelihood")] {
            return Err(IoError::at(
                &file,
                Some(3),
                format!("columns {}–{} must be x, y, likelihood", k + 1, k + 3),
            ));
        }
        let name = parts.get(k).unwrap_or("").to_string();
        if name.is_empty() {
            return Err(IoError::at(
                &file,
                Some(2),
                format!("column {} has no body-part name", k + 1),
            ));
        }
        if let Some(first) = names.iter().position(|n| n == &name) {
            return Err(IoError::at(
                &file,
                Some(2),
                format!(
                    "body part '{}' is named twice (columns {} and {}): name each once",
                    crate::track::cut_for_message(&name, crate::track::MAX_ECHOED_NAME),
                    3 * first + 2,
                    k + 1
                ),
            ));
        }
        names.push(name);
    }
    let np = names.len();
    let mut frames = Vec::new();
    let mut per_frame = Vec::new();
    for rec in rdr.records() {
        let rec = rec.map_err(|e| crate::error::csv_error(&file, e))?;
        let line = rec.position().map(|p| p.line()).unwrap_or(0);
        if rec.len() != 1 + 3 * np {
            return Err(IoError::at(
                &file,
                Some(line),
                format!("expected {} fields, found {}", 1 + 3 * np, rec.len()),
            ));
        }
        let idx = rec.get(0).unwrap_or("");
        // A number must be a frame number as it is: `-4` or `5.4` is no frame 4.
        if idx.parse::<f64>().is_ok() && !idx.parse::<i64>().is_ok_and(|v| v >= 0) {
            return Err(IoError::at(
                &file,
                Some(line),
                format!("index '{idx}' is not a frame number (a non-negative integer)"),
            ));
        }
        // The index is a frame number, or an image path ending in one (labelled-data exports).
        let digits: String = idx
            .trim_end_matches(|c: char| !c.is_ascii_digit())
            .chars()
            .rev()
            .take_while(|c| c.is_ascii_digit())
            .collect();
        let frame: i64 = digits
            .chars()
            .rev()
            .collect::<String>()
            .parse()
            .map_err(|_| IoError::at(&file, Some(line), format!("index '{idx}' holds no frame number")))?;
        let mut kp = Vec::with_capacity(3 * np);
        for k in 1..rec.len() {
            let s = rec.get(k).unwrap_or("");
            let v = if s.is_empty() || s.eq_ignore_ascii_case("nan") {
                f64::NAN
            } else {
                s.parse::<f64>()
                    .map_err(|_| IoError::at(&file, Some(line), format!("value '{s}' is not a number")))?
            };
            kp.push(v);
        }
        for p in 0..np {
            if !kp[3 * p + 2].is_finite() {
                kp[3 * p + 2] = 0.0;
            }
        }
        if frames.last().is_some_and(|&l| frame <= l) {
            return Err(IoError::at(
                &file,
                Some(line),
                format!("frame {frame} does not come after the previous one"),
            ));
        }
        frames.push(frame);
        per_frame.push(Some(kp));
    }
    let refs: Vec<&str> = names.iter().map(|s| s.as_str()).collect();
    track_from_frames(&file, frames, &refs, per_frame, opts, true)
}

/// Two detections on consecutive frames are one person when their keypoints are within this
/// many body heights (median over the keypoints both have).
pub const LINK_HEIGHTS: f64 = 0.5;
/// A person not seen for more than this many frames is not linked again (a new one starts).
pub const LINK_MAX_GAP: usize = 30;
/// A person seen on fewer than this fraction of the frames (or 5 frames) is not a candidate: a
/// false detection, someone passing.
pub const MIN_PRESENCE: f64 = 0.1;

/// Median distance between two flat `[x, y, c, …]` lists' keypoints seen in both (confidence at
/// least `min_c`), in the first one's heights; `None` with fewer than three shared.
fn keypoint_distance(a: &[f64], b: &[f64], min_c: f64) -> Option<f64> {
    let seen = |v: &[f64], p: usize| v[3 * p + 2] >= min_c && v[3 * p].is_finite() && v[3 * p + 1].is_finite();
    let np = a.len() / 3;
    let pts: Vec<usize> = (0..np).filter(|&p| seen(a, p)).collect();
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for &p in &pts {
        for d in 0..2 {
            lo[d] = lo[d].min(a[3 * p + d]);
            hi[d] = hi[d].max(a[3 * p + d]);
        }
    }
    let h = (hi[0] - lo[0]).max(hi[1] - lo[1]).max(1e-9);
    let mut d: Vec<f64> = pts
        .iter()
        .filter(|&&p| seen(b, p))
        .map(|&p| (a[3 * p] - b[3 * p]).hypot(a[3 * p + 1] - b[3 * p + 1]) / h)
        .collect();
    if d.len() < 3 {
        return None;
    }
    d.sort_by(f64::total_cmp);
    Some(d[d.len() / 2])
}

/// The people of a multi-person file linked across frames: each frame's detections matched
/// greedily, nearest first, to the people of the frames before ([`LINK_HEIGHTS`],
/// [`LINK_MAX_GAP`]); per person, the flat list of each frame (`None` where not seen).
fn link_people(people: &[Vec<Vec<f64>>], min_c: f64) -> Vec<Vec<Option<usize>>> {
    // Per identity: the detection index on each frame.
    let mut ids: Vec<Vec<Option<usize>>> = Vec::new();
    let mut last: Vec<(usize, usize)> = Vec::new(); // (frame, detection) last seen
    for (f, dets) in people.iter().enumerate() {
        let mut cand: Vec<(f64, usize, usize)> = Vec::new();
        for (i, &(lf, ld)) in last.iter().enumerate() {
            if f - lf > LINK_MAX_GAP {
                continue;
            }
            for (d, kp) in dets.iter().enumerate() {
                if let Some(dist) = keypoint_distance(&people[lf][ld], kp, min_c) {
                    if dist < LINK_HEIGHTS * (f - lf) as f64 {
                        cand.push((dist, i, d));
                    }
                }
            }
        }
        cand.sort_by(|x, y| x.0.total_cmp(&y.0));
        let (mut used_i, mut used_d) = (vec![false; ids.len()], vec![false; dets.len()]);
        for (_, i, d) in cand {
            if !used_i[i] && !used_d[d] {
                used_i[i] = true;
                used_d[d] = true;
                ids[i][f] = Some(d);
                last[i] = (f, d);
            }
        }
        for d in 0..dets.len() {
            if !used_d[d] {
                let mut v = vec![None; people.len()];
                v[f] = Some(d);
                ids.push(v);
                last.push((f, d));
            }
        }
    }
    ids
}

/// Every person of an input, each as a track of their own: for OpenPose folders and COCO files,
/// the detections linked across frames into people (a file's person index is only the order of
/// one frame's list), the ones seen on at least [`MIN_PRESENCE`] of the frames, most frames
/// first; for the single-person formats, the one track.
pub fn load_people(path: &Path, format: Option<PoseFormat>, opts: &PoseOptions) -> Result<Vec<LoadedTrack>, IoError> {
    let format = format.unwrap_or_else(|| PoseFormat::detect(path));
    let (file, frames, names, people) = match format {
        PoseFormat::OpenPose => openpose_frames(path)?,
        PoseFormat::Coco => coco_frames(path)?,
        PoseFormat::Track | PoseFormat::DeepLabCut => return Ok(vec![load_any(path, Some(format), opts)?]),
    };
    let numbered = format == PoseFormat::OpenPose;
    // One person per frame at most: the file's person, as it is read alone (nothing to link,
    // and a glitch that jumps is not a second person).
    if people.iter().all(|p| p.len() <= 1) {
        let per_frame = people.into_iter().map(|p| p.into_iter().next()).collect();
        return Ok(vec![track_from_frames(
            &file, frames, names, per_frame, opts, numbered,
        )?]);
    }
    let ids = link_people(&people, opts.min_confidence);
    let need = ((MIN_PRESENCE * frames.len() as f64).ceil() as usize)
        .max(5)
        .min(frames.len());
    let mut kept: Vec<(usize, Vec<Option<usize>>)> = ids
        .into_iter()
        .map(|v| (v.iter().filter(|d| d.is_some()).count(), v))
        .filter(|(k, _)| *k >= need)
        .collect();
    kept.sort_by_key(|k| std::cmp::Reverse(k.0));
    if kept.is_empty() {
        return Err(IoError::file(&file, format!("nobody is seen on {need} frames or more")));
    }
    kept.into_iter()
        .map(|(_, v)| {
            let per_frame = v
                .iter()
                .enumerate()
                .map(|(f, d)| d.map(|d| people[f][d].clone()))
                .collect();
            track_from_frames(&file, frames.clone(), names, per_frame, opts, numbered)
        })
        .collect()
}

/// Reads any supported input as a track.
pub fn load_any(path: &Path, format: Option<PoseFormat>, opts: &PoseOptions) -> Result<LoadedTrack, IoError> {
    match format.unwrap_or_else(|| PoseFormat::detect(path)) {
        PoseFormat::Track => crate::track::load_track(path, &opts.track),
        PoseFormat::OpenPose => load_openpose(path, opts),
        PoseFormat::Coco => load_coco(path, opts),
        PoseFormat::DeepLabCut => load_deeplabcut(path, opts),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn format_names_round_trip() {
        for f in [
            PoseFormat::Track,
            PoseFormat::OpenPose,
            PoseFormat::Coco,
            PoseFormat::DeepLabCut,
        ] {
            assert_eq!(f.to_string().parse::<PoseFormat>(), Ok(f));
        }
        assert_eq!("csv".parse::<PoseFormat>(), Ok(PoseFormat::Track));
        assert_eq!("deeplabcut".parse::<PoseFormat>(), Ok(PoseFormat::DeepLabCut));
        let e = "mmpose".parse::<PoseFormat>().unwrap_err();
        assert_eq!(
            e.to_string(),
            "unknown format 'mmpose': use track, openpose, coco or dlc"
        );
    }

    fn write(dir: &Path, name: &str, text: &str) -> std::path::PathBuf {
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        p
    }

    fn body25(shift: f64, wrist_conf: f64) -> String {
        let kp: Vec<String> = (0..25)
            .flat_map(|k| {
                let c = if k == 4 {
                    wrist_conf
                } else if k >= 19 {
                    0.0
                } else {
                    0.9
                };
                [
                    format!("{}", 100.0 + k as f64 * 3.0 + shift),
                    format!("{}", 200.0 + k as f64),
                    format!("{c}"),
                ]
            })
            .collect();
        format!(
            r#"{{"version":1.3,"people":[{{"person_id":[-1],"pose_keypoints_2d":[{}],"face_keypoints_2d":[]}}]}}"#,
            kp.join(",")
        )
    }

    /// One BODY_25 person's keypoint list at `(x, y)` (a 3-px-wide figure of 19 points).
    fn person_at(x: f64, y: f64) -> String {
        let kp: Vec<String> = (0..25)
            .flat_map(|k| {
                let c = if k >= 19 { 0.0 } else { 0.9 };
                [
                    format!("{}", x + k as f64 * 3.0),
                    format!("{}", y + k as f64 * 10.0),
                    format!("{c}"),
                ]
            })
            .collect();
        format!(r#"{{"person_id":[-1],"pose_keypoints_2d":[{}]}}"#, kp.join(","))
    }

    #[test]
    fn the_people_of_a_multi_person_folder_are_linked_across_frames() {
        // Two people walking apart, listed in a different order on odd frames; a third person
        // seen on one frame only is not a candidate.
        let d = tempfile::tempdir().unwrap();
        for f in 0..20 {
            let (a, b) = (person_at(100.0 + f as f64, 100.0), person_at(600.0 - f as f64, 120.0));
            let people = match (f % 2, f) {
                (_, 7) => format!("{a},{b},{}", person_at(1500.0, 900.0)),
                (0, _) => format!("{a},{b}"),
                _ => format!("{b},{a}"),
            };
            write(
                d.path(),
                &format!("v_{f:012}_keypoints.json"),
                &format!(r#"{{"version":1.3,"people":[{people}]}}"#),
            );
        }
        let people = load_people(d.path(), None, &PoseOptions::default()).unwrap();
        assert_eq!(people.len(), 2);
        let nose = |t: &Track, f: usize| t.at(f, t.point_index("nose").unwrap());
        let (p, q) = if nose(&people[0].track, 0)[0] < 300.0 {
            (&people[0].track, &people[1].track)
        } else {
            (&people[1].track, &people[0].track)
        };
        for f in 0..20 {
            assert_eq!(nose(p, f), [100.0 + f as f64, 100.0], "frame {f}");
            assert_eq!(nose(q, f), [600.0 - f as f64, 120.0], "frame {f}");
        }
        // Read alone, person 0 is whoever each frame lists first.
        let first = load_openpose(d.path(), &PoseOptions::default()).unwrap().track;
        assert_eq!(nose(&first, 1), [599.0, 120.0]);
        // A single-person file is its one track, as read alone.
        let one = tempfile::tempdir().unwrap();
        for f in 0..4 {
            write(
                one.path(),
                &format!("clip_{f:012}_keypoints.json"),
                &body25(f as f64, 0.8),
            );
        }
        let people = load_people(one.path(), None, &PoseOptions::default()).unwrap();
        assert_eq!(people.len(), 1);
        assert_eq!(
            people[0].track,
            load_openpose(one.path(), &PoseOptions::default()).unwrap().track
        );
    }

    #[test]
    fn openpose_folder() {
        let d = tempfile::tempdir().unwrap();
        for f in 0..4 {
            write(
                d.path(),
                &format!("clip_{f:012}_keypoints.json"),
                &body25(f as f64, if f == 2 { 0.0 } else { 0.8 }),
            );
        }
        let l = load_openpose(d.path(), &PoseOptions::default()).unwrap();
        let t = &l.track;
        assert_eq!(t.frames, vec![0, 1, 2, 3]);
        // The toes are never detected in this sample: dropped.
        assert_eq!(t.points.len(), 19);
        let w = t.point_index("right_wrist").unwrap();
        assert_eq!(t.at(1, w), [113.0, 204.0]);
        // Frame 2's wrist had confidence 0: missing, and kept missing (other points are there).
        assert!(t.at(2, w)[0].is_nan());
        assert!(l.filled.is_empty());
        // Malformed: wrong keypoint count, broken JSON, an empty folder.
        write(
            d.path(),
            "clip_000000000004_keypoints.json",
            r#"{"people":[{"pose_keypoints_2d":[1,2,3]}]}"#,
        );
        let e = load_openpose(d.path(), &PoseOptions::default())
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("clip_000000000004_keypoints.json") && e.contains("expected 75 (BODY_25) or 54 (COCO-18)"),
            "{e}"
        );
        write(
            d.path(),
            "clip_000000000004_keypoints.json",
            r#"{"people":[{"pose_keypoints_2d":[1,2,"#,
        );
        let e = load_openpose(d.path(), &PoseOptions::default())
            .unwrap_err()
            .to_string();
        assert!(e.contains("clip_000000000004_keypoints.json:1: invalid JSON"), "{e}");
        let empty = tempfile::tempdir().unwrap();
        let e = load_openpose(empty.path(), &PoseOptions::default())
            .unwrap_err()
            .to_string();
        assert!(e.contains("no *_keypoints.json"), "{e}");
    }

    #[test]
    fn coco_results_and_dataset() {
        let d = tempfile::tempdir().unwrap();
        let kp = |s: f64| {
            (0..17)
                .flat_map(|k| [100.0 + k as f64 + s, 50.0 + s, 2.0])
                .map(|v| v.to_string())
                .collect::<Vec<_>>()
                .join(",")
        };
        let results = format!(
            r#"[{{"image_id":7,"category_id":1,"keypoints":[{}],"score":0.93}},{{"image_id":3,"category_id":1,"keypoints":[{}],"score":0.9}}]"#,
            kp(1.0),
            kp(0.0)
        );
        let p = write(d.path(), "res.json", &results);
        let t = load_coco(&p, &PoseOptions::default()).unwrap().track;
        assert_eq!(t.frames, vec![3, 7]);
        assert_eq!(t.points[9], "left_wrist");
        assert_eq!(t.at(1, 0), [101.0, 51.0]);
        assert!((t.confidence.as_ref().unwrap()[0] - 0.9).abs() < 1e-12);
        let dataset = format!(
            r#"{{"images":[{{"id":1,"file_name":"a.jpg"}},{{"id":2,"file_name":"b.jpg"}}],"annotations":[{{"image_id":1,"keypoints":[{}]}},{{"image_id":2,"keypoints":[{}]}}]}}"#,
            kp(0.0),
            kp(2.0)
        );
        let p = write(d.path(), "ds.json", &dataset);
        assert_eq!(load_coco(&p, &PoseOptions::default()).unwrap().track.frames, vec![1, 2]);
        let p = write(d.path(), "bad.json", r#"[{"image_id":1,"keypoints":[1,2,3]}]"#);
        let e = load_coco(&p, &PoseOptions::default()).unwrap_err().to_string();
        assert!(e.contains("bad.json") && e.contains("expected 51"), "{e}");
        let p = write(
            d.path(),
            "neg.json",
            &results.replace("\"image_id\":7", "\"image_id\":-7"),
        );
        let e = load_coco(&p, &PoseOptions::default()).unwrap_err().to_string();
        assert!(e.contains("image_id -7 is negative"), "{e}");
        let many = PoseOptions {
            person: 3,
            ..PoseOptions::default()
        };
        let p = write(d.path(), "res3.json", &results);
        let e = load_coco(&p, &many).unwrap_err().to_string();
        assert!(e.contains("person 3 appears in no image: at most 1"), "{e}");
        let p = write(d.path(), "bad2.json", r#"{"foo":1}"#);
        assert!(load_coco(&p, &PoseOptions::default())
            .unwrap_err()
            .to_string()
            .contains("annotations"));
    }

    #[test]
    fn deeplabcut_csv() {
        let d = tempfile::tempdir().unwrap();
        let text = "scorer,DLC_resnet50_demoMar1shuffle1_1000,DLC_resnet50_demoMar1shuffle1_1000,DLC_resnet50_demoMar1shuffle1_1000,DLC_resnet50_demoMar1shuffle1_1000,DLC_resnet50_demoMar1shuffle1_1000,DLC_resnet50_demoMar1shuffle1_1000\n\
bodyparts,snout,snout,snout,tailbase,tailbase,tailbase\n\
coords,x,y,likelihood,x,y,likelihood\n\
0,10.5,20.0,0.99,30.0,40.0,0.98\n\
1,11.5,21.0,0.97,31.0,41.0,0.0\n\
2,12.5,22.0,0.95,32.0,42.0,0.96\n";
        let p = write(d.path(), "dlc.csv", text);
        assert_eq!(PoseFormat::detect(&p), PoseFormat::DeepLabCut);
        let l = load_deeplabcut(&p, &PoseOptions::default()).unwrap();
        assert_eq!(l.track.points, vec!["snout", "tailbase"]);
        assert!(l.track.at(1, 1)[0].is_nan()); // likelihood 0: missing (the snout is there)
        assert!(l.filled.is_empty());
        let bad = text.replace(
            "coords,x,y,likelihood,x,y,likelihood",
            "coords,x,y,x,y,likelihood,likelihood",
        );
        let p = write(d.path(), "bad.csv", &bad);
        let e = load_deeplabcut(&p, &PoseOptions::default()).unwrap_err().to_string();
        assert!(e.starts_with(&format!("{}:3:", p.display())), "{e}");
        let twice = text.replace("tailbase,tailbase,tailbase", "snout,snout,snout");
        let p = write(d.path(), "twice.csv", &twice);
        let e = load_deeplabcut(&p, &PoseOptions::default()).unwrap_err().to_string();
        assert!(e.contains("body part 'snout' is named twice"), "{e}");
        for idx in ["-4", "5.4"] {
            let p = write(d.path(), "idx.csv", &text.replace("\n1,11.5", &format!("\n{idx},11.5")));
            let e = load_deeplabcut(&p, &PoseOptions::default()).unwrap_err().to_string();
            assert!(e.contains(&format!("index '{idx}' is not a frame number")), "{e}");
        }
        let bad = text.replace("1,11.5,21.0,0.97", "1,11.5,oops,0.97");
        let p = write(d.path(), "bad2.csv", &bad);
        let e = load_deeplabcut(&p, &PoseOptions::default()).unwrap_err().to_string();
        assert!(e.contains(":5:") && e.contains("'oops'"), "{e}");
        let multi = "scorer,a,a,a\nindividuals,m1,m1,m1\nbodyparts,s,s,s\ncoords,x,y,likelihood\n0,1,2,1\n";
        let p = write(d.path(), "multi.csv", multi);
        assert!(load_deeplabcut(&p, &PoseOptions::default())
            .unwrap_err()
            .to_string()
            .contains("multi-animal"));
    }
}
