//! The time model on the real footage of the Pose2Sim demo (four synchronous cameras, raw
//! MediaPipe keypoints, copied into the repository's `data/real/pose2sim_demo`): partial
//! overlap, label swaps, no overlap.
use std::path::PathBuf;
use viewsync_pipeline::Warning;
use viewsync_pipeline::{AlignOptions, Aligner, Epipolar, Method, TimeModel};
use viewsync_types::Track;

/// The demo's track of camera `cam` (the bundled copy: the tests never skip for want of it).
fn demo(cam: &str) -> Track {
    let p =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(format!("../../data/real/pose2sim_demo/keypoints/{cam}.csv"));
    let text = std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    parse(&text).unwrap_or_else(|| panic!("{}: not a track CSV", p.display()))
}

/// A track CSV in long form (`frame,point,x,y[,confidence]`).
fn parse(text: &str) -> Option<Track> {
    let mut frames: Vec<i64> = Vec::new();
    let mut points: Vec<String> = Vec::new();
    let mut rows = Vec::new();
    for line in text.lines().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        let fr: i64 = f[0].parse().ok()?;
        if frames.last() != Some(&fr) {
            frames.push(fr);
        }
        if !points.iter().any(|p| p == f[1]) {
            points.push(f[1].to_string());
        }
        let v = |s: &str| s.parse::<f64>().unwrap_or(f64::NAN);
        rows.push((fr, f[1].to_string(), [v(f[2]), v(f[3])]));
    }
    let np = points.len();
    let mut coords = vec![[f64::NAN; 2]; frames.len() * np];
    for (fr, p, xy) in rows {
        let i = frames.iter().position(|&x| x == fr)?;
        coords[i * np + points.iter().position(|q| *q == p)?] = xy;
    }
    Track::new(frames, points, coords, None).ok()
}

/// Frames `lo..hi` of a track, renumbered from 0.
fn cut(t: &Track, lo: usize, hi: usize) -> Track {
    t.resample(&(lo..hi).collect::<Vec<_>>()).unwrap()
}

#[test]
fn partial_overlap_is_found_and_timed() {
    let (a, b) = (demo("cam01"), demo("cam04"));
    let k = 10;
    let (ca, cb) = (cut(&a, 0, 100 - k), cut(&b, k, 100));
    let out = Aligner::new(AlignOptions::default()).align(&ca, &cb, None).unwrap();
    assert_eq!(out.time_model(), TimeModel::Affine);
    let (o, r) = out.line.unwrap();
    assert!(
        (o + k as f64).abs() < 1.0 && (r - 1.0).abs() < 0.01,
        "offset {o} rate {r}"
    );
    // The path and the mapping cover only the overlap.
    assert!(out.overlap.0 .0 >= 8 && out.overlap.1 .0 <= 2, "{:?}", out.overlap);
    assert!(out.mapping.frame_a.len() < ca.len());
}

#[test]
fn swapped_labels_are_repaired() {
    let (a, b) = (demo("cam01"), demo("cam04"));
    // Swap left and right in B for 20 frames, as pose estimators do.
    let mut sw = b.clone();
    let np = sw.points.len();
    let pairs: Vec<(usize, usize)> = sw
        .points
        .iter()
        .enumerate()
        .filter_map(|(l, n)| {
            n.strip_prefix("left_")
                .and_then(|r| sw.point_index(&format!("right_{r}")).map(|q| (l, q)))
        })
        .collect();
    for f in 40..60 {
        for &(l, r) in &pairs {
            sw.coords.swap(f * np + l, f * np + r);
        }
    }
    let out = Aligner::new(AlignOptions::default()).align(&a, &sw, None).unwrap();
    let g = out.geometry.as_ref().unwrap();
    assert!(g.repaired >= 15, "repaired {}", g.repaired);
    let (o, _) = out.line.unwrap();
    assert!(o.abs() < 1.0, "offset {o}");
}

#[test]
fn a_view_that_sees_the_subject_for_five_frames_is_aligned_on_them() {
    // B sees the performer only in its first 5 frames (A's frames 0..=4), then loses them:
    // its span is those 5 frames (the empty rest is not part of the recording's motion), and
    // they are matched to A's, not refused for want of overlap.
    let a = demo("cam01");
    let mut b = a.clone();
    let np = b.points.len();
    for f in 5..b.len() {
        b.coords[f * np..(f + 1) * np].fill([f64::NAN; 2]);
    }
    let mut e = Epipolar::default();
    e.time = TimeModel::Affine;
    let out = Aligner::new(AlignOptions::with_method(Method::Epipolar(e)))
        .align(&a, &b, None)
        .unwrap();
    assert_eq!(out.shape.1, 5);
    assert_eq!(out.mapping.frame_a, vec![0, 1, 2, 3, 4]);
    assert!(
        out.mapping
            .frame_b
            .iter()
            .zip(0..)
            .all(|(t, k)| (t - k as f64).abs() < 0.5),
        "{:?}",
        out.mapping
    );
    // Five frames are little evidence, whatever the residuals: said, and weighed.
    assert!(
        out.warnings().contains(&Warning::FewFrames { timed: 5 }),
        "{:?}",
        out.warnings()
    );
    assert!(out.confidence() <= 0.25 + 1e-12, "{}", out.confidence());
}

#[test]
fn the_reported_timing_is_the_affine_fit_not_a_line_through_the_clamped_mapping() {
    let a = demo("cam01");
    // B is A from its third frame: frame_b = frame_a − 2, within the 3 frames of both ends
    // where the overlap is widened to the whole tracks, so the mapping is clamped at B's frame 0.
    let b = cut(&a, 2, a.len());
    let out = Aligner::new(AlignOptions::default()).align(&a, &b, None).unwrap();
    assert_eq!(out.time_model(), TimeModel::Affine);
    let t = out.geometry.as_ref().and_then(|g| g.time.clone()).unwrap();
    let (o, r) = out.line.unwrap();
    assert!(
        (o - t.offset).abs() < 1e-9 && (r - t.rate).abs() < 1e-9,
        "line {o} {r}, fit {t:?}"
    );
    assert!((o + 2.0).abs() < 0.05 && (r - 1.0).abs() < 1e-3, "offset {o} rate {r}");
    assert_eq!(out.mapping.frame_b[0], 0.0, "the mapping is clamped at B's first frame");
    assert!(out.report().offset_frames.is_some_and(|x| (x - o).abs() < 1e-12));
}

#[test]
fn a_low_confidence_names_its_cause() {
    // Two real cut pairs the affine fit times with a low confidence (cam03–cam04 with B's
    // first 20 frames cut, cam02–cam03 with A's first 30): the warning must say why, not only
    // that it is low.
    let cases = [("cam03", "cam04", 20_i64), ("cam02", "cam03", -30)];
    for (x, y, k) in cases {
        let (a, b) = (demo(x), demo(y));
        let c = k.unsigned_abs() as usize;
        let (ca, cb) = if k > 0 {
            (cut(&a, 0, 100 - c), cut(&b, c, 100))
        } else {
            (cut(&a, c, 100), cut(&b, 0, 100 - c))
        };
        let out = Aligner::new(AlignOptions::default()).align(&ca, &cb, None).unwrap();
        assert!(out.confidence() < 0.5, "{x}-{y} cut {k}: {}", out.confidence());
        let w = out.warnings();
        assert!(!w.is_empty(), "{x}-{y} cut {k}: no warning");
        assert!(
            w.iter().all(|s| !matches!(s, Warning::LowConfidence { .. })),
            "{x}-{y} cut {k}: a warning without a cause: {w:?}"
        );
    }
}

/// Frames of a track whose index modulo 6 is not 5: 50 fps from 60.
fn at_50_fps(t: &Track) -> Track {
    t.resample(&(0..t.len()).filter(|f| f % 6 != 5).collect::<Vec<_>>())
        .unwrap()
}

#[test]
fn the_wide_objective_chooses_among_the_other_frame_rates() {
    // cam03 at 50 fps against cam02 at 60: the robust objective put 48 fps (rate 0.8008) ahead
    // of 50 (0.8333), 1.509 against 1.543; the wide one orders them right.
    let (a, b) = (demo("cam02"), demo("cam03"));
    let out = Aligner::new(AlignOptions::default())
        .align(&a, &at_50_fps(&b), None)
        .unwrap();
    assert_eq!(out.time_model(), TimeModel::Affine);
    let (o, r) = out.line.unwrap();
    assert!((r / (5.0 / 6.0) - 1.0).abs() < 0.01, "rate {r}, offset {o}");
    assert!(o.abs() < 1.0, "offset {o}");
}

#[test]
fn frame_rates_given_settle_the_rate_a_short_clip_leaves_open() {
    // cam04 at 50 fps, starting 10 frames after cam02 at 60: B's index j shows frame
    // 10 + j + ⌊j/5⌋, so frame_b = (frame_a − 10)·5/6. Among the common frame rates the fit
    // takes 48 fps (rate 0.8008) for 50; its confidence must carry that doubt. With both
    // frame rates known, the rate is their ratio.
    let (a, b) = (cut(&demo("cam02"), 0, 90), at_50_fps(&cut(&demo("cam04"), 10, 100)));
    let truth = |i: f64| (i - 10.0) * 5.0 / 6.0;
    let aligner = Aligner::new(AlignOptions::default());
    let open = aligner.align(&a, &b, None).unwrap();
    let (o, r) = open.line.unwrap();
    if (r / (5.0 / 6.0) - 1.0).abs() > 0.01 {
        assert!(open.confidence() < 0.8, "rate {r} at confidence {}", open.confidence());
        assert!(
            open.warnings()
                .iter()
                .any(|w| matches!(w, Warning::RateUncertain { .. })),
            "rate {r}, offset {o}: {:?}",
            open.warnings()
        );
    }
    let (a, b) = (a.with_fps(60.0).unwrap(), b.with_fps(50.0).unwrap());
    let given = aligner.align(&a, &b, None).unwrap();
    assert_eq!(given.fps, [Some(60.0), Some(50.0)]);
    assert_eq!(given.time_model(), TimeModel::Affine);
    let (o, r) = given.line.unwrap();
    assert!((r / (5.0 / 6.0) - 1.0).abs() < 0.005, "rate {r}");
    assert!((o + r * 50.0 - truth(50.0)).abs() < 1.0, "offset {o}, rate {r}");
    let report = given.report();
    assert_eq!((report.fps_a, report.fps_b), (Some(60.0), Some(50.0)));
}

#[test]
fn a_warp_kept_on_thin_evidence_has_a_low_confidence() {
    // cam01–cam02 with B's first 30 frames cut: the warp on the 40-frame overlap strays more
    // than 3 frames from the affine line but fits only 1 % better, with residuals 1.6 times the
    // tracks' noise. The warp is wrong (7.5 % of frames within 1 frame); its confidence must
    // say so, and a warning why.
    let (a, b) = (demo("cam01"), demo("cam02"));
    let (ca, cb) = (cut(&a, 0, 70), cut(&b, 30, 100));
    let out = Aligner::new(AlignOptions::default()).align(&ca, &cb, None).unwrap();
    // The true overlap: A's frames 30..70 show B's 0..40.
    let right = (30..70)
        .filter(|&i| {
            let m = &out.mapping;
            m.frame_a
                .iter()
                .position(|&x| x == i as i64)
                .is_some_and(|k| (m.frame_b[k] - (i as f64 - 30.0)).abs() <= 1.0)
        })
        .count();
    // Whichever model wins, a timing mostly wrong must not be reported as likely right.
    assert!(
        right >= 30 || out.confidence() < 0.2,
        "{right} of 40 frames within 1 frame at confidence {}",
        out.confidence()
    );
    if out.time_model() == TimeModel::Warp && right < 30 {
        assert!(
            out.warnings()
                .iter()
                .any(|w| matches!(w, Warning::TimeModelUncertain { .. })),
            "{:?}",
            out.warnings()
        );
    }
}

#[test]
fn sync_keeps_every_rate_when_one_pair_takes_the_wrong_one() {
    // Four cameras starting at different frames, one at 50 fps, cam03 the reference. The pair
    // cam03–cam04 at 50 fps takes 48 fps (rate 0.8008 for 0.8333); the other two pairs with the
    // 50 fps camera have it right. A joint solution that weighed pairs by their offset at frame
    // 0 alone put the 50 fps camera's rate 1.4 % off and pulled the others' by 0.7 %.
    let tracks = vec![
        ("cam01".to_string(), demo("cam01")),
        ("cam02".to_string(), cut(&demo("cam02"), 10, 100)),
        ("cam03".to_string(), cut(&demo("cam03"), 4, 85)),
        ("cam04".to_string(), at_50_fps(&demo("cam04"))),
    ];
    let r = viewsync_pipeline::sync::sync(
        &tracks,
        2,
        &std::collections::HashMap::new(),
        &Aligner::new(AlignOptions::default()),
        &viewsync_pipeline::Silent,
    )
    .unwrap();
    let offsets = r.offsets.expect("every pair affine");
    // reference_frame = O + R·frame; cam04's frame j shows the original frame j + ⌊j/5⌋, on
    // the line 1.2·j − 0.4 within ±0.4.
    let truth = [(-4.0, 1.0), (6.0, 1.0), (0.0, 1.0), (-4.4, 1.2)];
    for (s, &(o, rate)) in truth.iter().enumerate() {
        let got = offsets.sequences[s];
        assert!(
            (got.rate / rate - 1.0).abs() < 0.005,
            "{}: rate {} (truth {rate})",
            tracks[s].0,
            got.rate
        );
        let mid = tracks[s].1.len() as f64 / 2.0;
        let err = (got.offset + got.rate * mid) - (o + rate * mid);
        assert!(err.abs() < 1.0, "{}: {err:+.2} frames at its middle", tracks[s].0);
    }
}
