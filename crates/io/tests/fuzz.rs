//! Fuzzing every reader on the stable toolchain: arbitrary bytes, and valid files with bytes
//! inserted, deleted and replaced. A reader must return a value or a one-line error, never
//! panic.
//!
//! The test suite runs [`DEFAULT_CASES`] cases per reader. A longer run sets the count, or the
//! time per reader in seconds (one test per reader, so the harness runs them side by side):
//! `VIEWSYNC_FUZZ_SECONDS=600 cargo test --release -p viewsync-io --test fuzz -- --nocapture`
//! (docs/eval.md, "Fuzzing the readers").
use proptest::prelude::*;
use proptest::test_runner::{Config, RngAlgorithm, TestRng, TestRunner};
use std::path::Path;
use viewsync_io::pose::{load_coco, load_deeplabcut, load_openpose, PoseOptions};
use viewsync_io::track::TrackOptions;

/// Cases per reader in the test suite (a few seconds in all).
const DEFAULT_CASES: u32 = 300;

fn cases() -> u32 {
    std::env::var("VIEWSYNC_FUZZ_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(DEFAULT_CASES)
}

/// Valid inputs of each reader, the seeds the mutations start from.
const TRACK_LONG: &str =
    "frame,point,x,y,confidence\n0,a,1.5,2,0.9\n0,b,3,4,1\n1,a,2,3,0.8\n1,b,,,0\n2,a,3,4,1\n2,b,5,6,1\n";
const TRACK_SHORT: &str = "frame,x,y\n0,1,2\n1,2,3\n2,3,5\n";
const ANCHORS: &str = "xa,ya,xb,yb\n10,20,30,40\n50,60,70,80\n90,10,20,30\n";
const ALIGNMENT: &str = "frame_a,frame_b,cost\n0,0,0.1\n1,1,0.2\n1,2,0.3\n2,3,0\n";
const TRUTH: &str = "frame_a,frame_b_true\n0,0.0\n1,1.25\n2,2.5\n";
const MOTION: &str = "frame,point,X,Y,Z\n0,head,0,0,1.7\n0,root,0,0,1\n1,head,0.1,0,1.7\n1,root,0.1,0,1\n";
const DLC: &str = "scorer,s,s,s,s,s,s\nbodyparts,snout,snout,snout,tail,tail,tail\ncoords,x,y,likelihood,x,y,likelihood\n0,1,2,0.9,3,4,0.8\n1,2,3,0.9,4,5,0.7\n";

fn coco() -> String {
    let kp: Vec<String> = (0..51).map(|k| format!("{}", 10 + k)).collect();
    format!(
        r#"[{{"image_id":0,"category_id":1,"keypoints":[{k}],"score":0.9}},{{"image_id":1,"category_id":1,"keypoints":[{k}],"score":0.8}}]"#,
        k = kp.join(",")
    )
}

fn openpose() -> String {
    let kp: Vec<String> = (0..75).map(|k| format!("{}", 10 + k % 7)).collect();
    format!(
        r#"{{"version":1.3,"people":[{{"person_id":[-1],"pose_keypoints_2d":[{}]}}]}}"#,
        kp.join(",")
    )
}

/// Bytes: arbitrary, or `seed` with up to 8 edits (insert, delete, replace) at random places.
fn inputs(seed: String) -> impl Strategy<Value = Vec<u8>> {
    let edits = proptest::collection::vec((0u8..3, any::<prop::sample::Index>(), any::<u8>()), 0..8);
    let mutated = edits.prop_map(move |edits| {
        let mut b = seed.clone().into_bytes();
        for (kind, at, byte) in edits {
            let k = at.index(b.len() + 1);
            match kind {
                0 => b.insert(k, byte),
                1 if k < b.len() => {
                    b.remove(k);
                }
                _ if k < b.len() => b[k] = byte,
                _ => b.push(byte),
            }
        }
        b
    });
    prop_oneof![proptest::collection::vec(any::<u8>(), 0..600), mutated]
}

/// With `VIEWSYNC_FUZZ_SECONDS`, how long each reader is fuzzed.
fn seconds() -> Option<f64> {
    std::env::var("VIEWSYNC_FUZZ_SECONDS").ok().and_then(|v| v.parse().ok())
}

/// Cases per batch of a timed run (the clock is read between batches).
const TIMED_BATCH: u32 = 5_000;

/// Runs `read` on every generated input: `Ok`, or an error of one non-empty line. A timed run
/// repeats batches (the runner's random stream goes on) until its time is spent, and prints
/// how many cases it ran.
fn fuzz(name: &str, seed: String, read: impl Fn(&[u8]) -> Result<(), String>) {
    let budget = seconds();
    let config = Config {
        cases: if budget.is_some() { TIMED_BATCH } else { cases() },
        failure_persistence: None,
        ..Config::default()
    };
    let strategy = inputs(seed);
    let start = std::time::Instant::now();
    let mut ran: u64 = 0;
    for batch in 0u64.. {
        // A runner runs its count of cases once: a fresh one per batch, on its own stream.
        let mut runner = if budget.is_some() {
            let mut key = [0u8; 32];
            key[..8].copy_from_slice(&batch.to_le_bytes());
            key[8..16].copy_from_slice(&(start.elapsed().as_nanos() as u64).to_le_bytes());
            TestRunner::new_with_rng(config.clone(), TestRng::from_seed(RngAlgorithm::ChaCha, &key))
        } else {
            TestRunner::new(config.clone())
        };
        let result = runner.run(&strategy, |bytes| {
            if let Err(e) = read(&bytes) {
                prop_assert!(!e.is_empty() && !e.contains('\n'), "{name}: error not one line: {e:?}");
            }
            Ok(())
        });
        if let Err(e) = result {
            panic!("{name}: {e} (after {ran} cases)");
        }
        ran += u64::from(config.cases);
        match budget {
            Some(b) if start.elapsed().as_secs_f64() < b => continue,
            Some(_) => {
                eprintln!(
                    "fuzz {name}: {ran} cases in {:.0} s, 0 failures",
                    start.elapsed().as_secs_f64()
                );
                return;
            }
            None => return,
        }
    }
}

fn in_file(dir: &Path, name: &str, bytes: &[u8]) -> std::path::PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, bytes).unwrap();
    p
}

#[test]
fn the_long_track_reader_never_panics() {
    fuzz("track (long)", TRACK_LONG.into(), |b| {
        viewsync_io::track::parse_track(b, "t.csv", &TrackOptions::default())
            .map(|_| ())
            .map_err(|e| e.to_string())
    });
}

#[test]
fn the_short_track_reader_never_panics() {
    fuzz("track (short)", TRACK_SHORT.into(), |b| {
        viewsync_io::track::parse_track(b, "t.csv", &TrackOptions::default())
            .map(|_| ())
            .map_err(|e| e.to_string())
    });
}

#[test]
fn the_anchors_reader_never_panics() {
    fuzz("anchors", ANCHORS.into(), |b| {
        viewsync_io::anchors::parse_anchors(b, "a.csv")
            .map(|_| ())
            .map_err(|e| e.to_string())
    });
}

#[test]
fn the_alignment_reader_never_panics() {
    fuzz("alignment", ALIGNMENT.into(), |b| {
        viewsync_io::path::parse_alignment(b, "p.csv")
            .map(|_| ())
            .map_err(|e| e.to_string())
    });
}

#[test]
fn the_ground_truth_reader_never_panics() {
    fuzz("ground truth", TRUTH.into(), |b| {
        viewsync_io::path::parse_ground_truth(b, "gt.csv")
            .map(|_| ())
            .map_err(|e| e.to_string())
    });
}

#[test]
fn the_motion_reader_never_panics() {
    fuzz("motion", MOTION.into(), |b| {
        viewsync_io::motion::parse_motion(b, "m.csv")
            .map(|_| ())
            .map_err(|e| e.to_string())
    });
}

#[test]
fn the_mapping_reader_never_panics() {
    let dir = tempfile::tempdir().unwrap();
    fuzz("mapping", TRUTH.replace("frame_b_true", "frame_b"), |b| {
        viewsync_io::path::load_mapping(&in_file(dir.path(), "m.csv", b))
            .map(|_| ())
            .map_err(|e| e.to_string())
    });
}

#[test]
fn the_deeplabcut_reader_never_panics() {
    let dir = tempfile::tempdir().unwrap();
    fuzz("DeepLabCut", DLC.into(), |b| {
        load_deeplabcut(&in_file(dir.path(), "dlc.csv", b), &PoseOptions::default())
            .map(|_| ())
            .map_err(|e| e.to_string())
    });
}

#[test]
fn the_coco_reader_never_panics() {
    let dir = tempfile::tempdir().unwrap();
    fuzz("COCO", coco(), |b| {
        load_coco(&in_file(dir.path(), "c.json", b), &PoseOptions::default())
            .map(|_| ())
            .map_err(|e| e.to_string())
    });
}

#[test]
fn the_openpose_reader_never_panics() {
    let dir = tempfile::tempdir().unwrap();
    let op = dir.path().join("openpose");
    std::fs::create_dir_all(&op).unwrap();
    fuzz("OpenPose", openpose(), |b| {
        in_file(&op, "f_000000000000_keypoints.json", b);
        in_file(&op, "f_000000000001_keypoints.json", openpose().as_bytes());
        load_openpose(&op, &PoseOptions::default())
            .map(|_| ())
            .map_err(|e| e.to_string())
    });
}
