//! Video in and out: synth --video → track → align → score → render, end to end through ffmpeg,
//! the mosaic layout against golden images (frame folders, no ffmpeg), and every bad input.
//!
//! ffmpeg is installed by `scripts/test.sh` (Debian package `ffmpeg`). Golden images live in
//! `tests/golden/`; regenerate them with `VIEWSYNC_BLESS=1 cargo test -p viewsync --test video`
//! and look at them before committing.
use image::{Rgb, RgbImage};
use std::path::{Path, PathBuf};
mod common;
use common::{bin, ok, run, s};
use std::process::Command;

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn read_track(p: &Path) -> Vec<(i64, String, f64, f64)> {
    let text = std::fs::read_to_string(p).unwrap();
    text.lines()
        .skip(1)
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            let num = |s: &str| s.parse::<f64>().unwrap_or(f64::NAN);
            (f[0].parse().unwrap(), f[1].to_string(), num(f[2]), num(f[3]))
        })
        .collect()
}

fn ffprobe(p: &Path) -> (u32, u32, usize) {
    let out = Command::new("ffprobe")
        .args([
            "-v",
            "error",
            "-select_streams",
            "v:0",
            "-count_frames",
            "-show_entries",
        ])
        .args(["stream=width,height,nb_read_frames", "-of", "csv=p=0"])
        .arg(p)
        .output()
        .expect("ffprobe is installed (scripts/test.sh installs ffmpeg)");
    let text = String::from_utf8_lossy(&out.stdout);
    let v: Vec<&str> = text.trim().split(',').collect();
    (v[0].parse().unwrap(), v[1].parse().unwrap(), v[2].parse().unwrap())
}

/// The acceptance case, run by the test suite: 227 frames of a mocap clip, five markers,
/// 640×480, H.264. Tracker error and alignment accuracy are checked against the truth; the
/// rendered mosaic and strip are checked with ffprobe and by size.
#[test]
fn video_pipeline_end_to_end() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let motion = repo().join("data/motions/getup_faceup.csv");
    let out = ok(&["synth", "--motion", s(&motion), "--seed", "2", "--video", "-o", s(d)]);
    let (w, h, n_a) = ffprobe(&d.join("A.mp4"));
    assert_eq!((w, h), (640, 480));
    assert!(n_a >= 150, "{n_a} frames");
    // Start frames and points: synth's hints (a frame where every marker is clear).
    let mut tracked = Vec::new();
    for view in ["A", "B"] {
        let hint = out
            .lines()
            .find_map(|l| l.strip_prefix(&format!("track {view} with: ")))
            .expect("synth prints the track arguments");
        let hint: Vec<&str> = hint.split_whitespace().collect();
        assert_eq!(hint.iter().filter(|a| **a == "--point").count(), 5);
        let video = d.join(format!("{view}.mp4"));
        let t = d.join(format!("t{view}.csv"));
        let mut args = vec!["track", s(&video)];
        args.extend(hint.iter().copied());
        args.extend(["-o", s(&t)]);
        ok(&args);
        tracked.push(t);
    }
    let (ta, tb) = (tracked[0].clone(), tracked[1].clone());
    // Tracker error against the true projected positions.
    let mut errs = Vec::new();
    for (truth, tracked) in [(d.join("A.csv"), &ta), (d.join("B.csv"), &tb)] {
        let t = read_track(&truth);
        let e = read_track(tracked);
        assert_eq!(t.len(), e.len(), "one row per frame and point");
        for (a, b) in t.iter().zip(&e) {
            assert_eq!((a.0, &a.1), (b.0, &b.1));
            if b.2.is_finite() {
                errs.push((a.2 - b.2).hypot(a.3 - b.3));
            }
        }
        assert!(e.iter().filter(|r| r.2.is_finite()).count() as f64 >= 0.95 * e.len() as f64);
    }
    errs.sort_by(f64::total_cmp);
    let median = errs[errs.len() / 2];
    assert!(median <= 1.5, "tracker median error {median} px");
    // Align the tracked points and score against the true warp.
    let path = d.join("path.csv");
    ok(&[
        "align",
        s(&ta),
        s(&tb),
        "--anchors",
        s(&d.join("anchors.csv")),
        "-o",
        s(&path),
    ]);
    let score: serde_json::Value = serde_json::from_str(&ok(&["score", s(&path), s(&d.join("gt.csv"))])).unwrap();
    let within = score["within_1"].as_f64().unwrap();
    assert!(within >= 90.0, "aligned within 1 frame: {within} %");
    // Render the synchronized pair and a strip.
    let synced = d.join("synced.mp4");
    let strip = d.join("strip.png");
    let video_arg = format!("{}:{}:{}", s(&d.join("B.mp4")), s(&path), s(&tb));
    ok(&[
        "render",
        "--reference",
        s(&d.join("A.mp4")),
        "--reference-track",
        s(&ta),
        "--video",
        &video_arg,
        "--keyframes",
        "5",
        "--strip",
        s(&strip),
        "-o",
        s(&synced),
    ]);
    assert_eq!(ffprobe(&synced), (1280, 480, n_a));
    let st = image::open(&strip).unwrap();
    assert_eq!((st.width(), st.height()), (5 * 240, 2 * 180));
    // sync hands over to render when given the videos.
    let anchors_dir = d.join("anchors");
    std::fs::create_dir_all(&anchors_dir).unwrap();
    std::fs::copy(d.join("anchors.csv"), anchors_dir.join("tA__tB.csv")).unwrap();
    let sync_out = d.join("sync");
    let videos = format!("{},{}", s(&d.join("A.mp4")), s(&d.join("B.mp4")));
    ok(&[
        "sync",
        s(&ta),
        s(&tb),
        "--anchors-dir",
        s(&anchors_dir),
        "--videos",
        &videos,
        "-o",
        s(&sync_out),
    ]);
    assert_eq!(ffprobe(&sync_out.join("synced.mp4")), (1280, 480, n_a));
    assert!(sync_out.join("strip.png").exists() && sync_out.join("from_reference/tB.csv").exists());
}

/// Writes a folder of `n` small frames: a colour ramp per video, the frame number as a bar.
fn frames(dir: &Path, n: usize, hue: [u8; 3]) {
    std::fs::create_dir_all(dir).unwrap();
    for k in 0..n {
        let img = RgbImage::from_fn(96, 72, |x, y| {
            if y > 60 && (x as usize) < 4 + 8 * k {
                Rgb([255, 255, 255])
            } else {
                Rgb([(hue[0] as u32 * x / 96) as u8, (hue[1] as u32 * y / 72) as u8, hue[2]])
            }
        });
        img.save(dir.join(format!("f{k}.png"))).unwrap();
    }
}

fn golden_image(name: &str, actual: &Path) {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/golden")
        .join(name);
    if std::env::var_os("VIEWSYNC_BLESS").is_some() {
        std::fs::copy(actual, &path).unwrap();
        return;
    }
    let want = image::open(&path)
        .unwrap_or_else(|_| panic!("missing golden {}; run with VIEWSYNC_BLESS=1", path.display()))
        .into_rgb8();
    let got = image::open(actual).unwrap().into_rgb8();
    assert_eq!(got.dimensions(), want.dimensions(), "golden {name}: size differs");
    // Text rasterisation may differ by a shade between font-library versions; the layout may not.
    let diff: f64 = got
        .as_raw()
        .iter()
        .zip(want.as_raw())
        .map(|(a, b)| (*a as f64 - *b as f64).abs())
        .sum::<f64>()
        / got.as_raw().len() as f64;
    assert!(
        diff < 1.0,
        "golden {name}: mean difference {diff:.2} levels; if intended, regenerate with VIEWSYNC_BLESS=1"
    );
}

#[test]
fn mosaic_layout_matches_the_golden_images() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    frames(&d.join("ref"), 6, [255, 0, 80]);
    frames(&d.join("a"), 9, [0, 255, 80]);
    frames(&d.join("b"), 4, [80, 80, 255]);
    std::fs::write(
        d.join("pa.csv"),
        "frame_a,frame_b,cost\n0,0,0\n1,1,0\n1,2,0\n2,3,0\n2,4,0\n3,5,0\n4,6,0\n4,7,0\n5,8,0\n",
    )
    .unwrap();
    std::fs::write(
        d.join("pb.csv"),
        "frame_a,frame_b\n0,0\n1,0.6\n2,1.2\n3,1.8\n4,2.4\n5,3\n",
    )
    .unwrap();
    std::fs::write(d.join("ta.csv"), "frame,point,x,y\n2,p,40,30\n2,q,60,20\n").unwrap();
    let va = format!("{}:{}:{}", s(&d.join("a")), s(&d.join("pa.csv")), s(&d.join("ta.csv")));
    let vb = format!("{}:{}", s(&d.join("b")), s(&d.join("pb.csv")));
    let out = d.join("out");
    let strip = d.join("strip.png");
    ok(&[
        "render",
        "--reference",
        s(&d.join("ref")),
        "--video",
        &va,
        "--video",
        &vb,
        "--keyframes",
        "3",
        "--strip",
        s(&strip),
        "-o",
        s(&out),
    ]);
    let written: Vec<_> = std::fs::read_dir(&out).unwrap().collect();
    assert_eq!(written.len(), 6, "one mosaic frame per reference frame");
    // 3 videos: a 2×2 grid of 96×72 cells.
    let first = image::open(out.join("frame_000001.png")).unwrap();
    assert_eq!((first.width(), first.height()), (192, 144));
    golden_image("mosaic_frame1.png", &out.join("frame_000001.png"));
    golden_image("strip3.png", &strip);
}

fn expect_error(args: &[&str], want: &[&str], no_output: &Path) {
    let out = run(args);
    assert_eq!(out.status.code(), Some(2), "args {args:?}");
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(err.trim().lines().count(), 1, "one line: {err}");
    for w in want {
        assert!(err.contains(w), "{err:?} lacks {w:?}");
    }
    assert!(!no_output.exists(), "{} was written", no_output.display());
    let stray: Vec<_> = std::fs::read_dir(no_output.parent().unwrap())
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().starts_with(".viewsync-"))
        .collect();
    assert!(stray.is_empty(), "temporary files left: {stray:?}");
}

#[test]
fn bad_video_input_is_refused_clearly() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    frames(&d.join("v"), 5, [200, 100, 50]);
    let out = d.join("out.csv");
    // A point outside the frame.
    expect_error(
        &["track", s(&d.join("v")), "--point", "hand=500,10", "-o", s(&out)],
        &["hand", "outside", "96×72"],
        &out,
    );
    // A malformed point.
    expect_error(
        &["track", s(&d.join("v")), "--point", "hand:5,5", "-o", s(&out)],
        &["NAME=X,Y"],
        &out,
    );
    // Not a video.
    std::fs::write(d.join("notes.mp4"), "not a video").unwrap();
    expect_error(
        &["track", s(&d.join("notes.mp4")), "--point", "hand=5,5", "-o", s(&out)],
        &["notes.mp4", "not a readable video"],
        &out,
    );
    // No ffmpeg on the PATH.
    let o = bin()
        .env("PATH", d)
        .args(["track", s(&d.join("notes.mp4")), "--point", "hand=5,5", "-o", s(&out)])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("ffmpeg") && err.contains("notes.mp4"), "{err}");
    assert!(!out.exists());
    // synth --video without ffmpeg writes nothing at all.
    let case_dir = d.join("case");
    let o = bin()
        .env("PATH", d)
        .args(["synth", "--video", "-o", s(&case_dir)])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("ffmpeg"));
    assert!(!case_dir.exists(), "synth wrote {}", case_dir.display());
    // More points than marker colours: refused before anything is written.
    let motion = repo().join("data/motions/dance_a.csv");
    let points = "head,neck,chest,left_wrist,right_wrist,left_ankle,right_ankle,left_knee,right_knee,left_hip,right_hip,left_elbow,right_elbow";
    let o = run(&[
        "synth",
        "--motion",
        s(&motion),
        "--points",
        points,
        "--video",
        "-o",
        s(&case_dir),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("at most 12 markers"));
    assert!(!case_dir.exists());
    // A path for another video: frame_b beyond the end of the video.
    let mut rows = String::from("frame_a,frame_b,cost\n");
    for j in 0..8 {
        rows.push_str(&format!("0,{j},0\n"));
    }
    rows.push_str("1,8,0\n2,9,0\n");
    std::fs::write(d.join("p.csv"), rows).unwrap();
    let mosaic = d.join("m.mp4");
    let arg = format!("{}:{}", s(&d.join("v")), s(&d.join("p.csv")));
    expect_error(
        &[
            "render",
            "--reference",
            s(&d.join("v")),
            "--video",
            &arg,
            "-o",
            s(&mosaic),
        ],
        &["p.csv", "frame_b reaches 9", "5 frames"],
        &mosaic,
    );
    // A strip that cannot be written is refused before the mosaic is.
    let good = format!("{}:{}", s(&d.join("v")), s(&d.join("m.csv")));
    std::fs::write(d.join("m.csv"), "frame_a,frame_b\n0,0\n1,1\n").unwrap();
    expect_error(
        &[
            "render",
            "--reference",
            s(&d.join("v")),
            "--video",
            &good,
            "--strip",
            s(&d.join("strip.gif")),
            "-o",
            s(&mosaic),
        ],
        &["strip.gif", ".png"],
        &mosaic,
    );
    // A reference shorter than the path.
    frames(&d.join("short"), 2, [10, 10, 10]);
    let arg = format!("{}:{}", s(&d.join("v")), s(&d.join("p.csv")));
    expect_error(
        &[
            "render",
            "--reference",
            s(&d.join("short")),
            "--video",
            &arg,
            "-o",
            s(&mosaic),
        ],
        &["p.csv", "reference video has 2 frames"],
        &mosaic,
    );
}
