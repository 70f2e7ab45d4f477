//! `viewsync pose` on real footage: the first 10 frames of the Pose2Sim demo's cam02 (a
//! performer and a bystander; `tests/data/pose/cam02_first10.mp4`, stream-copied from
//! `data/real/pose2sim_demo/cam02.mp4`, BSD-3-Clause like the rest of the demo), checked against
//! a stored reference track; videos standing in for tracks; every bad input.
//!
//! The pose runtime (MediaPipe Pose in its own Python environment) is installed by
//! `scripts/test.sh` through `scripts/setup.sh`. The reference is what `viewsync pose` wrote,
//! equal to the demo's bundled keypoints on these frames; regenerate it with
//! `VIEWSYNC_BLESS=1 cargo test -p viewsync --test pose` (and compare it with
//! `data/real/pose2sim_demo/keypoints/cam02.csv` before committing).
use std::path::{Path, PathBuf};
mod common;
use common::{ok, run, s};

fn data() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/pose")
}

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// `(frame, point) → (x, y)` of the visible values of a track CSV.
fn visible(p: &Path) -> std::collections::HashMap<(i64, String), (f64, f64)> {
    std::fs::read_to_string(p)
        .unwrap()
        .lines()
        .skip(1)
        .filter_map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            let (x, y) = (f[2].parse::<f64>().ok()?, f[3].parse::<f64>().ok()?);
            Some(((f[0].parse().unwrap(), f[1].to_string()), (x, y)))
        })
        .collect()
}

/// Keypoints within this distance of the reference (px). The runtime is pinned, but its
/// kernels round differently on another CPU, and the tracker's crop carries that from frame to
/// frame: an AMD EPYC against the reference's machine, median 0.06 px, at most 0.81 px by the
/// tenth frame. A wrong model or crop moves keypoints by many pixels.
const TOLERANCE_PX: f64 = 2.0;
/// ... and their median distance (px).
const MEDIAN_TOLERANCE_PX: f64 = 0.25;

#[test]
fn pose_matches_the_reference_and_follows_the_performer() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("t.csv");
    let clip = data().join("cam02_first10.mp4");
    let r = run(&["pose", s(&clip), "-o", s(&out)]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let reference = data().join("cam02_first10.csv");
    if std::env::var_os("VIEWSYNC_BLESS").is_some() {
        std::fs::copy(&out, &reference).unwrap();
    }
    let (got, want) = (visible(&out), visible(&reference));
    assert_eq!(got.len(), want.len(), "visible keypoints");
    let mut dist = Vec::new();
    for (k, (x, y)) in &want {
        let (gx, gy) = got.get(k).unwrap_or_else(|| panic!("{k:?} missing"));
        let d = (gx - x).hypot(gy - y);
        assert!(
            d <= TOLERANCE_PX,
            "{k:?}: {d:.2} px from the reference; if intended, regenerate with VIEWSYNC_BLESS=1"
        );
        dist.push(d);
    }
    dist.sort_by(f64::total_cmp);
    let median = dist[dist.len() / 2];
    assert!(
        median <= MEDIAN_TOLERANCE_PX,
        "median {median:.2} px from the reference; if intended, regenerate with VIEWSYNC_BLESS=1"
    );
    // 17 COCO names, every frame with the person, the performer (not the bystander behind).
    let text = std::fs::read_to_string(&out).unwrap();
    // With each frame's presentation time (the clip is 60 fps from 0).
    assert!(text.starts_with("frame,point,x,y,confidence,time\n0,nose,"));
    let last = text
        .lines()
        .last()
        .unwrap()
        .rsplit(',')
        .next()
        .unwrap()
        .parse::<f64>()
        .unwrap();
    assert!((last - 9.0 / 60.0).abs() < 1e-4, "{last}");
    assert_eq!(text.lines().count(), 1 + 10 * 17);
    let nose = got[&(0, "nose".to_string())];
    assert!((nose.0 - 539.2).abs() < 5.0 && (nose.1 - 504.9).abs() < 5.0, "{nose:?}");
    // The bundled keypoints of the demo were made with the same graph.
    let bundled = visible(&repo().join("data/real/pose2sim_demo/keypoints/cam02.csv"));
    let mut d: Vec<f64> = want
        .iter()
        .filter_map(|(k, (x, y))| bundled.get(k).map(|(bx, by)| (bx - x).hypot(by - y)))
        .collect();
    d.sort_by(f64::total_cmp);
    assert!(
        d[d.len() / 2] <= 3.0,
        "median {:.2} px from the bundled keypoints",
        d[d.len() / 2]
    );
    let stderr = String::from_utf8_lossy(&r.stderr);
    assert!(stderr.contains("a person on 10 (100.0 %)"), "{stderr}");
    // The container's frame rate is said (the track file does not keep it).
    assert!(stderr.contains("10 frame(s) at 60.000 fps"), "{stderr}");
}

#[test]
fn another_person_can_be_chosen_and_all_landmarks_written() {
    let dir = tempfile::tempdir().unwrap();
    let clip = data().join("cam02_first10.mp4");
    let out = dir.path().join("b.csv");
    let r = run(&[
        "pose",
        s(&clip),
        "-o",
        s(&out),
        "--person",
        "1",
        "--all-landmarks",
        "--every",
        "3",
    ]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let t = visible(&out);
    let text = std::fs::read_to_string(&out).unwrap();
    // Frames 0, 3, 6, 9; 33 landmarks each.
    assert_eq!(text.lines().count(), 1 + 4 * 33);
    assert!(text.contains("\n9,left_foot_index,"));
    // Not the performer: the bystander stands to the right, far from the performer's nose.
    if let Some(n) = t.get(&(0, "nose".to_string())) {
        assert!((n.0 - 539.2).abs() > 100.0, "{n:?}");
    }
    let r = run(&["pose", s(&clip), "-o", s(&out), "--person", "9"]);
    assert_eq!(r.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&r.stderr).contains("--person 9"));
    // Every person followed, each in a file of their own: the performer first (the one who
    // moves most for their size), the same track as `pose` writes by default.
    let all = dir.path().join("all");
    std::fs::create_dir(&all).unwrap();
    let chosen = dir.path().join("chosen.csv");
    let r = run(&["pose", s(&clip), "-o", s(&chosen), "--all-people", s(&all)]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let (p0, p1) = (all.join("cam02_first10_p0.csv"), all.join("cam02_first10_p1.csv"));
    assert!(!all.join("cam02_first10_p2.csv").exists());
    assert_eq!(std::fs::read(&p0).unwrap(), std::fs::read(&chosen).unwrap());
    let performer = visible(&p0);
    let nose = performer[&(0, "nose".to_string())];
    assert!((nose.0 - 539.2).abs() < 5.0, "{nose:?}");
    let bystander = visible(&p1);
    assert!(!bystander.is_empty());
    // Not the performer's keypoints under the bystander's name: on average far from them.
    let apart: Vec<f64> = bystander
        .iter()
        .filter_map(|((f, p), (x, y))| performer.get(&(*f, p.clone())).map(|(px, py)| (x - px).hypot(y - py)))
        .collect();
    assert!(!apart.is_empty());
    let mean = apart.iter().sum::<f64>() / apart.len() as f64;
    assert!(
        mean > 100.0,
        "the bystander's keypoints are {mean:.0} px from the performer's on average"
    );
    assert!(
        apart.iter().all(|&d| d > 5.0),
        "no keypoint of the performer written as the bystander's"
    );
    // A folder that does not exist is refused.
    let r = run(&[
        "pose",
        s(&clip),
        "-o",
        s(&chosen),
        "--all-people",
        s(&dir.path().join("none")),
    ]);
    assert_eq!(r.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&r.stderr).contains("not a folder"));
}

#[test]
fn a_video_stands_in_for_a_track() {
    let dir = tempfile::tempdir().unwrap();
    let clip = data().join("cam02_first10.mp4");
    let track = data().join("cam02_first10.csv");
    let (p1, p2) = (dir.path().join("v.csv"), dir.path().join("t.csv"));
    let keep = dir.path().join("kept");
    std::fs::create_dir(&keep).unwrap();
    ok(&["align", s(&clip), s(&track), "-o", s(&p1), "--keep-tracks", s(&keep)]);
    // The video aligns as the track it gives (kept); that track is the reference's to the
    // other CPU's rounding (above), so it is compared with the kept one, not the reference.
    let kept = keep.join("cam02_first10.csv");
    ok(&["align", s(&kept), s(&track), "-o", s(&p2)]);
    assert_eq!(
        std::fs::read_to_string(&p1).unwrap(),
        std::fs::read_to_string(&p2).unwrap()
    );
    assert_eq!(visible(&kept).len(), visible(&track).len(), "the kept track");
}

#[test]
fn bad_videos_are_refused_and_leave_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let out = d.join("o.csv");
    // Not a video.
    std::fs::write(d.join("fake.mp4"), "not a video\n").unwrap();
    let r = run(&["pose", s(&d.join("fake.mp4")), "-o", s(&out)]);
    assert_eq!(r.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&r.stderr).contains("fake.mp4"));
    assert!(!out.exists());
    // Nobody in it.
    let empty = d.join("empty.mp4");
    let st = std::process::Command::new("ffmpeg")
        .args([
            "-nostdin",
            "-loglevel",
            "error",
            "-f",
            "lavfi",
            "-i",
            "testsrc=size=320x240:rate=30",
        ])
        .args(["-frames:v", "12", "-pix_fmt", "yuv420p"])
        .arg(&empty)
        .status()
        .expect("ffmpeg is installed");
    assert!(st.success());
    let r = run(&["pose", s(&empty), "-o", s(&out)]);
    assert_eq!(r.status.code(), Some(2));
    let e = String::from_utf8_lossy(&r.stderr);
    assert!(e.contains("empty.mp4") && e.contains("nobody found"), "{e}");
    assert!(!out.exists());
    // The output may not be the input, nor a special file.
    let clip = data().join("cam02_first10.mp4");
    let copy = d.join("c.mp4");
    std::fs::copy(&clip, &copy).unwrap();
    let r = run(&["pose", s(&copy), "-o", s(&copy)]);
    assert_eq!(r.status.code(), Some(2));
    assert_eq!(std::fs::read(&copy).unwrap(), std::fs::read(&clip).unwrap());
    let r = run(&["pose", s(&copy), "-o", "/dev/null"]);
    assert_eq!(r.status.code(), Some(2));
    // A missing runtime is named.
    let r = common::bin()
        .args(["pose", s(&copy), "-o", s(&out)])
        .env("VIEWSYNC_POSE_PYTHON", "/nonexistent/python")
        .output()
        .unwrap();
    assert_eq!(r.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&r.stderr).contains("pose runtime"));
    assert!(!out.exists());
}

/// Frames where the person cannot be seen are missing, never invented; a one-frame video is a
/// one-frame track.
#[test]
fn a_person_out_of_view_is_missing_and_one_frame_is_a_track() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let clip = data().join("cam02_first10.mp4");
    // Frames 4..=6 blacked out.
    let dark = d.join("dark.mp4");
    let st = std::process::Command::new("ffmpeg")
        .args(["-nostdin", "-loglevel", "error", "-i"])
        .arg(&clip)
        .args([
            "-vf",
            "drawbox=enable='between(n,4,6)':x=0:y=0:w=iw:h=ih:color=black:t=fill",
        ])
        .args(["-c:v", "libx264", "-crf", "12", "-pix_fmt", "yuv420p"])
        .arg(&dark)
        .status()
        .expect("ffmpeg is installed");
    assert!(st.success());
    let out = d.join("dark.csv");
    let r = run(&["pose", s(&dark), "-o", s(&out)]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let t = visible(&out);
    for f in 4..=6 {
        assert!(!t.contains_key(&(f, "nose".to_string())), "frame {f} was invented");
    }
    for f in [0, 1, 2, 8, 9] {
        assert!(t.contains_key(&(f, "nose".to_string())), "frame {f} lost");
    }
    // One frame.
    let one = d.join("one.mp4");
    let st = std::process::Command::new("ffmpeg")
        .args(["-nostdin", "-loglevel", "error", "-i"])
        .arg(&clip)
        .args(["-frames:v", "1", "-c", "copy"])
        .arg(&one)
        .status()
        .unwrap();
    assert!(st.success());
    let out1 = d.join("one.csv");
    let r = run(&["pose", s(&one), "-o", s(&out1)]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    assert_eq!(std::fs::read_to_string(&out1).unwrap().lines().count(), 1 + 17);
}

/// `viewsync` with the pose cache in `cache` (each test its own folder).
fn run_cached(cache: &Path, args: &[&str]) -> std::process::Output {
    common::bin()
        .env("VIEWSYNC_CACHE_DIR", cache)
        .args(args)
        .output()
        .expect("run viewsync")
}

fn entries(cache: &Path) -> Vec<PathBuf> {
    std::fs::read_dir(cache.join("pose"))
        .map(|d| d.flatten().map(|e| e.path()).collect())
        .unwrap_or_default()
}

#[test]
fn the_automatic_choice_probes_the_others_and_keeps_the_ranking_s_first() {
    // The performer followed on every frame, the bystander on every 5th: the keypoints written
    // are those of following everyone (`--all-people`), to the byte.
    let dir = tempfile::tempdir().unwrap();
    let clip = data().join("cam02_first10.mp4");
    let (a, b, all) = (
        dir.path().join("a.csv"),
        dir.path().join("b.csv"),
        dir.path().join("all"),
    );
    std::fs::create_dir(&all).unwrap();
    let probed = run(&["pose", s(&clip), "--no-cache", "-o", s(&a)]);
    let said = String::from_utf8_lossy(&probed.stderr);
    assert!(probed.status.success(), "{said}");
    assert!(said.contains("1: probed on every 5th frame, motion at most"), "{said}");
    let everyone = run(&["pose", s(&clip), "--no-cache", "--all-people", s(&all), "-o", s(&b)]);
    let said_all = String::from_utf8_lossy(&everyone.stderr);
    assert!(everyone.status.success() && !said_all.contains("probed"), "{said_all}");
    assert_eq!(std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
}

#[test]
fn keypoints_are_computed_once_and_a_changed_cache_or_video_is_recomputed() {
    let dir = tempfile::tempdir().unwrap();
    let cache = dir.path().join("cache");
    let clip = data().join("cam02_first10.mp4");
    let out = |name: &str| dir.path().join(name);
    let err = |o: &std::process::Output| String::from_utf8_lossy(&o.stderr).into_owned();
    // First: computed and kept; second: read back, the same keypoints to the bit.
    let first = run_cached(&cache, &["pose", s(&clip), "-o", s(&out("a.csv"))]);
    assert!(first.status.success(), "{}", err(&first));
    assert!(!err(&first).contains("from the cache"), "{}", err(&first));
    assert_eq!(entries(&cache).len(), 1);
    let t = std::time::Instant::now();
    let second = run_cached(&cache, &["pose", s(&clip), "-o", s(&out("b.csv"))]);
    let hit_seconds = t.elapsed().as_secs_f64();
    assert!(
        err(&second).contains("keypoints read from the cache"),
        "{}",
        err(&second)
    );
    assert!(err(&second).contains("a person on 10 (100.0 %)"), "{}", err(&second));
    assert_eq!(
        std::fs::read(out("a.csv")).unwrap(),
        std::fs::read(out("b.csv")).unwrap()
    );
    assert!(hit_seconds < 2.0, "a cache hit took {hit_seconds:.2} s");
    // --no-cache computes again.
    let fresh = run_cached(&cache, &["pose", s(&clip), "--no-cache", "-o", s(&out("c.csv"))]);
    assert!(
        fresh.status.success() && !err(&fresh).contains("from the cache"),
        "{}",
        err(&fresh)
    );
    // A cache file changed on disk (truncated, then one byte flipped) is recomputed, never used.
    let entry = entries(&cache).remove(0);
    let bytes = std::fs::read(&entry).unwrap();
    for broken in [bytes[..bytes.len() / 2].to_vec(), {
        let mut b = bytes.clone();
        let k = b.len() - 10;
        b[k] ^= 0x01;
        b
    }] {
        std::fs::write(&entry, &broken).unwrap();
        let again = run_cached(&cache, &["pose", s(&clip), "-o", s(&out("d.csv"))]);
        assert!(again.status.success(), "{}", err(&again));
        assert!(err(&again).contains("failed its check"), "{}", err(&again));
        assert_eq!(visible(&out("d.csv")), visible(&out("a.csv")));
        // Written again, whole: the next command reads it.
        let next = run_cached(&cache, &["pose", s(&clip), "-o", s(&out("g.csv"))]);
        assert!(err(&next).contains("from the cache"), "{}", err(&next));
    }
    // The automatic choice probed the bystander: another person of the same video needs
    // everyone followed (a second entry), which then serves every choice, the automatic one
    // with the keypoints it had.
    let other = run_cached(&cache, &["pose", s(&clip), "--person", "1", "-o", s(&out("p1.csv"))]);
    assert!(
        other.status.success() && !err(&other).contains("from the cache"),
        "{}",
        err(&other)
    );
    assert_eq!(entries(&cache).len(), 2);
    let other = run_cached(&cache, &["pose", s(&clip), "--person", "1", "-o", s(&out("p1b.csv"))]);
    assert!(err(&other).contains("from the cache"), "{}", err(&other));
    assert_eq!(
        std::fs::read(out("p1.csv")).unwrap(),
        std::fs::read(out("p1b.csv")).unwrap()
    );
    let auto = run_cached(&cache, &["pose", s(&clip), "-o", s(&out("h.csv"))]);
    assert!(
        err(&auto).contains("from the cache") && !err(&auto).contains("probed"),
        "{}",
        err(&auto)
    );
    assert_eq!(
        std::fs::read(out("a.csv")).unwrap(),
        std::fs::read(out("h.csv")).unwrap()
    );
    // A video changed after it was cached (the same frames remuxed: other bytes) has a new key.
    let copy = out("copy.mp4");
    let ff = std::process::Command::new("ffmpeg")
        .args([
            "-nostdin",
            "-loglevel",
            "error",
            "-i",
            s(&clip),
            "-c",
            "copy",
            "-metadata",
            "title=other",
        ])
        .arg(&copy)
        .status()
        .unwrap();
    assert!(ff.success());
    let changed = run_cached(&cache, &["pose", s(&copy), "-o", s(&out("e.csv"))]);
    assert!(
        changed.status.success() && !err(&changed).contains("from the cache"),
        "{}",
        err(&changed)
    );
    assert_eq!(entries(&cache).len(), 3);
    // A cache folder that cannot be written: said, and the work done all the same.
    let blocked = out("not-a-folder");
    std::fs::write(&blocked, "x").unwrap();
    let r = run_cached(&blocked, &["pose", s(&clip), "-o", s(&out("f.csv"))]);
    assert!(r.status.success(), "{}", err(&r));
    assert!(err(&r).contains("the pose cache cannot be written"), "{}", err(&r));
    assert_eq!(visible(&out("f.csv")), visible(&out("a.csv")));
    // `cache clear` empties it.
    let cleared = run_cached(&cache, &["cache", "clear"]);
    assert!(String::from_utf8_lossy(&cleared.stdout).contains("removed 3 cached keypoint file(s)"));
    assert!(entries(&cache).is_empty());
}

#[test]
fn the_demo_exports_every_camera_on_its_frames() {
    // Two real cameras (synchronous: the truth is offset 0; cam03 is estimated 0.45 frame off
    // cam01, the one a grid from the span's fractional start showed a frame late): posed, synced
    // and exported. Both files have the same frames, and common frame k is each one's frame k.
    let d = tempfile::tempdir().unwrap();
    let cams: Vec<PathBuf> = [1, 3]
        .iter()
        .map(|k| repo().join(format!("data/real/pose2sim_demo/cam0{k}.mp4")))
        .collect();
    let (x, o) = (d.path().join("X"), d.path().join("OUT"));
    let mut args = vec!["sync"];
    args.extend(cams.iter().map(|c| s(c)));
    args.extend(["-o", s(&o), "--no-mosaic", "--export", s(&x)]);
    ok(&args);
    let t: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(x.join("timeline.json")).unwrap()).unwrap();
    let n = t["frames"].as_u64().unwrap() as usize;
    assert!(n >= 95 && (t["fps"].as_f64().unwrap() - 60.0).abs() < 1e-6, "{t}");
    let reference: Vec<i64> = serde_json::from_value(t["cameras"]["cam01"]["shown_frames"].clone()).unwrap();
    for k in [1, 3] {
        let name = format!("cam0{k}");
        let out = std::process::Command::new("ffprobe")
            .args(["-v", "error", "-count_frames", "-select_streams", "v:0"])
            .args(["-show_entries", "stream=nb_read_frames", "-of", "csv=p=0"])
            .arg(x.join(format!("{name}.mp4")))
            .output()
            .unwrap();
        assert_eq!(String::from_utf8_lossy(&out.stdout).trim(), n.to_string(), "{name}");
        let shown: Vec<i64> = serde_json::from_value(t["cameras"][&name]["shown_frames"].clone()).unwrap();
        let same = shown.iter().zip(&reference).filter(|(a, b)| a == b).count();
        assert!(same * 100 >= 95 * n, "{name}: {same} of {n} frames are cam01's");
        assert!(shown.iter().zip(&reference).all(|(a, b)| (a - b).abs() <= 1), "{name}");
    }
}
