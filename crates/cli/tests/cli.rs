//! End-to-end tests of the `viewsync` binary: the command-line contract, bad input, goldens.
//!
//! Golden files live in `tests/golden/`; regenerate them with
//! `VIEWSYNC_BLESS=1 cargo test -p viewsync --test cli` and review the diff.
mod common;
use common::{bin, run, run_ok, s};
use std::path::{Path, PathBuf};
use std::process::Command;

fn tmp() -> tempfile::TempDir {
    tempfile::tempdir().expect("tempdir")
}

fn synth(dir: &Path, extra: &[&str]) {
    let mut args = vec!["synth", "-o", s(dir)];
    args.extend_from_slice(extra);
    run_ok(&args);
}

fn score(path: &Path, gt: &Path) -> serde_json::Value {
    let out = run_ok(&["score", s(path), s(gt)]);
    serde_json::from_slice(&out.stdout).expect("score prints JSON")
}

fn golden(name: &str, actual: &str) {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/golden")
        .join(name);
    if std::env::var_os("VIEWSYNC_BLESS").is_some() {
        std::fs::write(&path, actual).unwrap();
        return;
    }
    let want = std::fs::read_to_string(&path)
        .unwrap_or_else(|_| panic!("missing golden {}; run with VIEWSYNC_BLESS=1", path.display()));
    if let Err(why) = same_within_last_digit(actual, &want) {
        panic!("golden {name} differs ({why}); if intended, regenerate with VIEWSYNC_BLESS=1\n--- got:\n{actual}");
    }
}

/// The numbers of a text with the text around them.
fn numbers(s: &str) -> (Vec<String>, Vec<(f64, f64)>) {
    let (mut words, mut nums, mut cur, mut num) = (Vec::new(), Vec::new(), String::new(), String::new());
    let flush = |num: &mut String, nums: &mut Vec<(f64, f64)>, cur: &mut String| {
        if let Ok(v) = num.parse::<f64>() {
            // One unit of the last printed digit (mantissa digits for exponent forms).
            let mant = num.split(['e', 'E']).next().unwrap_or("");
            let decimals = mant.split('.').nth(1).map_or(0, str::len) as i32;
            let exp: i32 = num.split(['e', 'E']).nth(1).and_then(|e| e.parse().ok()).unwrap_or(0);
            nums.push((v, 10f64.powi(exp - decimals)));
            cur.push('#');
        } else {
            cur.push_str(num);
        }
        num.clear();
    };
    for ch in s.chars() {
        let starts = ch.is_ascii_digit() || (num.is_empty() && ch == '-');
        let continues = !num.is_empty()
            && (ch.is_ascii_digit() || ch == '.' || ch == 'e' || ch == 'E' || (ch == '-' && num.ends_with(['e', 'E'])));
        if starts || continues {
            num.push(ch);
        } else {
            flush(&mut num, &mut nums, &mut cur);
            cur.push(ch);
        }
    }
    flush(&mut num, &mut nums, &mut cur);
    words.push(cur);
    (words, nums)
}

/// Text goldens compare their words exactly and their numbers to one unit of the last printed
/// digit: floating-point contraction (FMA) differs between processors, the figures must not.
fn same_within_last_digit(actual: &str, want: &str) -> Result<(), String> {
    let (wa, na) = numbers(actual);
    let (ww, nw) = numbers(want);
    if wa != ww || na.len() != nw.len() {
        return Err("the text around the numbers differs".into());
    }
    for ((a, ua), (w, uw)) in na.iter().zip(&nw) {
        let tol = ua.max(*uw) * 1.01;
        if (a - w).abs() > tol && !(a.is_nan() && w.is_nan()) {
            return Err(format!("{a} against {w} (tolerance {tol})"));
        }
    }
    Ok(())
}

#[test]
fn goldens_tolerate_the_last_digit_only() {
    assert!(same_within_last_digit("a 1.25 b 3e-2", "a 1.26 b 3e-2").is_ok());
    assert!(same_within_last_digit("a 1.25", "a 1.27").is_err());
    assert!(same_within_last_digit("a 1.25", "b 1.25").is_err());
    assert!(same_within_last_digit("x=4.000000e-3", "x=4.000001e-3").is_ok());
}

#[test]
fn noise_free_curve_aligns_within_one_frame() {
    for seed in ["1", "2", "3"] {
        let d = tmp();
        synth(d.path(), &["--seed", seed, "--pause"]);
        let p = d.path().join("path.csv");
        let m = d.path().join("map.csv");
        let out = run_ok(&[
            "align",
            s(&d.path().join("A.csv")),
            s(&d.path().join("B.csv")),
            "--anchors",
            s(&d.path().join("anchors.csv")),
            "-o",
            s(&p),
            "--mapping",
            s(&m),
            "--plot",
            s(&d.path().join("plot.png")),
        ]);
        let summary = String::from_utf8_lossy(&out.stdout);
        assert!(
            summary.starts_with("method=epipolar ")
                && summary.contains("path_length=")
                && summary.contains("total_cost=")
                && summary.contains("inlier_ratio=")
                && summary.contains("F=["),
            "{summary}"
        );
        let sc = score(&p, &d.path().join("gt.csv"));
        // A pause of B makes one or two frames of A ambiguous by several frames: allow 2 %.
        assert!(sc["within_1"].as_f64().unwrap() >= 98.0, "seed {seed}: {sc}");
        assert!(sc["kendall_tau"].as_f64().unwrap() > 0.99);
        // The mapping scores the same way.
        let out = run(&["score", "--mapping", s(&m), s(&d.path().join("gt.csv"))]);
        assert!(out.status.success());
        assert!(std::fs::metadata(d.path().join("plot.png")).unwrap().len() > 10_000);
        // The paper's method, explicitly, is as good without noise.
        let pr = d.path().join("pr.csv");
        let out = run(&[
            "align",
            s(&d.path().join("A.csv")),
            s(&d.path().join("B.csv")),
            "--anchors",
            s(&d.path().join("anchors.csv")),
            "--method",
            "rank",
            "-o",
            s(&pr),
        ]);
        assert!(out.status.success());
        assert!(String::from_utf8_lossy(&out.stdout).starts_with("method=rank "));
        let sr = score(&pr, &d.path().join("gt.csv"));
        assert!(sr["within_1"].as_f64().unwrap() >= 98.0, "seed {seed}: {sr}");
        // Euclidean is far worse on the same case.
        let pe = d.path().join("pe.csv");
        let out = run(&[
            "align",
            s(&d.path().join("A.csv")),
            s(&d.path().join("B.csv")),
            "--method",
            "euclidean",
            "-o",
            s(&pe),
        ]);
        assert!(out.status.success());
        let se = score(&pe, &d.path().join("gt.csv"));
        assert!(se["within_1"].as_f64().unwrap() < 60.0, "euclidean should fail: {se}");
    }
}

#[test]
fn every_method_and_option_writes_a_valid_path() {
    let d = tmp();
    synth(d.path(), &["--seed", "5", "--noise", "0.5"]);
    let (a, b, an) = (
        d.path().join("A.csv"),
        d.path().join("B.csv"),
        d.path().join("anchors.csv"),
    );
    let variants: &[&[&str]] = &[
        &["--method", "rank"],
        &["--method", "rank", "--accumulate"],
        &["--method", "rank", "--pyramid", "3"],
        &["--method", "rank", "--accumulate", "--pyramid", "3", "--pyramid-seed"],
        &["--method", "rank", "--no-normalize"],
        &["--method", "rank", "--band", "40"],
        &["--method", "rank", "--weights", "2,1,1", "--penalty", "0.01"],
        &["--method", "fmatrix"],
        &["--method", "linear"],
        &["--method", "euclidean", "--plot"],
    ];
    for (k, v) in variants.iter().enumerate() {
        let p = d.path().join(format!("p{k}.csv"));
        let mut args = vec!["align", s(&a), s(&b), "--anchors", s(&an), "-o", s(&p)];
        let plot = d.path().join(format!("p{k}.svg"));
        for x in v.iter() {
            args.push(x);
            if *x == "--plot" {
                args.push(s(&plot));
            }
        }
        run_ok(&args);
        // `score` re-validates the path (steps, spanning ends).
        let sc = score(&p, &d.path().join("gt.csv"));
        assert!(sc["frames"].as_u64().unwrap() > 100, "{v:?}");
    }
    assert!(std::fs::read_to_string(d.path().join("p9.svg"))
        .unwrap()
        .starts_with("<svg"));
}

/// Runs a command expected to fail on bad input: exit code 2, one line on stderr containing
/// every `want` fragment, and no output file left behind.
fn expect_bad(args: &[&str], output: &Path, want: &[&str]) {
    let out = run(args);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
    assert_eq!(err.trim_end().lines().count(), 1, "one-line error expected: {err}");
    for w in want {
        assert!(err.contains(w), "{args:?}: error {err:?} lacks {w:?}");
    }
    assert!(!output.exists(), "{args:?} left {}", output.display());
    if let Some(dir) = output.parent() {
        for e in std::fs::read_dir(dir).unwrap() {
            let name = e.unwrap().file_name();
            assert!(
                !name.to_string_lossy().ends_with(".tmp"),
                "temporary file left: {name:?}"
            );
        }
    }
}

#[test]
fn bad_input_gives_a_located_one_line_error_and_no_output() {
    let d = tmp();
    synth(d.path(), &["--seed", "3"]);
    let dp = d.path();
    let (a, b, an) = (dp.join("A.csv"), dp.join("B.csv"), dp.join("anchors.csv"));
    let out = dp.join("out.csv");
    let write = |name: &str, text: &str| {
        let p = dp.join(name);
        std::fs::write(&p, text).unwrap();
        p
    };
    let align = |ta: &Path, tb: &Path, anchors: Option<&Path>, extra: &[&str], want: &[&str]| {
        let mut args = vec!["align", s(ta), s(tb), "-o", s(&out)];
        if let Some(x) = anchors {
            args.push("--anchors");
            args.push(s(x));
        }
        args.extend_from_slice(extra);
        expect_bad(&args, &out, want);
    };
    let empty = write("empty.csv", "");
    align(&empty, &b, Some(&an), &[], &["empty.csv:1:", "empty file"]);
    let header = write("header.csv", "frame,u,v\n0,1,2\n");
    align(&a, &header, Some(&an), &[], &["header.csv:1:", "header must be"]);
    let nonnum = write("nonnum.csv", "frame,point,x,y\n0,point,1,2\n1,point,abc,3\n");
    align(
        &nonnum,
        &b,
        Some(&an),
        &[],
        &["nonnum.csv:3:", "x value 'abc' is not a number"],
    );
    let few = write("few.csv", "xa,ya,xb,yb\n1,2,3,4\n5,6,7,8\n9,1,2,3\n");
    align(&a, &b, Some(&few), &[], &["few.csv", "at least 8"]);
    let collinear: String = std::iter::once("xa,ya,xb,yb\n".to_string())
        .chain((0..9).map(|k| format!("{},{},{},{}\n", 10 * k, 5 * k + 3, 7 * k * k, 3 * k)))
        .collect();
    let col = write("collinear.csv", &collinear);
    align(
        &a,
        &b,
        Some(&col),
        &[],
        &["collinear.csv", "degenerate anchors", "one line in view A"],
    );
    let mut rows: Vec<String> = std::fs::read_to_string(&an)
        .unwrap()
        .lines()
        .map(String::from)
        .collect();
    rows[3] = rows[2].clone();
    let rep = write("repeated.csv", &(rows.join("\n") + "\n"));
    align(
        &a,
        &b,
        Some(&rep),
        &[],
        &["repeated.csv", "degenerate anchors", "same point"],
    );
    let bad_anchor_value = write("badval.csv", "xa,ya,xb,yb\n1,2,3,oops\n");
    align(
        &a,
        &b,
        Some(&bad_anchor_value),
        &[],
        &["badval.csv:2:", "yb value 'oops'"],
    );
    let other = write(
        "other.csv",
        &std::fs::read_to_string(&b)
            .unwrap()
            .replace(",point,", ",hand,")
            .replacen("frame,hand,", "frame,point,", 1),
    );
    align(
        &a,
        &other,
        Some(&an),
        &[],
        &["share no point name", "'point'", "'hand'"],
    );
    let short: String = std::iter::once("frame,x,y\n".to_string())
        .chain((0..30).map(|k| format!("{k},{},{}\n", 100 + k, 200 + 2 * k)))
        .collect();
    let short = write("short.csv", &short);
    align(
        &short,
        &b,
        Some(&an),
        &["--method", "rank", "--pyramid", "3"],
        &["sequence A has 30 frames, too short for a 3-level pyramid"],
    );
    align(
        &a,
        &b,
        None,
        &[],
        &["without --anchors needs at least 5 points per frame"],
    );
    align(&a, &b, None, &["--method", "rank"], &["method rank needs --anchors"]);
    align(&a, &b, Some(&an), &["--method", "nope"], &["unknown --method 'nope'"]);
    let missing = dp.join("does-not-exist.csv");
    align(&missing, &b, Some(&an), &[], &["does-not-exist.csv"]);
    let gap: String = std::iter::once("frame,x,y\n0,1,1\n".to_string())
        .chain((1..=20).map(|k| format!("{k},,\n")))
        .chain(std::iter::once("21,3,3\n".to_string()))
        .collect();
    let gap = write("gap.csv", &gap);
    // Methods that need complete frames fill gaps up to --max-gap and refuse longer ones (the
    // default method takes them as missing observations).
    align(
        &gap,
        &b,
        Some(&an),
        &["--method", "rank"],
        &["gap.csv", "missing for 20 frames", "--max-gap"],
    );
    // The mapping is not written either when the alignment fails.
    let map = dp.join("map.csv");
    expect_bad(
        &[
            "align",
            s(&empty),
            s(&b),
            "--anchors",
            s(&an),
            "-o",
            s(&out),
            "--mapping",
            s(&map),
        ],
        &map,
        &["empty.csv"],
    );
    // score rejects invalid paths.
    let gt = dp.join("gt.csv");
    let badpath = write("badpath.csv", "frame_a,frame_b,cost\n0,0,0\n0,0,0\n");
    let hist = dp.join("h.png");
    expect_bad(
        &["score", s(&badpath), s(&gt), "--histogram", s(&hist)],
        &hist,
        &["badpath.csv:3:", "invalid path"],
    );
    // A partial path (an excerpt's, a partial overlap's) is scored over the truth, what it
    // lacks counted (issue 19, item 5).
    let shortpath = write("shortpath.csv", "frame_a,frame_b,cost\n0,0,0\n1,1,0\n");
    let out = run_ok(&["score", s(&shortpath), s(&gt)]);
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(v["frames_missing"].as_u64().is_some_and(|k| k > 0), "{v}");
    let nowhere = write("nowhere.csv", "frame_a,frame_b,cost\n100000,0,0\n100001,1,0\n");
    expect_bad(
        &["score", s(&nowhere), s(&gt), "--histogram", s(&hist)],
        &hist,
        &["nowhere.csv", "no frame in common"],
    );
    let backwards = write("backwards.csv", "frame_a,frame_b,cost\n0,0,0\n1,1,0\n1,0,0\n");
    expect_bad(
        &["score", s(&backwards), s(&gt)],
        &hist,
        &["backwards.csv:4:", "invalid path"],
    );
}

/// Issue 19, item 5: a track with a gap in its frame numbers gives a path that steps over the
/// gap, and `score` reads it (the frames of A the gap removed are counted as missing).
#[test]
fn skipped_rows_are_missing_frames_stepped_through_one_by_one() {
    // Rows missing for frames 40..=49 of A (frame numbers skipped): missing observations, so
    // the path keeps unit steps through them and the report says they were not observed.
    let d = tmp();
    synth(d.path(), &["--noise", "1", "--seed", "3"]);
    let a = std::fs::read_to_string(d.path().join("A.csv")).unwrap();
    let kept: String = a
        .lines()
        .filter(|l| {
            l.split(',')
                .next()
                .and_then(|f| f.parse::<i64>().ok())
                .is_none_or(|f| !(40..50).contains(&f))
        })
        .map(|l| format!("{l}\n"))
        .collect();
    let gapped = d.path().join("A_gap.csv");
    std::fs::write(&gapped, kept).unwrap();
    let (path, rep) = (d.path().join("p.csv"), d.path().join("r.json"));
    run_ok(&[
        "align",
        s(&gapped),
        s(&d.path().join("B.csv")),
        "--anchors",
        s(&d.path().join("anchors.csv")),
        "-o",
        s(&path),
        "--report",
        s(&rep),
    ]);
    let rows: Vec<(i64, i64)> = std::fs::read_to_string(&path)
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| {
            let v: Vec<i64> = l.split(',').take(2).map(|x| x.parse().unwrap()).collect();
            (v[0], v[1])
        })
        .collect();
    assert!(
        rows.windows(2)
            .all(|w| (w[1].0 - w[0].0) <= 1 && (w[1].1 - w[0].1) <= 1),
        "{rows:?}"
    );
    assert!(rows.iter().any(|r| r.0 == 45));
    let r: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&rep).unwrap()).unwrap();
    assert_eq!(r["frames_unobserved"]["a"], serde_json::json!([[40, 49]]), "{r}");
    assert_eq!(r["frames_unobserved"]["b"], serde_json::json!([]), "{r}");
    let v = score(&path, &d.path().join("gt.csv"));
    assert_eq!(v["frames_missing"].as_u64(), Some(0), "{v}");
    assert!(v["within_1"].as_f64().is_some_and(|p| p > 90.0), "{v}");
    // A frame number beyond any recording is refused, file and line named.
    let far = d.path().join("far.csv");
    std::fs::write(&far, "frame,x,y\n0,1,1\n1,2,2\n5000000,3,3\n").unwrap();
    let q = d.path().join("q.csv");
    expect_bad(
        &["align", s(&far), s(&gapped), "-o", s(&q)],
        &q,
        &["far.csv:4:", "jumps by 4999999"],
    );
}

#[test]
fn score_output_and_eval_table_are_stable() {
    let d = tmp();
    synth(d.path(), &["--seed", "11", "--noise", "1"]);
    let p = d.path().join("p.csv");
    let out = run(&[
        "align",
        s(&d.path().join("A.csv")),
        s(&d.path().join("B.csv")),
        "--anchors",
        s(&d.path().join("anchors.csv")),
        "-o",
        s(&p),
    ]);
    assert!(out.status.success());
    let sc = run(&[
        "score",
        s(&p),
        s(&d.path().join("gt.csv")),
        "--histogram",
        s(&d.path().join("h.png")),
    ]);
    assert!(sc.status.success());
    golden("score_seed11_noise1.json", &String::from_utf8_lossy(&sc.stdout));
    assert!(d.path().join("h.png").exists());
    let motions = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../data/motions");
    let ev = run_ok(&[
        "eval",
        "--seeds",
        "2",
        "--noise",
        "0,1",
        "--methods",
        "rank,euclidean,rank+eq6+pyr3seed",
        "--motions",
        s(&motions),
    ]);
    golden("eval_small.md", &String::from_utf8_lossy(&ev.stdout));
}

#[test]
fn demo_runs_on_bundled_data() {
    let d = tmp();
    run_ok(&["demo", "-o", s(d.path())]);
    for f in [
        "A.csv",
        "B.csv",
        "anchors.csv",
        "gt.csv",
        "path_default.csv",
        "cost_default.png",
        "errors_default.png",
        "score_default.json",
        "summary.md",
    ] {
        assert!(d.path().join(f).exists(), "demo did not write {f}");
    }
}

#[test]
fn subsequence_locates_an_excerpt() {
    let d = tmp();
    let motion = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../data/motions/dance_a.csv");
    synth(
        d.path(),
        &[
            "--motion",
            s(&motion),
            "--points",
            "head,left_wrist,right_wrist,left_ankle,right_ankle",
            "--excerpt",
            "0.4",
            "--seed",
            "2",
            "--noise",
            "0.5",
        ],
    );
    let gt = std::fs::read_to_string(d.path().join("gt.csv")).unwrap();
    let first: f64 = gt.lines().nth(1).unwrap().split(',').next().unwrap().parse().unwrap();
    let last: f64 = gt.lines().last().unwrap().split(',').next().unwrap().parse().unwrap();
    let p = d.path().join("p.csv");
    let out = run_ok(&[
        "align",
        s(&d.path().join("A.csv")),
        s(&d.path().join("B.csv")),
        "--anchors",
        s(&d.path().join("anchors.csv")),
        "--subsequence",
        "-o",
        s(&p),
    ]);
    let summary = String::from_utf8_lossy(&out.stdout).to_string();
    let field = |name: &str| -> f64 {
        let k = summary.find(name).unwrap_or_else(|| panic!("no {name} in {summary}"));
        summary[k + name.len()..]
            .split_whitespace()
            .next()
            .unwrap()
            .parse()
            .unwrap()
    };
    let (start, end) = (field("starts_at_A_frame="), field("ends_at_A_frame="));
    // The truth lists the whole frames of A inside the excerpt: its ends are within a frame.
    assert!(
        (start - first).abs() <= 2.0 && (end - last).abs() <= 2.0,
        "{start}..{end} vs {first}..{last}: {summary}"
    );
}

/// A track CSV's values, frame → point → (x, y).
fn points_by_frame(track_csv: &Path) -> std::collections::BTreeMap<i64, std::collections::HashMap<String, (f64, f64)>> {
    let text = std::fs::read_to_string(track_csv).unwrap();
    let mut frames: std::collections::BTreeMap<i64, std::collections::HashMap<String, (f64, f64)>> = Default::default();
    for line in text.lines().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        frames
            .entry(f[0].parse().unwrap())
            .or_default()
            .insert(f[1].to_string(), (f[2].parse().unwrap(), f[3].parse().unwrap()));
    }
    frames
}

/// Writes a track as an OpenPose `--write_json` folder (BODY_25), one file per frame.
fn to_openpose(track_csv: &Path, dir: &Path) {
    use viewsync_io::pose::BODY_25;
    std::fs::create_dir_all(dir).unwrap();
    for (frame, pts) in points_by_frame(track_csv) {
        let kp: Vec<String> = BODY_25
            .iter()
            .map(|n| match pts.get(*n) {
                Some((x, y)) => format!("{x},{y},0.9"),
                None => "0,0,0".to_string(),
            })
            .collect();
        let json = format!(
            r#"{{"version":1.3,"people":[{{"person_id":[-1],"pose_keypoints_2d":[{}]}}]}}"#,
            kp.join(",")
        );
        std::fs::write(dir.join(format!("video_{frame:012}_keypoints.json")), json).unwrap();
    }
}

#[test]
fn openpose_folders_align_without_anchors_and_convert() {
    let d = tmp();
    let motion = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../data/motions/dance_a.csv");
    synth(d.path(), &["--motion", s(&motion), "--seed", "4", "--noise", "0.5"]);
    let (oa, ob) = (d.path().join("openpose_a"), d.path().join("openpose_b"));
    to_openpose(&d.path().join("A.csv"), &oa);
    to_openpose(&d.path().join("B.csv"), &ob);
    let p = d.path().join("p.csv");
    let out = run_ok(&["align", s(&oa), s(&ob), "-o", s(&p)]);
    let summary = String::from_utf8_lossy(&out.stdout);
    assert!(summary.contains("points=13 "), "the 13 shared BODY_25 names: {summary}");
    let sc = score(&p, &d.path().join("gt.csv"));
    assert!(sc["within_1"].as_f64().unwrap() >= 95.0, "{sc}");
    // sync --export: each folder's files renamed to the common frames, as many as the grid's.
    let x = d.path().join("X");
    run_ok(&[
        "sync",
        s(&oa),
        s(&ob),
        "--fps",
        "30",
        "-o",
        s(&d.path().join("OUT")),
        "--export",
        s(&x),
    ]);
    let t: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(x.join("timeline.json")).unwrap()).unwrap();
    let n = t["frames"].as_u64().unwrap() as usize;
    for name in ["openpose_a", "openpose_b"] {
        let mut files: Vec<String> = std::fs::read_dir(x.join(name))
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().to_string())
            .collect();
        files.sort();
        assert_eq!(files.len(), n, "{name}");
        assert_eq!(files[0], format!("{name}_000000000000_keypoints.json"));
        // Each the file of the frame that common frame shows.
        let shown = t["cameras"][name]["shown_frames"][3].as_i64().unwrap();
        let src = if name == "openpose_a" { &oa } else { &ob };
        assert_eq!(
            std::fs::read(x.join(name).join(&files[3])).unwrap(),
            std::fs::read(src.join(format!("video_{shown:012}_keypoints.json"))).unwrap()
        );
    }
    // convert writes our track format, with the confidence column.
    let t = d.path().join("a_track.csv");
    run_ok(&["convert", s(&oa), "-o", s(&t)]);
    let text = std::fs::read_to_string(&t).unwrap();
    assert!(
        text.starts_with("frame,point,x,y,confidence\n0,neck,"),
        "{}",
        &text[..80]
    );
    // A malformed keypoint file: a located error, exit 2, nothing written.
    std::fs::write(
        oa.join("video_000000000003_keypoints.json"),
        "{\"people\": [{\"pose_keypoints_2d\": [1, 2, 3]}]}",
    )
    .unwrap();
    let t2 = d.path().join("t2.csv");
    expect_bad(
        &["convert", s(&oa), "-o", s(&t2)],
        &t2,
        &[
            "video_000000000003_keypoints.json",
            "expected 75 (BODY_25) or 54 (COCO-18)",
        ],
    );
    expect_bad(
        &["convert", s(&oa), "--format", "xml", "-o", s(&t2)],
        &t2,
        &["unknown --format 'xml'"],
    );
}

#[test]
fn stabilize_undoes_a_panning_camera() {
    let d = tmp();
    let motion = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../data/motions/dance_a.csv");
    synth(
        d.path(),
        &[
            "--motion",
            s(&motion),
            "--points",
            "head,left_wrist,right_wrist,left_ankle,right_ankle",
            "--seed",
            "6",
        ],
    );
    // Camera B pans: every image point shifts by a slow random walk, and a static point of the
    // scene (at its first-frame position (320, 400)) is tracked too.
    let text = std::fs::read_to_string(d.path().join("B.csv")).unwrap();
    let mut out = String::from("frame,point,x,y\n");
    let mut last = -1i64;
    let mut shift = (0.0f64, 0.0f64);
    for line in text.lines().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        let frame: i64 = f[0].parse().unwrap();
        if frame != last {
            last = frame;
            shift = (
                shift.0 + 3.0 * ((frame as f64) * 0.7).sin(),
                shift.1 + 2.0 * ((frame as f64) * 0.3).cos(),
            );
            out.push_str(&format!("{frame},static,{},{}\n", 320.0 + shift.0, 400.0 + shift.1));
        }
        let (x, y): (f64, f64) = (f[2].parse().unwrap(), f[3].parse().unwrap());
        out.push_str(&format!("{frame},{},{},{}\n", f[1], x + shift.0, y + shift.1));
    }
    let first_shift = (3.0 * 0.0f64.sin(), 2.0 * 0.0f64.cos());
    std::fs::write(d.path().join("B_pan.csv"), out).unwrap();
    // A has the same static point, fixed.
    let mut a = std::fs::read_to_string(d.path().join("A.csv")).unwrap();
    let frames: Vec<String> = a
        .lines()
        .skip(1)
        .map(|l| l.split(',').next().unwrap().to_string())
        .collect();
    let mut seen = std::collections::BTreeSet::new();
    for f in frames {
        if seen.insert(f.clone()) {
            a.push_str(&format!("{f},static,300,420\n"));
        }
    }
    std::fs::write(d.path().join("A_static.csv"), a).unwrap();
    // Anchors are clicked on B's first (shifted) frame.
    let an = std::fs::read_to_string(d.path().join("anchors.csv")).unwrap();
    let mut an2 = String::from("xa,ya,xb,yb\n");
    for l in an.lines().skip(1) {
        let v: Vec<f64> = l.split(',').map(|x| x.parse().unwrap()).collect();
        an2.push_str(&format!(
            "{},{},{},{}\n",
            v[0],
            v[1],
            v[2] + first_shift.0,
            v[3] + first_shift.1
        ));
    }
    std::fs::write(d.path().join("anchors_pan.csv"), an2).unwrap();
    let (pa, pb, pan) = (
        d.path().join("A_static.csv"),
        d.path().join("B_pan.csv"),
        d.path().join("anchors_pan.csv"),
    );
    let p = d.path().join("p.csv");
    run_ok(&[
        "align",
        s(&pa),
        s(&pb),
        "--anchors",
        s(&pan),
        "--stabilize",
        "static",
        "-o",
        s(&p),
        "--plot",
        s(&d.path().join("p.png")),
    ]);
    let stab = score(&p, &d.path().join("gt.csv"));
    assert!(stab["within_1"].as_f64().unwrap() >= 95.0, "{stab}");
    expect_bad(
        &[
            "align",
            s(&pa),
            s(&pb),
            "--stabilize",
            "nothere",
            "-o",
            s(&d.path().join("q.csv")),
        ],
        &d.path().join("q.csv"),
        &["--stabilize nothere", "no point 'nothere'"],
    );
}

#[test]
fn affine_camera_model_with_four_anchors() {
    let d = tmp();
    let motion = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../data/motions/dance_a.csv");
    synth(
        d.path(),
        &[
            "--motion",
            s(&motion),
            "--points",
            "head,left_wrist,right_wrist,left_ankle,right_ankle",
            "--telephoto",
            "20",
            "--seed",
            "3",
        ],
    );
    let an = std::fs::read_to_string(d.path().join("anchors.csv")).unwrap();
    let four: String = an.lines().take(5).map(|l| format!("{l}\n")).collect();
    let an4 = d.path().join("anchors4.csv");
    std::fs::write(&an4, four).unwrap();
    let (a, b) = (d.path().join("A.csv"), d.path().join("B.csv"));
    for method in ["rank", "epipolar", "fmatrix"] {
        let p = d.path().join(format!("{method}.csv"));
        run_ok(&[
            "align",
            s(&a),
            s(&b),
            "--anchors",
            s(&an4),
            "--camera",
            "affine",
            "--method",
            method,
            "-o",
            s(&p),
        ]);
        let sc = score(&p, &d.path().join("gt.csv"));
        // A telephoto camera is nearly, not exactly, affine.
        assert!(sc["within_1"].as_f64().unwrap() >= 90.0, "{method}: {sc}");
    }
    // Four anchors are too few for the perspective model.
    let q = d.path().join("q.csv");
    expect_bad(
        &[
            "align",
            s(&a),
            s(&b),
            "--anchors",
            s(&an4),
            "--method",
            "rank",
            "-o",
            s(&q),
        ],
        &q,
        &["anchors4.csv", "at least 8"],
    );
    expect_bad(
        &[
            "align",
            s(&a),
            s(&b),
            "--anchors",
            s(&an4),
            "--camera",
            "fisheye",
            "-o",
            s(&q),
        ],
        &q,
        &["unknown --camera 'fisheye'"],
    );
}

#[test]
fn sync_maps_every_track_onto_the_reference() {
    let d = tmp();
    let motion = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../data/motions/dance_a.csv");
    // Three views of one performance: A of one case (the reference, unwarped), B of two others.
    let mut files = Vec::new();
    for (k, seed) in ["11", "12", "13"].iter().enumerate() {
        let c = d.path().join(format!("case{k}"));
        synth(&c, &["--motion", s(&motion), "--seed", seed, "--noise", "0.5"]);
        let (src, name) = if k == 0 {
            ("A.csv", "ref.csv")
        } else {
            ("B.csv", if k == 1 { "left.csv" } else { "right.csv" })
        };
        let dst = d.path().join(name);
        std::fs::copy(c.join(src), &dst).unwrap();
        files.push(dst);
    }
    let out = d.path().join("synced");
    run_ok(&[
        "sync",
        s(&files[0]),
        s(&files[1]),
        s(&files[2]),
        "--reference",
        "ref",
        "-o",
        s(&out),
    ]);
    for f in [
        "pairs/ref__left.csv",
        "pairs/ref__right.csv",
        "pairs/left__right.csv",
        "to_reference.csv",
        "consistency.csv",
    ] {
        assert!(out.join(f).exists(), "missing {f}");
    }
    // Each B frame maps to the reference at its true motion time (the inverse of gt.csv).
    let to_ref = std::fs::read_to_string(out.join("to_reference.csv")).unwrap();
    assert!(to_ref.starts_with("sequence,frame,reference_frame\n"));
    for (k, name) in [(1, "left"), (2, "right")] {
        let gt = std::fs::read_to_string(d.path().join(format!("case{k}/gt.csv"))).unwrap();
        let truth: Vec<(f64, f64)> = gt
            .lines()
            .skip(1)
            .map(|l| {
                let v: Vec<f64> = l.split(',').map(|x| x.parse().unwrap()).collect();
                (v[1], v[0]) // (B time, motion frame)
            })
            .collect();
        let motion_time = |j: f64| -> f64 {
            let k = truth.partition_point(|p| p.0 < j).clamp(1, truth.len() - 1);
            let ((b0, a0), (b1, a1)) = (truth[k - 1], truth[k]);
            a0 + (j - b0) / (b1 - b0).max(1e-9) * (a1 - a0)
        };
        let rows: Vec<(f64, f64)> = to_ref
            .lines()
            .filter(|l| l.starts_with(&format!("{name},")))
            .map(|l| {
                let v: Vec<&str> = l.split(',').collect();
                (v[1].parse().unwrap(), v[2].parse().unwrap())
            })
            .collect();
        let ok = rows.iter().filter(|(j, r)| (motion_time(*j) - r).abs() <= 1.0).count();
        assert!(ok as f64 >= 0.95 * rows.len() as f64, "{name}: {ok}/{}", rows.len());
    }
    let cons = std::fs::read_to_string(out.join("consistency.csv")).unwrap();
    let med: f64 = cons.lines().nth(1).unwrap().split(',').nth(4).unwrap().parse().unwrap();
    assert!(med <= 1.0, "{cons}");
    let q = d.path().join("q");
    expect_bad(&["sync", s(&files[0]), "-o", s(&q)], &q, &["at least two track files"]);
    expect_bad(
        &["sync", s(&files[0]), s(&files[1]), "--reference", "nobody", "-o", s(&q)],
        &q,
        &["--reference nobody"],
    );
}

#[test]
fn recognize_by_view_invariant_matching() {
    let d = tmp();
    let lib = d.path().join("library");
    let motions = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../data/motions");
    // Two actions, two viewpoints each in the library, a third viewpoint as the query.
    for clip in ["dance_a", "kick"] {
        std::fs::create_dir_all(lib.join(clip)).unwrap();
        for seed in ["21", "22"] {
            let c = d.path().join(format!("{clip}{seed}"));
            synth(
                &c,
                &[
                    "--motion",
                    s(&motions.join(format!("{clip}.csv"))),
                    "--seed",
                    seed,
                    "--noise",
                    "1",
                ],
            );
            std::fs::copy(c.join("B.csv"), lib.join(clip).join(format!("view{seed}.csv"))).unwrap();
        }
    }
    let q = d.path().join("q");
    synth(
        &q,
        &["--motion", s(&motions.join("kick.csv")), "--seed", "23", "--noise", "1"],
    );
    let out = run_ok(&[
        "recognize",
        "--library",
        s(&lib),
        "--query",
        s(&q.join("B.csv")),
        "--top",
        "2",
        "--json",
    ]);
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v[0]["label"], "kick", "{v}");
    assert_eq!(v[1]["label"], "dance_a", "{v}");
    // One label, coarse to fine: the exhaustive search's answer.
    let qb = q.join("B.csv");
    let one = |extra: &[&str]| {
        let mut a = vec![
            "recognize",
            "--library",
            s(&lib),
            "--query",
            s(&qb),
            "--top",
            "1",
            "--json",
        ];
        a.extend_from_slice(extra);
        serde_json::from_slice::<serde_json::Value>(&run_ok(&a).stdout).unwrap()
    };
    let (fast, full) = (one(&[]), one(&["--exhaustive"]));
    assert_eq!(fast, full);
    assert_eq!(fast[0]["label"], "kick");
    // A batch of queries, labelled by folder: one result each, and the accuracy.
    let qdir = d.path().join("queries");
    std::fs::create_dir_all(qdir.join("kick")).unwrap();
    std::fs::copy(q.join("B.csv"), qdir.join("kick").join("q1.csv")).unwrap();
    std::fs::copy(q.join("B.csv"), qdir.join("unlabelled.csv")).unwrap();
    let out = run_ok(&["recognize", "--library", s(&lib), "--queries", s(&qdir), "--top", "1"]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("top-1 accuracy 100.0% (1 of 1 queries with a label)"),
        "{text}"
    );
    let out = run_ok(&["recognize", "--library", s(&lib), "--queries", s(&qdir), "--json"]);
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v.as_array().map(|a| a.len()), Some(2), "{v}");
    assert_eq!(v[0]["label"], "kick");
    assert_eq!(v[0]["top"][0]["label"], "kick");
    assert!(v[1]["label"].is_null());
    // A leave-one-out needs two sequences.
    let single = d.path().join("single");
    std::fs::create_dir_all(single.join("kick")).unwrap();
    std::fs::copy(q.join("B.csv"), single.join("kick").join("only.csv")).unwrap();
    let out = run(&["recognize", "--library", s(&single), "--evaluate"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("at least two sequences"));
    let conf = d.path().join("confusion.png");
    let out = run_ok(&["recognize", "--library", s(&lib), "--evaluate", "--plot", s(&conf)]);
    assert!(
        String::from_utf8_lossy(&out.stdout).contains("top-1 accuracy 100.0%"),
        "{}",
        String::from_utf8_lossy(&out.stdout)
    );
    // The confusion matrix PNG: a diagonal of green cells.
    let img = image::open(&conf).unwrap().into_rgb8();
    let green = img.pixels().filter(|p| p[1] > 120 && p[0] < 100 && p[2] < 100).count();
    assert!(green > 1000, "{green} green pixels");
    let empty = d.path().join("empty");
    std::fs::create_dir_all(&empty).unwrap();
    let out = run(&["recognize", "--library", s(&empty), "--query", s(&q.join("B.csv"))]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("no sequences found"));
}

#[test]
fn coach_writes_a_report() {
    let d = tmp();
    let motion = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../data/motions/dance_a.csv");
    synth(
        d.path(),
        &["--motion", s(&motion), "--seed", "3", "--noise", "1", "--pause"],
    );
    let out = d.path().join("report");
    run_ok(&[
        "coach",
        "--master",
        s(&d.path().join("A.csv")),
        "--trainee",
        s(&d.path().join("B.csv")),
        "-o",
        s(&out),
    ]);
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    for k in ["pauses", "slower", "faster", "deviations"] {
        assert!(json[k].is_array(), "{k} missing: {json}");
    }
    assert!(
        !json["pauses"].as_array().unwrap().is_empty(),
        "the injected pause: {json}"
    );
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(
        html.starts_with("<!DOCTYPE html>") && html.matches("<svg").count() == 2 && html.contains("paused for"),
        "{}",
        &html[..200]
    );
    // Nothing is fetched: no external script, style sheet, image or font (SVG namespaces are names).
    for bad in ["src=\"http", "href=\"http", "<link", "<script", "url(http"] {
        assert!(!html.contains(bad), "the report must not need the network: {bad}");
    }
    // The report opens in a browser with no network and shows its plots: a headless Chromium
    // screenshot that is far from blank (installed by scripts/setup.sh chromium).
    let shot = d.path().join("shot.png");
    let chromium = ["chromium", "chromium-browser"]
        .into_iter()
        .find(|c| {
            Command::new(c)
                .arg("--version")
                .output()
                .is_ok_and(|o| o.status.success())
        })
        .expect("chromium not found: run `bash scripts/setup.sh chromium`");
    let o = Command::new(chromium)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-quic",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--window-size=1400,1000",
        ])
        .arg(format!("--user-data-dir={}", d.path().join("chrome-profile").display()))
        .arg(format!("--screenshot={}", shot.display()))
        .arg(format!("file://{}", out.join("report.html").display()))
        .output()
        .unwrap();
    assert!(shot.exists(), "no screenshot: {}", String::from_utf8_lossy(&o.stderr));
    let img = image::open(&shot).unwrap().to_rgb8();
    let pixels = img.pixels().count();
    let ink = img.pixels().filter(|p| p.0.iter().any(|&c| c < 200)).count();
    let red = img
        .pixels()
        .filter(|p| p.0[0] > 200 && p.0[1] < 80 && p.0[2] < 80)
        .count();
    assert!(
        ink * 50 > pixels,
        "screenshot nearly blank: {ink} of {pixels} pixels inked"
    );
    assert!(red > 100, "the warping path (red) is not drawn: {red} red pixels");
    let q = d.path().join("q");
    expect_bad(
        &[
            "coach",
            "--master",
            s(&d.path().join("A.csv")),
            "--trainee",
            s(&d.path().join("nope.csv")),
            "-o",
            s(&q),
        ],
        &q,
        &["nope.csv"],
    );
}

#[test]
fn bench_runs_every_kernel_with_the_same_path_as_its_reference() {
    // Speed is not asserted (timings live in the bench's own output); the contract is that
    // every fast kernel reports the same alignment as the reference run beside it. The video
    // rows (a rendered clip tracked, pose on a real camera) only print: their commands have
    // their own tests.
    let dir = tmp();
    let json = dir.path().join("bench.json");
    run_ok(&[
        "--threads",
        "1",
        "bench",
        "--sizes",
        "60",
        "--pyramid",
        "2000",
        "--default-sizes",
        "1000",
        "--joints-sizes",
        "0",
        "--long-event",
        "0",
        "--no-apps",
        "--no-video",
        "--json",
        s(&json),
    ]);
    let rows: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let rows = rows.as_array().expect("rows");
    let kernels: Vec<&str> = rows.iter().map(|r| r["kernel"].as_str().unwrap()).collect();
    for k in [
        "rank eq. 5, naive eigensolver",
        "rank eq. 5, secular kernel",
        "euclidean",
        "euclidean, linear memory (Hirschberg)",
        "rank eq. 6, warm-started eigenbasis",
    ] {
        assert!(kernels.contains(&k), "no row for {k}: {kernels:?}");
    }
    for r in rows {
        let note = r["note"].as_str().unwrap_or("");
        assert!(!note.contains("DIFFERENT") && !note.contains("DIFFERS"), "{r}");
        assert!(r["cells_per_second"].as_f64().unwrap() > 0.0, "{r}");
    }
    let secular = rows
        .iter()
        .find(|r| r["kernel"] == "rank eq. 5, secular kernel")
        .unwrap();
    assert!(secular["note"].as_str().unwrap().contains("same path"), "{secular}");
    // The default method's row: a long one-point recording, coarse to fine, still accurate.
    let default = rows
        .iter()
        .find(|r| r["kernel"] == "align default, 1 point, 8 anchors, 0.5 px")
        .unwrap();
    assert_eq!(default["frames_a"], 1000, "{default}");
    assert!(
        default["note"].as_str().unwrap().contains("coarse to fine"),
        "{default}"
    );
    assert!(default["within_1"].as_f64().unwrap() >= 85.0, "{default}");
}

#[test]
fn the_long_event_row_times_two_cameras_of_one_event_by_a_line() {
    // A shorter event than the bench's 30 minutes (9 minutes a camera at 30 fps), the same row:
    // affine, the line within a quarter frame of the truth at both ends of the overlap.
    let dir = tmp();
    let json = dir.path().join("bench.json");
    let motions = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../data/motions");
    run_ok(&[
        "bench",
        "--only-long-event",
        "--long-event",
        "16000",
        "--motions",
        s(&motions),
        "--json",
        s(&json),
    ]);
    let rows: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let row = &rows.as_array().expect("rows")[0];
    assert_eq!(row["frames_a"], 16000, "{row}");
    assert_eq!(row["frames_b"], 16000, "{row}");
    let note = row["note"].as_str().unwrap();
    assert!(note.starts_with("affine") && note.contains("(within 0.25)"), "{row}");
    assert!(row["within_1"].as_f64().unwrap() >= 99.0, "{row}");
    assert!(row["peak_rss_mib"].as_f64().unwrap() > 0.0, "{row}");
}

/// The bundled real footage's tracks (copied from the shared data, with their licence).
fn real(cam: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(format!("../../data/real/pose2sim_demo/keypoints/{cam}.csv"))
}

#[test]
fn a_sync_with_a_camera_of_another_performance_exits_3_and_names_it() {
    // The demo's cameras, one replaced by another performance (cam04's keypoints played
    // backwards): its triples disagree by tens of frames; sync says so, keeps the others.
    let d = tmp();
    let text = std::fs::read_to_string(real("cam04")).unwrap();
    let mut lines: Vec<&str> = text.lines().skip(1).collect();
    lines.reverse();
    let last: i64 = lines[0].split(',').next().unwrap().parse().unwrap();
    let mut other = String::from("frame,point,x,y,confidence\n");
    for l in &lines {
        let (f, rest) = l.split_once(',').unwrap();
        other.push_str(&format!("{},{rest}\n", last - f.parse::<i64>().unwrap()));
    }
    // Rows of one frame in the file's point order (the reversal reversed them too).
    let mut rows: Vec<(i64, usize, String)> = other
        .lines()
        .skip(1)
        .enumerate()
        .map(|(k, l)| {
            (
                l.split(',').next().unwrap().parse().unwrap(),
                usize::MAX - k,
                l.to_string(),
            )
        })
        .collect();
    rows.sort();
    let body: String = rows.iter().map(|r| format!("{}\n", r.2)).collect();
    let other_path = d.path().join("other.csv");
    std::fs::write(&other_path, format!("frame,point,x,y,confidence\n{body}")).unwrap();
    let out_dir = d.path().join("out");
    let out = run(&[
        "sync",
        s(&other_path),
        s(&real("cam01")),
        s(&real("cam02")),
        s(&real("cam03")),
        "-o",
        s(&out_dir),
    ]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert_eq!(
        out.status.code(),
        Some(3),
        "{stdout}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(stdout.contains("inconsistent: 'other' does not fit"), "{stdout}");
    assert!(stdout.contains("the timeline is on 'cam01'"), "{stdout}");
    let offsets = std::fs::read_to_string(out_dir.join("offsets.csv")).unwrap();
    let names: Vec<&str> = offsets.lines().skip(1).map(|l| l.split(',').next().unwrap()).collect();
    assert_eq!(names, ["cam01", "cam02", "cam03"], "{offsets}");
    let to_ref = std::fs::read_to_string(out_dir.join("to_reference.csv")).unwrap();
    assert!(!to_ref.contains("other,"), "the misfit is left out of to_reference.csv");
}

#[test]
fn real_cameras_are_timed_affinely_with_a_report_and_joint_offsets() {
    let d = tmp();
    let (p, rep) = (d.path().join("p.csv"), d.path().join("r.json"));
    let out = run_ok(&[
        "align",
        s(&real("cam01")),
        s(&real("cam04")),
        "-o",
        s(&p),
        "--report",
        s(&rep),
    ]);
    let summary = String::from_utf8_lossy(&out.stdout);
    assert!(summary.contains("time=affine"), "{summary}");
    let r: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&rep).unwrap()).unwrap();
    for key in [
        "method",
        "time_model",
        "offset_frames",
        "rate",
        "overlap_a",
        "overlap_b",
        "confidence",
        "fundamental_matrix",
        "inlier_ratio",
        "noise_px",
        "frames_repaired",
        "warnings",
    ] {
        assert!(r.get(key).is_some(), "report lacks {key}: {r}");
    }
    assert_eq!(r["time_model"], "affine");
    assert!(r["offset_frames"].as_f64().unwrap().abs() < 1.0, "{r}");
    // --time warp keeps the free warp; a flag of another method is refused.
    let out = run_ok(&[
        "align",
        s(&real("cam01")),
        s(&real("cam04")),
        "-o",
        s(&p),
        "--time",
        "warp",
    ]);
    assert!(String::from_utf8_lossy(&out.stdout).contains("time=warp"));
    expect_bad(
        &[
            "align",
            s(&real("cam01")),
            s(&real("cam04")),
            "-o",
            s(&d.path().join("q.csv")),
            "--method",
            "rank",
            "--time",
            "affine",
        ],
        &d.path().join("q.csv"),
        &["--time", "method epipolar"],
    );
    // sync: offsets and rates solved over the pairs.
    let o = d.path().join("OUT");
    run_ok(&[
        "sync",
        s(&real("cam01")),
        s(&real("cam02")),
        s(&real("cam04")),
        "-o",
        s(&o),
    ]);
    let text = std::fs::read_to_string(o.join("offsets.csv")).unwrap();
    let rows: Vec<&str> = text.lines().collect();
    assert_eq!(rows[0], "name,offset_frames,rate,confidence");
    assert!(rows[1].starts_with("cam01,0.0000,1.000000,"), "{text}");
    for r in &rows[1..] {
        let f: Vec<f64> = r.split(',').skip(1).map(|v| v.parse().unwrap()).collect();
        assert!(f[0].abs() < 1.0 && (f[1] - 1.0).abs() < 0.005, "{text}");
    }
}

/// A copy of a real camera's track at 50 fps: frames whose number modulo 6 is 5 dropped, the
/// rest renumbered.
fn real_at_50(cam: &str, to: &Path) {
    let text = std::fs::read_to_string(real(cam)).unwrap();
    let mut lines = text.lines();
    let mut out = format!("{}\n", lines.next().unwrap());
    for line in lines {
        let (f, rest) = line.split_once(',').unwrap();
        let f: i64 = f.parse().unwrap();
        if f % 6 != 5 {
            out.push_str(&format!("{},{rest}\n", f - f / 6));
        }
    }
    std::fs::write(to, out).unwrap();
}

#[test]
fn frame_rates_given_time_a_50_fps_camera_at_their_ratio() {
    let d = tmp();
    let b50 = d.path().join("cam04_50.csv");
    real_at_50("cam04", &b50);
    let (p, rep) = (d.path().join("p.csv"), d.path().join("r.json"));
    let args = |fps: &'static str| {
        vec![
            "align".to_string(),
            s(&real("cam02")).to_string(),
            s(&b50).to_string(),
            "-o".into(),
            s(&p).to_string(),
            "--report".into(),
            s(&rep).to_string(),
            "--fps".into(),
            fps.into(),
        ]
    };
    let a: Vec<String> = args("60,50");
    run_ok(&a.iter().map(|x| x.as_str()).collect::<Vec<_>>());
    let r: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&rep).unwrap()).unwrap();
    assert_eq!(
        (r["fps_a"].as_f64(), r["fps_b"].as_f64()),
        (Some(60.0), Some(50.0)),
        "{r}"
    );
    assert_eq!(r["time_model"], "affine", "{r}");
    let rate = r["rate"].as_f64().unwrap();
    assert!((rate / (5.0 / 6.0) - 1.0).abs() < 0.005, "{r}");
    assert!(r["offset_frames"].as_f64().unwrap().abs() < 1.0, "{r}");
    assert!(
        r["time_model_reason"].as_str().unwrap().contains("frame rates given"),
        "{r}"
    );
    // Rates that are not positive numbers, or not one per input, are refused.
    std::fs::remove_file(&p).unwrap();
    for (fps, want) in [
        ("0", "not a positive number"),
        ("60,-50", "not a positive number"),
        ("60,50,30", "3 frame rates for 2 inputs"),
    ] {
        let a = args(fps);
        expect_bad(&a.iter().map(|x| x.as_str()).collect::<Vec<_>>(), &p, &["--fps", want]);
    }
    // sync: the 50 fps camera's rate onto the 60 fps reference is 6/5.
    let o = d.path().join("OUT");
    run_ok(&["sync", s(&real("cam02")), s(&b50), "-o", s(&o), "--fps", "60,50"]);
    let text = std::fs::read_to_string(o.join("offsets.csv")).unwrap();
    let row: Vec<f64> = text
        .lines()
        .nth(2)
        .unwrap()
        .split(',')
        .skip(1)
        .map(|v| v.parse().unwrap())
        .collect();
    assert!((row[1] / 1.2 - 1.0).abs() < 0.005 && row[0].abs() < 1.0, "{text}");
    expect_bad(
        &[
            "sync",
            s(&real("cam02")),
            s(&b50),
            "-o",
            s(&d.path().join("OUT2")),
            "--fps",
            "60,50,50",
        ],
        &d.path().join("OUT2"),
        &["--fps", "3 frame rates for 2 inputs"],
    );
}

/// An output is never an input, a special file, or another output: refused before any work,
/// exit 2, the input intact and nothing written.
#[test]
fn outputs_never_replace_inputs_or_special_files() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let k = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../data/real/pose2sim_demo/keypoints");
    let a = d.join("A.csv");
    std::fs::copy(k.join("cam01.csv"), &a).unwrap();
    let b = k.join("cam02.csv");
    let before = std::fs::read(&a).unwrap();
    let refused = |args: &[&str], what: &str| {
        let out = run(args);
        assert_eq!(
            out.status.code(),
            Some(2),
            "{what}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        let e = String::from_utf8_lossy(&out.stderr);
        assert_eq!(e.lines().count(), 1, "{what}: one line: {e}");
    };
    refused(&["align", s(&a), s(&b), "-o", s(&a)], "-o = A");
    let f = d.join("F.csv");
    refused(
        &["align", s(&a), s(&b), "-o", s(&f), "--mapping", s(&f)],
        "-o = --mapping",
    );
    assert!(!f.exists());
    refused(&["align", s(&a), s(&b), "-o", "/dev/null"], "-o /dev/null");
    let link = d.join("link.csv");
    std::os::unix::fs::symlink(&a, &link).unwrap();
    refused(&["align", s(&a), s(&b), "-o", s(&link)], "-o a symbolic link");
    assert_eq!(std::fs::read(&a).unwrap(), before, "the input is intact");
    // The same policy for every command (issue 19, item 1).
    refused(&["convert", s(&a), "-o", s(&a)], "convert -o = input");
    let out_dir = d.join("out");
    std::fs::create_dir_all(&out_dir).unwrap();
    let inside = out_dir.join("to_reference.csv");
    std::fs::copy(&a, &inside).unwrap();
    refused(
        &["sync", s(&inside), s(&b), "-o", s(&out_dir)],
        "sync -o over its input",
    );
    assert_eq!(std::fs::read(&inside).unwrap(), before);
    assert!(!out_dir.join("pairs").exists(), "nothing written");
    refused(
        &[
            "sync",
            s(&a),
            s(&b),
            "-o",
            s(&d.join("o2")),
            "--anchors-dir",
            s(&d.join("no_such_dir")),
        ],
        "sync --anchors-dir missing",
    );
    refused(&["sync", s(&a), s(&b), "-o", s(&a)], "sync -o a file");
    let report = out_dir.join("report.json");
    std::fs::copy(&a, &report).unwrap();
    refused(
        &["coach", "--master", s(&report), "--trainee", s(&b), "-o", s(&out_dir)],
        "coach -o over its input",
    );
    assert_eq!(std::fs::read(&report).unwrap(), before);
    let video = d.join("R.mp4");
    std::fs::write(&video, b"not really a video").unwrap();
    let path = d.join("P.csv");
    std::fs::write(&path, "frame_a,frame_b,cost\n0,0,0\n").unwrap();
    refused(
        &[
            "render",
            "--reference",
            s(&video),
            "--video",
            &format!("{}:{}", s(&video), s(&path)),
            "-o",
            s(&video),
        ],
        "render -o = the reference",
    );
    assert_eq!(std::fs::read(&video).unwrap(), b"not really a video");
}

/// Issue 36, item 5: every output is checked before any work (its folder, its extension), so a
/// command that fails leaves none of its outputs behind.
#[test]
fn outputs_are_checked_before_any_is_written() {
    let dir = tmp();
    let d = dir.path();
    let k = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../data/real/pose2sim_demo/keypoints");
    let (a, b) = (k.join("cam01.csv"), k.join("cam02.csv"));
    let refused = |args: &[&str], want: &str, left: &[&Path]| {
        let out = run(args);
        let e = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{}: {e}", args.join(" "));
        assert_eq!(e.trim().lines().count(), 1, "one line: {e}");
        assert!(e.contains(want), "{}: wanted '{want}' in: {e}", args.join(" "));
        for f in left {
            assert!(!f.exists(), "{}: left {} behind", args.join(" "), f.display());
        }
    };
    let (path, map) = (d.join("p.csv"), d.join("m.csv"));
    let wrong_plot = d.join("cost.txt");
    refused(
        &[
            "align",
            s(&a),
            s(&b),
            "-o",
            s(&path),
            "--mapping",
            s(&map),
            "--plot",
            s(&wrong_plot),
        ],
        "must end in .png or .svg",
        &[&path, &map, &wrong_plot],
    );
    let lost = d.join("no_such_folder");
    for (flag, file) in [
        ("-o", "p.csv"),
        ("--mapping", "m.csv"),
        ("--plot", "c.png"),
        ("--report", "r.json"),
    ] {
        let out = lost.join(file);
        let mut args = vec!["align", s(&a), s(&b)];
        if flag != "-o" {
            args.extend(["-o", s(&path)]);
        }
        args.extend([flag, s(&out)]);
        refused(&args, "does not exist", &[&path, &out]);
    }
    let gt = d.join("gt.csv");
    std::fs::write(&gt, "frame_a,frame_b_true\n0,0\n1,1\n").unwrap();
    std::fs::write(&path, "frame_a,frame_b,cost\n0,0,0\n1,1,0\n").unwrap();
    refused(
        &["score", s(&path), s(&gt), "--histogram", s(&d.join("h.txt"))],
        "must end in .png or .svg",
        &[&d.join("h.txt")],
    );
    refused(
        &["convert", s(&a), "-o", s(&lost.join("a.csv"))],
        "does not exist",
        &[&lost],
    );
    refused(
        &["eval", "--seeds", "1", "--json", s(&lost.join("all.json"))],
        "does not exist",
        &[&lost],
    );
    // sync: a mosaic that fails after the offsets are computed (its videos are shorter than the
    // tracks) leaves none of the offsets, pairs or mappings behind.
    let clip = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/pose/cam02_first10.mp4");
    let videos = format!("{},{}", s(&clip), s(&clip));
    let out = d.join("synced");
    refused(
        &["sync", s(&a), s(&b), "--videos", &videos, "-o", s(&out)],
        &format!(
            "{}: frame_a reaches 99",
            out.join("from_reference").join("cam02.csv").display()
        ),
        &[&out],
    );
    assert!(
        std::fs::read_dir(d)
            .unwrap()
            .all(|e| !e.unwrap().file_name().to_string_lossy().starts_with(".viewsync")),
        "no staging folder left"
    );
    // render: a strip in a folder that is missing fails before the mosaic is written.
    let video = d.join("R.mp4");
    std::fs::write(&video, b"not really a video").unwrap();
    let mosaic = d.join("synced.mp4");
    refused(
        &[
            "render",
            "--reference",
            s(&video),
            "--video",
            &format!("{}:{}", s(&video), s(&path)),
            "-o",
            s(&mosaic),
            "--strip",
            s(&lost.join("strip.png")),
        ],
        "does not exist",
        &[&mosaic, &lost],
    );
}

#[test]
fn standard_output_failures_are_errors_not_panics() {
    // Issue 19, item 2: a full device is a one-line error (exit 2), a reader that went away
    // (`| head -1`) ends the command quietly (exit 0); neither panics (exit 101).
    let dir = tmp();
    let full = std::fs::OpenOptions::new().write(true).open("/dev/full").unwrap();
    let out = bin()
        .args(["synth", "--frames", "20", "-o", s(&dir.path().join("a"))])
        .stdout(full)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("cannot write to standard output"), "{err}");
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    let mut child = bin()
        .args(["synth", "--frames", "20", "-o", s(&dir.path().join("b"))])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{err}");
    assert!(!err.contains("panicked"), "{err}");
}

#[test]
fn a_track_is_read_from_standard_input_as_dash() {
    // Issue 19, item 9: `-` (and /dev/stdin from a pipe) is standard input, not an empty file.
    use std::io::Write;
    let dir = tmp();
    let text = "frame,point,x,y\n0,a,1,2\n1,a,2,3\n2,a,4,4\n";
    for input in ["-", "/dev/stdin"] {
        let out_path = dir.path().join(format!("out{}.csv", input.len()));
        let mut child = bin()
            .args(["convert", input, "-o", s(&out_path)])
            .stdin(std::process::Stdio::piped())
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        child.stdin.take().unwrap().write_all(text.as_bytes()).unwrap();
        let out = child.wait_with_output().unwrap();
        assert_eq!(
            out.status.code(),
            Some(0),
            "{input}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        let back = std::fs::read_to_string(&out_path).unwrap();
        assert_eq!(back.lines().count(), 4, "{back}");
    }
}

/// Two people per frame as OpenPose folders, from generated views of a two-person motion:
/// `view_csv`'s points `<name>#0` (the dancer) and `<name>#1` (the same dance 20 frames later,
/// 1.3 m to the side). `order(frame)` lists the people in each frame's file.
fn to_openpose_two(view_csv: &Path, dir: &Path, order: &dyn Fn(i64) -> [usize; 2]) {
    use viewsync_io::pose::BODY_25;
    std::fs::create_dir_all(dir).unwrap();
    for (frame, pts) in points_by_frame(view_csv) {
        let person = |k: usize| {
            let kp: Vec<String> = BODY_25
                .iter()
                .map(|n| match pts.get(&format!("{n}#{k}")) {
                    Some((x, y)) if x.is_finite() => format!("{x},{y},0.9"),
                    _ => "0,0,0".to_string(),
                })
                .collect();
            format!(r#"{{"person_id":[-1],"pose_keypoints_2d":[{}]}}"#, kp.join(","))
        };
        let [p, q] = order(frame);
        let json = format!(r#"{{"version":1.3,"people":[{},{}]}}"#, person(p), person(q));
        std::fs::write(dir.join(format!("video_{frame:012}_keypoints.json")), json).unwrap();
    }
}

#[test]
fn sync_follows_the_same_person_in_every_camera_whatever_their_order() {
    // Three cameras of one event (truth: offset 0) with two people doing the same dance 20
    // frames apart: a camera that followed the other one would be 20 frames off. Camera 1
    // lists the second person first; camera 2 lists them in a different order on every frame.
    let d = tmp();
    let motion = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../data/motions/dance_a.csv");
    let text = std::fs::read_to_string(&motion).unwrap();
    let rows: Vec<Vec<&str>> = text.lines().skip(1).map(|l| l.split(',').collect()).collect();
    let last: i64 = rows.iter().map(|r| r[0].parse::<i64>().unwrap()).max().unwrap();
    let frames = 70i64;
    let mut both = String::from("frame,point,X,Y,Z\n");
    for f in 0..frames {
        for r in rows.iter().filter(|r| r[0].parse::<i64>().unwrap() == f) {
            both.push_str(&format!("{f},{}#0,{},{},{}\n", r[1], r[2], r[3], r[4]));
        }
        let g = (f + 20).min(last);
        for r in rows.iter().filter(|r| r[0].parse::<i64>().unwrap() == g) {
            let x: f64 = r[2].parse().unwrap();
            let y: f64 = r[3].parse().unwrap();
            both.push_str(&format!("{f},{}#1,{},{},{}\n", r[1], x + 1.3, y + 0.4, r[4]));
        }
    }
    let mpath = d.path().join("two.csv");
    std::fs::write(&mpath, both).unwrap();
    let mut cams = Vec::new();
    for c in 0..3 {
        let v = d.path().join(format!("v{c}"));
        synth(
            &v,
            &["--motion", s(&mpath), "--seed", &(40 + c).to_string(), "--noise", "1"],
        );
        let op = d.path().join(format!("op{c}"));
        let order = move |f: i64| match c {
            0 => [0, 1],
            1 => [1, 0],
            _ => {
                if (f * 7 + 3) % 5 < 2 {
                    [1, 0]
                } else {
                    [0, 1]
                }
            }
        };
        to_openpose_two(&v.join("A.csv"), &op, &order);
        cams.push(op);
    }
    let offsets = |out: &Path| -> Vec<(String, f64)> {
        std::fs::read_to_string(out.join("offsets.csv"))
            .unwrap()
            .lines()
            .skip(1)
            .map(|l| {
                let f: Vec<&str> = l.split(',').collect();
                (f[0].to_string(), f[1].parse().unwrap())
            })
            .collect()
    };
    let out = d.path().join("out");
    let r = run_ok(&["sync", s(&cams[0]), s(&cams[1]), s(&cams[2]), "-o", s(&out)]);
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(err.contains("viewsync: people: op1: person"), "{err}");
    let o = offsets(&out);
    assert_eq!(o.len(), 3, "{o:?}");
    assert!(
        o.iter().all(|(_, v)| v.abs() <= 1.0),
        "the same person everywhere: {o:?}\n{err}"
    );
    // Which one op1 followed, and the other one asked for: every camera follows them.
    let chosen = |err: &str, cam: &str| -> usize {
        let at = err.find(&format!("people: {cam}: person ")).unwrap() + format!("people: {cam}: person ").len();
        err[at..].split(' ').next().unwrap().parse().unwrap()
    };
    let k = chosen(&err, "op1");
    let out2 = d.path().join("out2");
    let other = format!("op1={}", 1 - k);
    let r = run_ok(&[
        "sync",
        s(&cams[0]),
        s(&cams[1]),
        s(&cams[2]),
        "--person",
        &other,
        "-o",
        s(&out2),
    ]);
    let err2 = String::from_utf8_lossy(&r.stderr);
    assert!(err2.contains("as asked"), "{err2}");
    assert_ne!(
        chosen(&err2, "op0"),
        chosen(&err, "op0"),
        "op0 follows the other person too: {err2}"
    );
    let o = offsets(&out2);
    assert!(o.iter().all(|(_, v)| v.abs() <= 1.0), "{o:?}\n{err2}");
    // A camera name that is not an input is refused.
    let out3 = d.path().join("out3");
    expect_bad(
        &["sync", s(&cams[0]), s(&cams[1]), "--person", "cam9=1", "-o", s(&out3)],
        &out3,
        &["no input is named 'cam9'"],
    );
}

#[test]
fn tracks_with_frame_times_are_aligned_and_synced_in_seconds() {
    // A at a variable frame rate, B dropping frames (2 % and a run of 10): both with `time`.
    let d = tmp();
    let dp = d.path();
    let motion = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../data/motions/getup_faceup.csv");
    let out = run_ok(&[
        "synth",
        "-o",
        s(dp),
        "--motion",
        s(&motion),
        "--affine",
        "--jitter",
        "0.2",
        "--drops",
        "0.02",
        "--drop-run",
        "10",
        "--seed",
        "3",
        "--noise",
        "1",
    ]);
    // "frame times: time_b = O + R · time_a (seconds; …)"
    let said = String::from_utf8_lossy(&out.stdout).to_string();
    let line = said.lines().find(|l| l.starts_with("frame times:")).expect(&said);
    let nums: Vec<f64> = line
        .split(|c: char| !(c.is_ascii_digit() || c == '.' || c == '-'))
        .filter_map(|w| w.parse().ok())
        .collect();
    let (to, tr) = (nums[0], nums[1]);
    let (a, b) = (dp.join("A.csv"), dp.join("B.csv"));
    assert!(std::fs::read_to_string(&a)
        .unwrap()
        .starts_with("frame,point,x,y,time\n"));
    let report = dp.join("r.json");
    run_ok(&[
        "align",
        s(&a),
        s(&b),
        "-o",
        s(&dp.join("p.csv")),
        "--report",
        s(&report),
    ]);
    let r: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    let (o, rs) = (
        r["offset_seconds"].as_f64().unwrap(),
        r["rate_seconds"].as_f64().unwrap(),
    );
    // At A's clock 60 s (inside the overlap), B's clock within a quarter frame at 50 fps or less.
    let t = 60.0;
    assert!(
        ((o + rs * t) - (to + tr * t)).abs() < 0.005,
        "{o} {rs} vs {to} {tr}: {r}"
    );
    assert_eq!(r["time_model"], "affine", "{r}");
    // sync: reference_time = offset_seconds + rate_seconds · time; B's is the inverse of A→B.
    let o_dir = dp.join("OUT");
    run_ok(&["sync", s(&a), s(&b), "-o", s(&o_dir)]);
    let text = std::fs::read_to_string(o_dir.join("offsets.csv")).unwrap();
    let rows: Vec<&str> = text.lines().collect();
    assert_eq!(rows[0], "name,offset_frames,rate,offset_seconds,confidence", "{text}");
    let f: Vec<f64> = rows[2].split(',').skip(1).map(|v| v.parse().unwrap()).collect();
    let sync: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(o_dir.join("sync.json")).unwrap()).unwrap();
    let rate_s = sync["offsets"][1]["rate_seconds"].as_f64().unwrap();
    let tb = to + tr * t;
    assert!(((f[2] + rate_s * tb) - t).abs() < 0.005, "{text}");
}

#[test]
fn frame_times_that_do_not_increase_are_refused_with_their_line() {
    let d = tmp();
    let dp = d.path();
    synth(dp, &["--seed", "3"]);
    let a = dp.join("A.csv");
    let bad = dp.join("T.csv");
    std::fs::write(&bad, "frame,x,y,time\n0,1,2,0.0\n1,2,3,0.033\n2,3,4,0.033\n").unwrap();
    let out = dp.join("out.csv");
    expect_bad(
        &["align", s(&bad), s(&a), "-o", s(&out)],
        &out,
        &["T.csv:4:", "time 0.033 s of frame 2 does not come after 0.033 s"],
    );
    std::fs::write(&bad, "frame,x,y,time\n0,1,2,0.5\n1,2,3,0.4\n").unwrap();
    expect_bad(
        &["align", s(&bad), s(&a), "-o", s(&out)],
        &out,
        &["T.csv:3:", "times must increase"],
    );
}

/// Frames of a video, by ffprobe (decoding every frame).
fn video_frames(path: &Path) -> usize {
    let out = Command::new("ffprobe")
        .args(["-v", "error", "-count_frames", "-select_streams", "v:0"])
        .args(["-show_entries", "stream=nb_read_frames", "-of", "csv=p=0"])
        .arg(path)
        .output()
        .expect("ffprobe runs");
    String::from_utf8_lossy(&out.stdout)
        .trim()
        .parse()
        .expect("a frame count")
}

#[test]
fn sync_exports_every_camera_on_one_frame_grid() {
    // Two generated cameras at 50 and 60 fps, B starting later: frame_b = o + r·frame_a.
    let d = tmp();
    let dp = d.path();
    let motion = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../data/motions/dance_a.csv");
    let said = run_ok(&[
        "synth",
        "-o",
        s(dp),
        "--motion",
        s(&motion),
        "--affine",
        "--video",
        "--seed",
        "1",
        "--noise",
        "0.5",
    ]);
    let said = String::from_utf8_lossy(&said.stdout).to_string();
    let line = said.lines().find(|l| l.starts_with("cameras at")).expect(&said);
    let nums: Vec<f64> = line
        .split(|c: char| !(c.is_ascii_digit() || c == '.' || c == '-'))
        .filter_map(|w| w.parse().ok())
        .collect();
    assert_eq!((nums[0], nums[1]), (50.0, 60.0), "{line}");
    let (o, r) = (nums[2], nums[3]);
    let anchors = dp.join("anchors");
    std::fs::create_dir(&anchors).unwrap();
    std::fs::copy(dp.join("anchors.csv"), anchors.join("A__B.csv")).unwrap();
    let (x, out) = (dp.join("X"), dp.join("OUT"));
    let videos = format!("{},{}", s(&dp.join("A.mp4")), s(&dp.join("B.mp4")));
    let sync_args = |export: &Path| -> Vec<String> {
        [
            "sync",
            s(&dp.join("A.csv")),
            s(&dp.join("B.csv")),
            "--videos",
            &videos,
            "--anchors-dir",
            s(&anchors),
            "--no-mosaic",
            "-o",
            s(&out),
            "--export",
            s(export),
        ]
        .iter()
        .map(|a| a.to_string())
        .collect()
    };
    let args = sync_args(&x);
    run_ok(&args.iter().map(String::as_str).collect::<Vec<_>>());
    let t: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(x.join("timeline.json")).unwrap()).unwrap();
    let n = t["frames"].as_u64().unwrap() as usize;
    assert_eq!(t["fps"], 50.0, "{t}");
    assert!(n > 40, "{t}");
    // Identical frame counts: the videos and the tracks on the grid.
    for name in ["A", "B"] {
        assert_eq!(video_frames(&x.join(format!("{name}.mp4"))), n, "{name}");
        let csv = std::fs::read_to_string(x.join(format!("{name}.csv"))).unwrap();
        assert!(csv.starts_with("frame,point,x,y,time\n"));
        assert_eq!(
            csv.lines().last().unwrap().split(',').next().unwrap(),
            (n - 1).to_string()
        );
    }
    // Frame k of B shows the frame nearest the truth at A's instant (A the reference, at its
    // own rate: common frame k is A's reference_start + k).
    let start = t["reference_start_frame"].as_f64().unwrap();
    let shown: Vec<f64> = t["cameras"]["B"]["shown_frames"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    let err: Vec<f64> = shown
        .iter()
        .enumerate()
        .map(|(k, &b)| (b - (o + r * (start + k as f64))).abs())
        .collect();
    let within = err.iter().filter(|&&e| e <= 0.5).count() as f64 / n as f64;
    assert!(err.iter().all(|&e| e <= 0.75) && within >= 0.9, "{err:?}");
    // Bad input: the export into an input folder, or over files it would write: refused,
    // nothing written.
    let before = std::fs::read_dir(dp).unwrap().count();
    let args = sync_args(&anchors);
    let bad = run(&args.iter().map(String::as_str).collect::<Vec<_>>());
    assert_eq!(bad.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&bad.stderr).contains("is also an input"),
        "{bad:?}"
    );
    let args = sync_args(&x);
    let bad = run(&args.iter().map(String::as_str).collect::<Vec<_>>());
    assert_eq!(bad.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&bad.stderr).contains("the export would overwrite it"),
        "{bad:?}"
    );
    assert_eq!(std::fs::read_dir(dp).unwrap().count(), before);
    assert_eq!(std::fs::read_dir(&anchors).unwrap().count(), 1);
}

#[test]
fn variable_frame_rate_videos_are_timed_by_their_presentation_times() {
    // Rendered cameras: A at a variable rate (±20 %), B dropping 2 % of its frames and a run of
    // 10, each frame at its capture time in the MP4; tracked, then aligned in time.
    let d = tmp();
    let dp = d.path();
    let motion = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../data/motions/dance_a.csv");
    let out = run_ok(&[
        "synth",
        "-o",
        s(dp),
        "--motion",
        s(&motion),
        "--affine",
        "--jitter",
        "0.2",
        "--drops",
        "0.02",
        "--drop-run",
        "10",
        "--video",
        "--seed",
        "1",
        "--noise",
        "0.5",
    ]);
    let said = String::from_utf8_lossy(&out.stdout).to_string();
    for view in ["A", "B"] {
        let hint = said
            .lines()
            .find_map(|l| l.strip_prefix(&format!("track {view} with: ")))
            .expect(&said);
        let mut args = vec!["track".to_string(), s(&dp.join(format!("{view}.mp4"))).to_string()];
        args.extend(hint.split(' ').map(String::from));
        args.extend(["-o".into(), s(&dp.join(format!("t{view}.csv"))).to_string()]);
        run_ok(&args.iter().map(String::as_str).collect::<Vec<_>>());
        // The tracked frames carry the container's times: the generated ones, from 0.
        let times = |p: &Path| -> Vec<f64> {
            let text = std::fs::read_to_string(p).unwrap();
            let mut v: Vec<f64> = Vec::new();
            for l in text.lines().skip(1) {
                let f: Vec<&str> = l.split(',').collect();
                let t: f64 = f[f.len() - 1].parse().unwrap();
                if v.last() != Some(&t) {
                    v.push(t);
                }
            }
            v
        };
        let (got, want) = (
            times(&dp.join(format!("t{view}.csv"))),
            times(&dp.join(format!("{view}.csv"))),
        );
        assert_eq!(got.len(), want.len(), "{view}");
        assert!(
            got.iter().zip(&want).all(|(g, w)| (g - (w - want[0])).abs() < 1e-4),
            "{view}"
        );
    }
    let m = dp.join("m.csv");
    run_ok(&[
        "align",
        s(&dp.join("tA.csv")),
        s(&dp.join("tB.csv")),
        "--anchors",
        s(&dp.join("anchors.csv")),
        "-o",
        s(&dp.join("p.csv")),
        "--mapping",
        s(&m),
    ]);
    // Within one frame of B in time (its frames' times, interpolated).
    let rows = |p: &Path| -> Vec<(i64, f64)> {
        std::fs::read_to_string(p)
            .unwrap()
            .lines()
            .skip(1)
            .map(|l| {
                let f: Vec<&str> = l.split(',').collect();
                (f[0].parse().unwrap(), f[1].parse().unwrap())
            })
            .collect()
    };
    let text = std::fs::read_to_string(dp.join("B.csv")).unwrap();
    let mut tb: Vec<f64> = Vec::new();
    for l in text.lines().skip(1) {
        let t: f64 = l.rsplit(',').next().unwrap().parse().unwrap();
        if tb.last() != Some(&t) {
            tb.push(t);
        }
    }
    let time_of = |x: f64| {
        let k = (x.floor().max(0.0) as usize).min(tb.len() - 2);
        tb[k] + (x - k as f64) * (tb[k + 1] - tb[k])
    };
    let mapping: std::collections::HashMap<i64, f64> = rows(&m).into_iter().collect();
    let truth = rows(&dp.join("gt.csv"));
    let within = truth
        .iter()
        .filter(|(a, b)| {
            mapping
                .get(a)
                .is_some_and(|&x| (time_of(x) - time_of(*b)).abs() * 60.0 <= 1.0)
        })
        .count() as f64
        / truth.len() as f64;
    assert!(within >= 0.98, "{within}");
}

/// A headless Chromium driven over WebDriver (chromedriver, installed by `scripts/setup.sh
/// chromium chromium-driver`): plain HTTP on loopback, no client library.
struct Browser {
    driver: std::process::Child,
    port: u16,
    session: String,
}

impl Browser {
    fn http(port: u16, method: &str, path: &str, body: &str) -> serde_json::Value {
        use std::io::{Read, Write};
        let mut s = std::net::TcpStream::connect(("127.0.0.1", port)).expect("chromedriver listens");
        write!(
            s,
            "{method} {path} HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nContent-Type: application/json\r\nContent-Length: {}\r\nConnection: close\r\n\r\n{body}",
            body.len()
        )
        .unwrap();
        // The headers, then Content-Length bytes (the driver may keep the connection open).
        s.set_read_timeout(Some(std::time::Duration::from_secs(60))).unwrap();
        let mut buf = Vec::new();
        let mut byte = [0u8; 1];
        while !buf.ends_with(b"\r\n\r\n") {
            if s.read(&mut byte).unwrap() == 0 {
                break;
            }
            buf.push(byte[0]);
        }
        let head = String::from_utf8_lossy(&buf).to_ascii_lowercase();
        let len: usize = head
            .lines()
            .find_map(|l| l.strip_prefix("content-length:"))
            .and_then(|v| v.trim().parse().ok())
            .unwrap_or(0);
        let mut body = vec![0u8; len];
        s.read_exact(&mut body).unwrap();
        serde_json::from_slice(&body).unwrap_or(serde_json::Value::Null)
    }

    fn start(profile: &Path) -> Browser {
        let port = std::net::TcpListener::bind("127.0.0.1:0")
            .unwrap()
            .local_addr()
            .unwrap()
            .port();
        let driver = Command::new("chromedriver")
            .arg(format!("--port={port}"))
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::null())
            .spawn()
            .expect("chromedriver not found: run `bash scripts/setup.sh chromium chromium-driver`");
        let t0 = std::time::Instant::now();
        while std::net::TcpStream::connect(("127.0.0.1", port)).is_err() {
            assert!(t0.elapsed().as_secs() < 20, "chromedriver did not start");
            std::thread::sleep(std::time::Duration::from_millis(50));
        }
        let caps = serde_json::json!({"capabilities": {"alwaysMatch": {"goog:chromeOptions": {
            "args": ["--headless", "--no-sandbox", "--disable-gpu", "--no-first-run",
                     "--disable-background-networking", format!("--user-data-dir={}", profile.display())]}}}});
        let r = Self::http(port, "POST", "/session", &caps.to_string());
        let session = r["value"]["sessionId"]
            .as_str()
            .unwrap_or_else(|| panic!("no session: {r}"))
            .to_string();
        Browser { driver, port, session }
    }

    fn go(&self, url: &str) {
        let body = serde_json::json!({ "url": url }).to_string();
        Self::http(self.port, "POST", &format!("/session/{}/url", self.session), &body);
    }

    fn eval(&self, script: &str) -> serde_json::Value {
        let body = serde_json::json!({"script": script, "args": []}).to_string();
        Self::http(
            self.port,
            "POST",
            &format!("/session/{}/execute/sync", self.session),
            &body,
        )["value"]
            .clone()
    }

    /// Waits until `script` returns a non-empty string.
    fn wait_for(&self, script: &str) -> String {
        let t0 = std::time::Instant::now();
        loop {
            if let Some(s) = self.eval(script).as_str().filter(|s| !s.is_empty()) {
                return s.to_string();
            }
            assert!(t0.elapsed().as_secs() < 30, "timed out waiting for {script}");
            std::thread::sleep(std::time::Duration::from_millis(50));
        }
    }
}

impl Drop for Browser {
    fn drop(&mut self) {
        Self::http(self.port, "DELETE", &format!("/session/{}", self.session), "");
        let _ = self.driver.kill();
        let _ = self.driver.wait();
    }
}

#[test]
fn the_player_seeks_every_camera_to_a_common_frame_and_a_nudge_moves_the_offsets() {
    // Two generated cameras at 50 and 60 fps, synced with their videos: OUT/player.html.
    let d = tmp();
    let dp = d.path();
    let motion = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../data/motions/dance_a.csv");
    run_ok(&[
        "synth",
        "-o",
        s(dp),
        "--motion",
        s(&motion),
        "--affine",
        "--video",
        "--seed",
        "1",
        "--noise",
        "0.5",
    ]);
    let anchors = dp.join("anchors");
    std::fs::create_dir(&anchors).unwrap();
    std::fs::copy(dp.join("anchors.csv"), anchors.join("A__B.csv")).unwrap();
    let out = dp.join("OUT");
    let videos = format!("{},{}", s(&dp.join("A.mp4")), s(&dp.join("B.mp4")));
    run_ok(&[
        "sync",
        s(&dp.join("A.csv")),
        s(&dp.join("B.csv")),
        "--videos",
        &videos,
        "--anchors-dir",
        s(&anchors),
        "--no-mosaic",
        "-o",
        s(&out),
    ]);
    let page = std::fs::read_to_string(out.join("player.html")).unwrap();
    for bad in ["src=\"http", "href=\"http", "<link", "<script src", "url(http"] {
        assert!(!page.contains(bad), "the player must not need the network: {bad}");
    }
    let data: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("player.json")).unwrap()).unwrap();
    let url = format!(
        "file://{}",
        std::fs::canonicalize(out.join("player.html")).unwrap().display()
    );
    let b = Browser::start(&dp.join("profile"));
    let n = data["frames"].as_u64().unwrap() as usize;
    for k in [0, 7, 23, 40, n - 1] {
        b.go(&format!("{url}#frame={k}"));
        let state: serde_json::Value = serde_json::from_str(&b.wait_for(&format!(
            "const s = document.getElementById('state').textContent; return s.includes('\"frame\":{k},') ? s : ''"
        )))
        .unwrap();
        for cam in data["cameras"].as_array().unwrap() {
            let name = cam["name"].as_str().unwrap();
            let f = cam["map"][k].as_f64().unwrap();
            let times: Vec<f64> = cam["times"]
                .as_array()
                .unwrap()
                .iter()
                .map(|t| t.as_f64().unwrap())
                .collect();
            let i = (f.floor() as usize).min(times.len() - 2);
            let want = times[i] + (f - i as f64) * (times[i + 1] - times[i]);
            let frame_s = times[1] - times[0];
            let got = &state["cameras"][name];
            assert_eq!(
                got["frame"].as_i64().unwrap(),
                f.round() as i64,
                "{name} at {k}: {state}"
            );
            let t = got["current_time"].as_f64().unwrap();
            assert!(
                (t - want).abs() <= 0.5 * frame_s + 0.002,
                "{name} at {k}: {t} vs {want}"
            );
        }
    }
    // A nudge of B by +1 frame moves its saved offset by −rate.
    let before = b.eval("return offsetsCsv()").as_str().unwrap().to_string();
    b.eval("document.querySelector('button[data-camera=\"B\"][data-nudge=\"1\"]').click(); return ''");
    let after = b.eval("return offsetsCsv()").as_str().unwrap().to_string();
    let row = |csv: &str| -> Vec<f64> {
        let l = csv.lines().find(|l| l.starts_with("B,")).unwrap();
        l.split(',').skip(1).map(|v| v.parse().unwrap()).collect()
    };
    let (x, y) = (row(&before), row(&after));
    assert!(((x[0] - y[0]) - x[1]).abs() < 1e-3, "{before} -> {after}");
    assert!(before.starts_with("name,offset_frames,rate,confidence\n"));
    // `viewsync view OUT/` writes the page again.
    std::fs::remove_file(out.join("player.html")).unwrap();
    run_ok(&["view", s(&out)]);
    let again = std::fs::read_to_string(out.join("player.html")).unwrap();
    // The same page (its numbers read back from player.json within their last bit).
    assert_eq!(
        again.len().abs_diff(page.len()) * 100 / page.len(),
        0,
        "{}",
        again.len()
    );
    assert!(again.contains("\"reference\":\"A\"") && again.contains("function fromHash()"));
}
