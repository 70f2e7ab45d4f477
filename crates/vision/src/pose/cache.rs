//! Keypoints computed once: everyone [`super::estimate_all`] finds in a video, kept in the
//! user's cache folder and read back by the next command on the same video with the same pose
//! options.
//!
//! - **Where**: `$VIEWSYNC_CACHE_DIR`, else `$XDG_CACHE_HOME/viewsync`, else
//!   `~/.cache/viewsync`; files under `pose/`.
//! - **Key**: the SHA-256 of the video's bytes, every option that changes the keypoints (`every`,
//!   `all_landmarks`, `min_visibility`), the pose runtime (its Python, the helper program's own
//!   hash) and this format's version. A video changed after it was cached has another key; the
//!   person asked for is not in the key (the ranking of everyone is cached, the choice made
//!   after), so `pose` and `sync` of one video share one entry.
//! - **Trust**: a file holds its key and the SHA-256 of its payload on its first line; a file
//!   truncated, edited or written by something else fails the check and is recomputed (and
//!   rewritten), never used.
//! - **Writes** are atomic (a temporary file in the folder, renamed): concurrent commands each
//!   write a whole file, and a reader never sees half of one. A folder that cannot be written
//!   is said ([`CacheStatus::NotStored`]); the keypoints are computed all the same.
//!
//! Floats are stored as their bits: a keypoint read back is the keypoint computed.
use super::{PersonSummary, PoseOutput, PoseParams, PoseStages, HELPER};
use crate::VisionError;
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use std::io::Read;
use std::path::{Path, PathBuf};
use viewsync_types::Track;

/// The cache file format's version (part of the key).
const FORMAT: u32 = 3;
/// The first word of every cache file.
const MAGIC: &str = "viewsync-pose-cache";
/// The environment variable naming the cache folder (tests and scripts use their own).
pub const CACHE_ENV: &str = "VIEWSYNC_CACHE_DIR";

/// Whether and where the keypoints are cached.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub enum CacheUse {
    /// The user's cache folder ([`cache_dir`]).
    #[default]
    Default,
    /// No cache: computed every time (`--no-cache`).
    Off,
    /// This folder.
    Dir(PathBuf),
}

/// What the cache did for one video.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
#[non_exhaustive]
pub enum CacheStatus {
    /// Not used (`--no-cache`).
    #[default]
    Off,
    /// Read from the cache: nothing was computed.
    Hit,
    /// Computed and kept for the next command.
    Stored,
    /// Computed, but not kept: why (a folder that cannot be written).
    NotStored(String),
    /// A cache file was there but failed its check (truncated, changed, foreign): recomputed.
    Replaced(String),
}

/// The cache folder: `$VIEWSYNC_CACHE_DIR`, `$XDG_CACHE_HOME/viewsync` or `~/.cache/viewsync`
/// (`None` without a home).
pub fn cache_dir() -> Option<PathBuf> {
    let env = |k: &str| std::env::var_os(k).filter(|v| !v.is_empty()).map(PathBuf::from);
    env(CACHE_ENV)
        .or_else(|| env("XDG_CACHE_HOME").map(|d| d.join("viewsync")))
        .or_else(|| env("HOME").map(|h| h.join(".cache").join("viewsync")))
}

/// The folder of the pose entries, for a cache use (`None`: no cache).
pub fn pose_dir(using: &CacheUse) -> Option<PathBuf> {
    match using {
        CacheUse::Off => None,
        CacheUse::Default => cache_dir().map(|d| d.join("pose")),
        CacheUse::Dir(d) => Some(d.join("pose")),
    }
}

/// Removes every pose entry of the cache folder: `(files, bytes)` removed. Other files are left.
pub fn clear(using: &CacheUse) -> Result<(usize, u64), VisionError> {
    let Some(dir) = pose_dir(using) else {
        return Ok((0, 0));
    };
    let entries = match std::fs::read_dir(&dir) {
        Ok(e) => e,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok((0, 0)),
        Err(e) => return Err(viewsync_io::IoError::io(&dir, e).into()),
    };
    let (mut n, mut bytes) = (0, 0);
    for e in entries.flatten() {
        let p = e.path();
        let ours = p.extension().is_some_and(|x| x == "vspose");
        if ours {
            let len = e.metadata().map_or(0, |m| m.len());
            std::fs::remove_file(&p).map_err(|err| viewsync_io::IoError::io(&p, err))?;
            n += 1;
            bytes += len;
        }
    }
    Ok((n, bytes))
}

fn hex(d: &[u8]) -> String {
    d.iter().map(|b| format!("{b:02x}")).collect()
}

/// The SHA-256 of a file's bytes.
fn file_hash(path: &Path) -> Result<String, VisionError> {
    let mut f = std::fs::File::open(path).map_err(|e| viewsync_io::IoError::io(path, e))?;
    let mut h = Sha256::new();
    let mut buf = vec![0u8; 1 << 20];
    loop {
        let k = f.read(&mut buf).map_err(|e| viewsync_io::IoError::io(path, e))?;
        if k == 0 {
            break;
        }
        h.update(&buf[..k]);
    }
    Ok(hex(&h.finalize()))
}

/// The entry's key: the video's bytes and everything that changes its keypoints.
pub fn key(video: &Path, params: &PoseParams, python: &Path) -> Result<String, VisionError> {
    let mut h = Sha256::new();
    h.update(format!(
        "{MAGIC} {FORMAT} {}\nvideo {}\nevery {}\nall_landmarks {}\nmin_visibility {:016x}\npython {}\nhelper {}\n",
        env!("CARGO_PKG_VERSION"),
        file_hash(video)?,
        params.every,
        params.all_landmarks,
        params.min_visibility.to_bits(),
        python.display(),
        hex(&Sha256::digest(HELPER.as_bytes())),
    ));
    Ok(hex(&h.finalize()))
}

/// The key of an entry that holds the first of the ranking alone, the others probed (an entry
/// of `key`'s video and options that serves only the automatic choice).
pub fn key_chosen(key: &str) -> String {
    hex(&Sha256::digest(format!("{key}\nfollowed the first alone\n").as_bytes()))
}

#[derive(Serialize, Deserialize)]
struct Entry {
    outputs: Vec<Output>,
}

#[derive(Serialize, Deserialize)]
struct Output {
    frames: Vec<i64>,
    points: Vec<String>,
    coords: Vec<u64>,
    confidence: Option<Vec<u64>>,
    track_fps: Option<u64>,
    people: Vec<Summary>,
    chosen: usize,
    n_frames: usize,
    frames_with_person: usize,
    fps: u64,
    size: (u32, u32),
    whole_frame: bool,
    discover_seconds: u64,
    track_seconds: u64,
    stages: [u64; 5],
}

#[derive(Serialize, Deserialize)]
struct Summary {
    motion: u64,
    frames_with_person: usize,
    present: usize,
    active: usize,
    keyframes: usize,
    first_box: [u64; 4],
    /// (Entries written before probes: followed on every frame.)
    #[serde(default = "every_frame")]
    probed: usize,
}

fn every_frame() -> usize {
    1
}

fn bits(v: &[f64]) -> Vec<u64> {
    v.iter().map(|x| x.to_bits()).collect()
}

fn floats(v: &[u64]) -> Vec<f64> {
    v.iter().map(|&b| f64::from_bits(b)).collect()
}

fn to_entry(outs: &[PoseOutput]) -> Entry {
    Entry {
        outputs: outs
            .iter()
            .map(|o| Output {
                frames: o.track.frames.clone(),
                points: o.track.points.clone(),
                coords: o
                    .track
                    .coords
                    .iter()
                    .flat_map(|c| [c[0].to_bits(), c[1].to_bits()])
                    .collect(),
                confidence: o.track.confidence.as_deref().map(bits),
                track_fps: o.track.fps.map(f64::to_bits),
                people: o
                    .people
                    .iter()
                    .map(|p| Summary {
                        motion: p.motion.to_bits(),
                        frames_with_person: p.frames_with_person,
                        present: p.present,
                        active: p.active,
                        keyframes: p.keyframes,
                        first_box: p.first_box.map(f64::to_bits),
                        probed: p.probed,
                    })
                    .collect(),
                chosen: o.chosen,
                n_frames: o.frames,
                frames_with_person: o.frames_with_person,
                fps: o.fps.to_bits(),
                size: o.size,
                whole_frame: o.whole_frame,
                discover_seconds: o.discover_seconds.to_bits(),
                track_seconds: o.track_seconds.to_bits(),
                stages: o.stages.to_array().map(f64::to_bits),
            })
            .collect(),
    }
}

fn from_entry(e: Entry) -> Result<Vec<PoseOutput>, String> {
    e.outputs
        .into_iter()
        .map(|o| {
            let coords: Vec<[f64; 2]> = floats(&o.coords).chunks_exact(2).map(|c| [c[0], c[1]]).collect();
            let mut track = Track::new(o.frames, o.points, coords, o.confidence.as_deref().map(floats))
                .map_err(|e| e.to_string())?;
            if let Some(f) = o.track_fps {
                track = track.with_fps(f64::from_bits(f)).map_err(|e| e.to_string())?;
            }
            Ok(PoseOutput {
                track,
                people: o
                    .people
                    .into_iter()
                    .map(|p| PersonSummary {
                        motion: f64::from_bits(p.motion),
                        frames_with_person: p.frames_with_person,
                        present: p.present,
                        active: p.active,
                        keyframes: p.keyframes,
                        first_box: p.first_box.map(f64::from_bits),
                        probed: p.probed,
                    })
                    .collect(),
                chosen: o.chosen,
                frames: o.n_frames,
                frames_with_person: o.frames_with_person,
                fps: f64::from_bits(o.fps),
                size: o.size,
                whole_frame: o.whole_frame,
                discover_seconds: f64::from_bits(o.discover_seconds),
                track_seconds: f64::from_bits(o.track_seconds),
                stages: PoseStages::from_array(o.stages.map(f64::from_bits)),
                cache: CacheStatus::Hit,
            })
        })
        .collect()
}

/// The entry's file.
fn entry_path(dir: &Path, key: &str) -> PathBuf {
    dir.join(format!("{key}.vspose"))
}

/// Reads the entry for `key`: `Ok(None)` when there is none, `Err(why)` when a file is there
/// but fails its check.
pub(super) fn read(dir: &Path, key: &str) -> Result<Option<Vec<PoseOutput>>, String> {
    let path = entry_path(dir, key);
    let text = match std::fs::read(&path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) => return Err(format!("{}: {e}", path.display())),
    };
    let bad = |why: &str| format!("{}: {why}", path.display());
    let nl = text.iter().position(|&b| b == b'\n').ok_or_else(|| bad("no header"))?;
    let header = std::str::from_utf8(&text[..nl]).map_err(|_| bad("not a cache file"))?;
    let payload = &text[nl + 1..];
    let words: Vec<&str> = header.split(' ').collect();
    if words.len() != 4 || words[0] != MAGIC || words[1] != FORMAT.to_string() {
        return Err(bad("not a cache file of this version"));
    }
    if words[2] != key {
        return Err(bad("another video's or options' entry"));
    }
    if words[3] != hex(&Sha256::digest(payload)) {
        return Err(bad("changed or truncated (its checksum fails)"));
    }
    let entry: Entry = serde_json::from_slice(payload).map_err(|e| bad(&e.to_string()))?;
    from_entry(entry).map(Some).map_err(|e| bad(&e))
}

/// Writes the entry for `key` atomically; `Err(why)` when the folder cannot be written.
pub(super) fn write(dir: &Path, key: &str, outs: &[PoseOutput]) -> Result<(), String> {
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let payload = serde_json::to_vec(&to_entry(outs)).map_err(|e| e.to_string())?;
    let mut bytes = format!("{MAGIC} {FORMAT} {key} {}\n", hex(&Sha256::digest(&payload))).into_bytes();
    bytes.extend_from_slice(&payload);
    viewsync_io::atomic::write_bytes(&entry_path(dir, key), &bytes).map_err(|e| e.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn output() -> PoseOutput {
        let coords = vec![
            [1.5, f64::NAN],
            [0.1 + 0.2, -3.0],
            [7.0, 8.25],
            [f64::MIN_POSITIVE, 1e300],
        ];
        let track = Track::new(
            vec![0, 2],
            vec!["nose".into(), "neck".into()],
            coords,
            Some(vec![0.9, 0.0, 0.5, 1.0]),
        )
        .unwrap()
        .with_fps(59.94)
        .unwrap();
        PoseOutput {
            track,
            people: vec![PersonSummary {
                motion: 0.123_456_789,
                frames_with_person: 2,
                present: 3,
                active: 2,
                keyframes: 3,
                first_box: [1.0, 2.0, 3.0, f64::NAN],
                probed: 1,
            }],
            chosen: 0,
            frames: 3,
            frames_with_person: 2,
            fps: 59.94,
            size: (1080, 1920),
            whole_frame: true,
            discover_seconds: 0.5,
            track_seconds: 1.25,
            stages: PoseStages {
                model: 0.75,
                ..PoseStages::default()
            },
            cache: CacheStatus::Off,
        }
    }

    fn same(a: &PoseOutput, b: &PoseOutput) -> bool {
        let bits = |v: &[[f64; 2]]| {
            v.iter()
                .flat_map(|c| [c[0].to_bits(), c[1].to_bits()])
                .collect::<Vec<_>>()
        };
        a.track.frames == b.track.frames
            && bits(&a.track.coords) == bits(&b.track.coords)
            && a.track.confidence == b.track.confidence
            && a.track.fps == b.track.fps
            && a.people[0].motion == b.people[0].motion
            && a.people[0].first_box[..3] == b.people[0].first_box[..3]
            && (a.frames, a.size, a.whole_frame, a.track_seconds) == (b.frames, b.size, b.whole_frame, b.track_seconds)
    }

    #[test]
    fn an_entry_reads_back_to_the_bit_and_a_changed_one_is_refused() {
        let dir = tempfile::tempdir().unwrap();
        let outs = vec![output()];
        assert_eq!(read(dir.path(), "k1").unwrap().map(|v| v.len()), None);
        write(dir.path(), "k1", &outs).unwrap();
        let back = read(dir.path(), "k1").unwrap().unwrap();
        assert!(same(&back[0], &outs[0]));
        assert_eq!(back[0].cache, CacheStatus::Hit);
        // Another key's file under this name, a truncation, a flipped byte: refused.
        let path = entry_path(dir.path(), "k1");
        let bytes = std::fs::read(&path).unwrap();
        std::fs::copy(&path, entry_path(dir.path(), "k2")).unwrap();
        assert!(read(dir.path(), "k2").unwrap_err().contains("another video's"));
        std::fs::write(&path, &bytes[..bytes.len() - 7]).unwrap();
        assert!(read(dir.path(), "k1").unwrap_err().contains("checksum"));
        let mut flipped = bytes.clone();
        let k = flipped.len() / 2;
        flipped[k] ^= 0x20;
        std::fs::write(&path, &flipped).unwrap();
        assert!(read(dir.path(), "k1").is_err());
        std::fs::write(&path, b"something else entirely").unwrap();
        assert!(read(dir.path(), "k1").is_err());
        // `clear` removes the entries and nothing else.
        std::fs::write(dir.path().join("notes.txt"), "mine").unwrap();
        let using = CacheUse::Dir(dir.path().to_path_buf());
        let pose = pose_dir(&using).unwrap();
        std::fs::create_dir_all(&pose).unwrap();
        write(&pose, "k3", &outs).unwrap();
        assert_eq!(clear(&using).unwrap().0, 1);
        assert!(dir.path().join("notes.txt").exists());
    }

    #[test]
    fn an_unwritable_folder_is_said() {
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("file");
        std::fs::write(&file, "x").unwrap();
        assert!(write(&file.join("pose"), "k", &[output()]).is_err());
    }

    #[test]
    fn the_key_follows_the_bytes_and_the_options() {
        let dir = tempfile::tempdir().unwrap();
        let v = dir.path().join("v.mp4");
        std::fs::write(&v, b"frames").unwrap();
        let p = PoseParams::default();
        let python = Path::new("/usr/bin/python3");
        let k = key(&v, &p, python).unwrap();
        assert_eq!(k, key(&v, &p, python).unwrap());
        // The person asked for is chosen after the cache: the same key.
        let other = PoseParams {
            person: super::super::PersonChoice::Rank(1),
            ..p.clone()
        };
        assert_eq!(k, key(&v, &other, python).unwrap());
        let every2 = PoseParams { every: 2, ..p.clone() };
        assert_ne!(k, key(&v, &every2, python).unwrap());
        assert_ne!(k, key(&v, &p, Path::new("/other/python")).unwrap());
        std::fs::write(&v, b"frameS").unwrap();
        assert_ne!(k, key(&v, &p, python).unwrap());
    }
}
