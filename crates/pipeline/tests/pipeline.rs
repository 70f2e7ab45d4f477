//! The pipeline as a library, on generated cases: domain invariants, and failures matched by
//! their error kind (never by message text).
use std::collections::HashMap;
use viewsync_core::CoreError;
use viewsync_pipeline::coach::coach;
use viewsync_pipeline::recognize::{rank, rank_with, recognition_options, top_labels, Entry, Library, RankParams};
use viewsync_pipeline::sync::sync;
use viewsync_pipeline::Warning;
use viewsync_pipeline::{align, AlignOptions, Aligner, Cancel, Error, Method, Par, Silent};
use viewsync_synth::{synthesize, Source, SynthCase, SynthOptions, CURVE_FRAMES};
use viewsync_types::{Motion, Track};

fn motion() -> Motion {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../../data/motions/dance_a.csv");
    viewsync_io_free_motion(dir)
}

/// Reads a motion CSV `frame,point,X,Y,Z` without the io crate (the pipeline's tests must not
/// need it).
fn viewsync_io_free_motion(path: &str) -> Motion {
    let text = std::fs::read_to_string(path).unwrap();
    let mut points: Vec<String> = Vec::new();
    let mut rows: Vec<(usize, usize, [f64; 3])> = Vec::new();
    for line in text.lines().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        let p = match points.iter().position(|q| q == f[1]) {
            Some(k) => k,
            None => {
                points.push(f[1].to_string());
                points.len() - 1
            }
        };
        rows.push((
            f[0].parse().unwrap(),
            p,
            [f[2].parse().unwrap(), f[3].parse().unwrap(), f[4].parse().unwrap()],
        ));
    }
    let n = rows.iter().map(|r| r.0).max().unwrap() + 1;
    let mut xyz = vec![[0.0; 3]; n * points.len()];
    for (f, p, v) in rows {
        xyz[f * points.len() + p] = v;
    }
    Motion {
        n_frames: n,
        points,
        xyz,
    }
}

fn case(points: &[&str], seed: u64, noise: f64) -> SynthCase {
    let source = Source::Motion {
        motion: motion(),
        points: points.iter().map(|s| s.to_string()).collect(),
    };
    synthesize(&SynthOptions::new(source, seed, noise)).unwrap()
}

fn curve(seed: u64, noise: f64) -> SynthCase {
    synthesize(&SynthOptions::new(Source::Curve { frames: CURVE_FRAMES }, seed, noise)).unwrap()
}

fn within_1(out: &viewsync_pipeline::AlignOutput, c: &SynthCase) -> f64 {
    let ok = c
        .truth
        .frame_a
        .iter()
        .zip(&c.truth.frame_b)
        .filter(|(fa, tb)| {
            let k = out.mapping.frame_a.iter().position(|x| x == *fa);
            k.is_some_and(|k| (out.mapping.frame_b[k] - **tb).abs() <= 1.0)
        })
        .count();
    100.0 * ok as f64 / c.truth.frame_a.len() as f64
}

#[test]
fn self_alignment_is_the_diagonal() {
    // The same view twice: the Euclidean cost is zero exactly on the diagonal, which ties
    // prefer. (Geometric methods have no unique F for one view and are tested on two.)
    let c = curve(3, 0.0);
    for label in ["euclidean", "euclidean+band5", "euclidean+pyr3"] {
        let out = align(&c.a, &c.a, None, &label.parse().unwrap()).unwrap();
        assert!(out.alignment.path.iter().all(|&(i, j)| i == j), "{label}");
        assert_eq!(out.alignment.path.len(), c.a.len(), "{label}");
    }
}

#[test]
fn the_default_method_finds_a_known_warp_and_paths_are_monotone_and_spanning() {
    let c = case(
        &["head", "left_wrist", "right_wrist", "left_ankle", "right_ankle"],
        2,
        1.0,
    );
    let out = Aligner::new(AlignOptions::default())
        .align(&c.a, &c.b, Some(&c.anchors))
        .unwrap();
    let p = &out.alignment.path;
    assert_eq!(p[0], (0, 0));
    assert_eq!(*p.last().unwrap(), (c.a.len() - 1, c.b.len() - 1));
    assert!(p.windows(2).all(|w| {
        let (di, dj) = (w[1].0 - w[0].0, w[1].1 - w[0].1);
        di <= 1 && dj <= 1 && di + dj >= 1
    }));
    assert!(within_1(&out, &c) > 90.0, "{}", within_1(&out, &c));
    assert!(out.geometry.as_ref().unwrap().confidence > 0.0);
}

#[test]
fn threads_do_not_change_the_result() {
    let c = curve(5, 1.0);
    let seq = Aligner::new(AlignOptions::default())
        .align(&c.a, &c.b, Some(&c.anchors))
        .unwrap();
    let par = Aligner::new(AlignOptions::default())
        .with_par(Par::rayon(2))
        .align(&c.a, &c.b, Some(&c.anchors))
        .unwrap();
    assert_eq!(seq.rows, par.rows);
    assert_eq!(seq.mapping, par.mapping);
}

#[test]
fn failures_are_typed() {
    let c = curve(1, 0.5);
    // No anchors, one point: rank needs anchors, epipolar needs five points.
    let e = align(&c.a, &c.b, None, &"rank".parse().unwrap()).unwrap_err();
    assert!(
        matches!(
            e,
            Error::NeedsAnchors {
                method: "rank",
                min_points: Some(9),
                shared: 1
            }
        ),
        "{e:?}"
    );
    let e = align(&c.a, &c.b, None, &"fmatrix".parse().unwrap()).unwrap_err();
    assert!(matches!(e, Error::NeedsAnchors { min_points: None, .. }), "{e:?}");
    let e = align(&c.a, &c.b, None, &AlignOptions::default()).unwrap_err();
    assert!(
        matches!(e, Error::Core(CoreError::TooFewPoints { needed: 5, shared: 1 })),
        "{e:?}"
    );
    // No shared point name.
    let other = Track::new(c.b.frames.clone(), vec!["hand".into()], c.b.coords.clone(), None).unwrap();
    let e = align(&c.a, &other, Some(&c.anchors), &AlignOptions::default()).unwrap_err();
    assert!(matches!(e, Error::NoSharedPoints { .. }), "{e:?}");
    // Options the types cannot rule out.
    let e = align(&c.a, &c.b, Some(&c.anchors), &"rank+eq6+affine".parse().unwrap()).unwrap_err();
    assert!(
        matches!(
            e,
            Error::Options {
                option: "accumulate",
                ..
            }
        ),
        "{e:?}"
    );
    // Stabilising on a point the track does not have.
    let mut o = AlignOptions::default();
    o.stabilize = Some("pole".into());
    let e = align(&c.a, &c.b, Some(&c.anchors), &o).unwrap_err();
    assert!(
        matches!(
            e,
            Error::Point {
                option: "stabilize",
                ..
            }
        ),
        "{e:?}"
    );
    // Degenerate anchors.
    let mut an = c.anchors.clone();
    an.a[1] = an.a[0];
    an.b[1] = an.b[0];
    let e = align(&c.a, &c.b, Some(&an), &AlignOptions::default()).unwrap_err();
    assert!(matches!(e, Error::Core(CoreError::DegenerateAnchors(_))), "{e:?}");
    // No library message names a command-line flag.
    for e in [e, Error::options("band", "x")] {
        assert!(!e.to_string().contains("--"), "{e}");
    }
}

#[test]
fn a_cancelled_job_stops() {
    let c = curve(1, 0.5);
    let cancel = Cancel::default();
    cancel.cancel();
    let e = Aligner::new(AlignOptions::default())
        .align_with(&c.a, &c.b, Some(&c.anchors), &cancel)
        .unwrap_err();
    assert!(e.is_cancelled());
    let tracks = vec![("a".to_string(), c.a.clone()), ("b".to_string(), c.b.clone())];
    let e = sync(
        &tracks,
        0,
        &HashMap::new(),
        &Aligner::new(AlignOptions::default()),
        &cancel,
    )
    .unwrap_err();
    assert!(e.is_cancelled(), "{e:?}");
}

#[test]
fn sync_refuses_what_it_cannot_do_and_is_consistent() {
    let aligner = Aligner::new(AlignOptions::default());
    let views: Vec<SynthCase> = (0..3).map(|s| case(&[], 40 + s, 1.0)).collect();
    let one = vec![("a".to_string(), views[0].a.clone())];
    assert!(matches!(
        sync(&one, 0, &HashMap::new(), &aligner, &Silent),
        Err(Error::TooFew(_))
    ));
    let tracks: Vec<(String, Track)> = views
        .iter()
        .enumerate()
        .map(|(k, v)| (format!("v{k}"), v.b.clone()))
        .collect();
    assert!(matches!(
        sync(&tracks, 7, &HashMap::new(), &aligner, &Silent),
        Err(Error::Options {
            option: "reference",
            ..
        })
    ));
    // Two tracks of one name: refused here, for every front end (their outputs would collide).
    let mut twice = tracks.clone();
    twice[2].0 = "v0".to_string();
    assert!(matches!(
        sync(&twice, 0, &HashMap::new(), &aligner, &Silent),
        Err(Error::Options { option: "names", .. })
    ));
    let r = sync(&tracks, 0, &HashMap::new(), &aligner, &Silent).unwrap();
    assert_eq!(r.pairs.len(), 3);
    assert_eq!(r.consistency.len(), 1);
    assert!(r.median_consistency() < 1.0, "{}", r.median_consistency());
}

#[test]
fn recognition_reports_what_it_skipped() {
    let q = case(&[], 9, 1.0);
    let good = Entry {
        label: "dance".into(),
        name: "dance_view".into(),
        track: case(&[], 10, 1.0).b,
    };
    let bad = Entry {
        label: "other".into(),
        name: "no_shared_points".into(),
        track: Track::new(vec![0, 1, 2], vec!["tail".into()], vec![[0.0, 0.0]; 3], None).unwrap(),
    };
    let r = rank(&q.a, &[good, bad], &Aligner::new(AlignOptions::default()), &Silent).unwrap();
    assert_eq!(r.ranked.len(), 1);
    assert_eq!(r.skipped.len(), 1);
    assert_eq!(r.skipped[0].entry, 1);
    assert!(matches!(r.skipped[0].error, Error::NoSharedPoints { .. }));
}

fn clip(name: &str) -> Motion {
    viewsync_io_free_motion(&format!("{}/../../data/motions/{name}.csv", env!("CARGO_MANIFEST_DIR")))
}

/// Pruning by the coarse level keeps the exhaustive search's top labels and distances, and
/// aligns fewer entries in full.
#[test]
fn pruned_recognition_keeps_the_exhaustive_top_labels() {
    let view = |motion: &Motion, seed: u64| {
        let source = Source::Motion {
            motion: motion.clone(),
            points: Vec::new(),
        };
        synthesize(&SynthOptions::new(source, seed, 1.0)).unwrap().b
    };
    let mut entries = Vec::new();
    let mut queries = Vec::new();
    for (c, name) in ["dance_a", "jump", "punch"].iter().enumerate() {
        let m = clip(name);
        for v in 0..3 {
            entries.push(Entry {
                label: name.to_string(),
                name: format!("{name}{v}"),
                track: view(&m, 500 + 10 * c as u64 + v),
            });
        }
        queries.push((name.to_string(), view(&m, 600 + c as u64)));
    }
    let library = Library::new(entries.clone());
    let aligner = Aligner::new(recognition_options());
    let mut pruned_total = 0;
    for (label, q) in &queries {
        let all = rank(q, &entries, &aligner, &Silent).unwrap();
        for top in [1, 2] {
            let params = RankParams::default().with_top(top);
            let fast = rank_with(q, &library, &aligner, &params, &Silent).unwrap();
            assert_eq!(
                fast.ranked.len() + fast.pruned.len() + fast.skipped.len(),
                entries.len()
            );
            let (t_all, t_fast) = (
                top_labels(&all.ranked, &entries, top),
                top_labels(&fast.ranked, &entries, top),
            );
            assert_eq!(t_all, t_fast, "query {label}, top {top}");
            assert_eq!(&t_fast[0].0, label);
            pruned_total += fast.pruned.len();
        }
    }
    assert!(pruned_total > 0, "nothing pruned");
    // Leaving an entry out removes it from the ranking.
    let params = RankParams::default().with_top(1).with_exclude(Some(0));
    let r = rank_with(&entries[0].track, &library, &aligner, &params, &Silent).unwrap();
    assert!(r.ranked.iter().chain(&r.pruned).all(|&(k, _)| k != 0));
    assert_eq!(entries[r.ranked[0].0].label, "dance_a");
}

#[test]
fn coaching_needs_the_default_method() {
    let c = case(&[], 11, 1.0);
    let rank = Aligner::new(AlignOptions::with_method(Method::from_name("euclidean").unwrap()));
    assert!(matches!(
        coach(&c.a, &c.b, None, &rank, 30.0),
        Err(Error::Unsupported(_))
    ));
    let e = coach(&c.a, &c.b, None, &Aligner::new(AlignOptions::default()), 0.0).unwrap_err();
    assert!(matches!(e, Error::Options { option: "fps", .. }));
    // A 2-frame master is refused, not "paused for 3.3 s" (issue 19, item 7).
    let two = Track::new(
        c.a.frames[..2].to_vec(),
        c.a.points.clone(),
        c.a.coords[..2 * c.a.points.len()].to_vec(),
        None,
    )
    .unwrap();
    let e = coach(&two, &c.b, None, &Aligner::new(AlignOptions::default()), 30.0).unwrap_err();
    assert!(
        matches!(&e, Error::TooFew(m) if m.contains("master has 2 frame")),
        "{e}"
    );
}

#[test]
fn long_inputs_go_coarse_to_fine_with_a_spanning_monotone_path() {
    // 1,000 × 1,110 frames: above the whole-grid limit, so the pyramid, the windows and the
    // chunk-free search (fewer rows than the chunks') run; the result must stay accurate.
    let c = synthesize(&SynthOptions::new(Source::LongCurve { frames: 1000 }, 12, 0.5)).unwrap();
    let out = align(&c.a, &c.b, Some(&c.anchors), &AlignOptions::default()).unwrap();
    let g = out.geometry.as_ref().unwrap();
    assert!(g.coarse_levels >= 1, "levels {}", g.coarse_levels);
    assert!(out.summary().contains("coarse_to_fine_levels="), "{}", out.summary());
    assert_eq!(out.report().coarse_to_fine_levels, g.coarse_levels);
    let p = &out.alignment.path;
    assert_eq!(p[0], (0, 0));
    assert_eq!(*p.last().unwrap(), (c.a.frames.len() - 1, c.b.frames.len() - 1));
    for w in p.windows(2) {
        let (di, dj) = (w[1].0 - w[0].0, w[1].1 - w[0].1);
        assert!(di <= 1 && dj <= 1 && di + dj >= 1, "step {:?} → {:?}", w[0], w[1]);
    }
    let acc = within_1(&out, &c);
    assert!(acc >= 85.0, "{acc} % within 1 frame");
}

#[test]
fn a_long_anchor_free_recording_starts_from_its_head() {
    // 18 joints, no anchors, 1,100 frames of clips played in turn: long enough for the pyramid,
    // so the starting geometry comes from the first frames aligned, not from guessed warps.
    let clips: Vec<Motion> = ["jump", "kick", "punch", "dance_a", "walk"]
        .iter()
        .map(|c| viewsync_io_free_motion(&format!("{}/../../data/motions/{c}.csv", env!("CARGO_MANIFEST_DIR"))))
        .collect();
    let motion = viewsync_synth::long::chain(&clips, 1100).unwrap();
    let src = Source::Motion {
        motion,
        points: Vec::new(),
    };
    let c = synthesize(&SynthOptions::new(src, 2, 1.0)).unwrap();
    let opts: AlignOptions = "epipolar+time:warp".parse().unwrap();
    let out = align(&c.a, &c.b, None, &opts).unwrap();
    assert!(out.geometry.as_ref().unwrap().coarse_levels >= 1, "{}", out.summary());
    let acc = within_1(&out, &c);
    assert!(acc >= 90.0, "{acc} % within 1 frame");
}

/// Two cameras of one event, 200 ppm apart, long enough that `auto` searches the affine model
/// coarse to fine (more than 12,000 frames together); `cut`: B's camera stopped for that many
/// frames halfway (its file goes on at the next frame held), so no line times it.
fn long_event(cut: usize) -> (Track, Track, (f64, f64), viewsync_types::Mapping) {
    let clips: Vec<Motion> = ["jump", "kick", "punch", "dance_a", "walk", "run", "crawl"]
        .iter()
        .map(|c| viewsync_io_free_motion(&format!("{}/../../data/motions/{c}.csv", env!("CARGO_MANIFEST_DIR"))))
        .collect();
    let motion = viewsync_synth::long::performance(&clips, 8_500, 4).unwrap();
    let src = Source::Motion {
        motion,
        points: Vec::new(),
    };
    let c = synthesize(&SynthOptions {
        affine: true,
        rate: Some(1.0002),
        ..SynthOptions::new(src, 4, 1.0)
    })
    .unwrap();
    let b = if cut > 0 {
        let half = c.b.len() / 2;
        let (x, y) = (
            c.b.frames_between(0, half - 1),
            c.b.frames_between(half + cut, c.b.len() - 1),
        );
        let mut coords = x.coords.clone();
        coords.extend_from_slice(&y.coords);
        Track::new(
            (0..(x.len() + y.len()) as i64).collect(),
            c.b.points.clone(),
            coords,
            None,
        )
        .unwrap()
    } else {
        c.b.clone()
    };
    (c.a.clone(), b, c.affine.unwrap(), c.truth.clone())
}

#[test]
fn a_long_recording_of_one_event_is_timed_by_a_line_coarse_to_fine() {
    let (a, b, (offset, rate), truth) = long_event(0);
    assert!(
        a.len() + b.len() > viewsync_core::epipolar::AUTO_AFFINE_MAX_FRAMES,
        "{} + {}",
        a.len(),
        b.len()
    );
    let out = align(&a, &b, None, &AlignOptions::default()).unwrap();
    assert_eq!(
        out.time_model(),
        viewsync_core::epipolar::TimeModel::Affine,
        "{}",
        out.summary()
    );
    let reason = out.report().time_model_reason.unwrap_or_default();
    assert!(reason.contains("coarse to fine"), "{reason}");
    let (o, r) = out.line.unwrap();
    // Within a quarter frame at both ends of the true overlap, the drift included.
    for &i in [truth.frame_a[0], *truth.frame_a.last().unwrap()].iter() {
        let err = (o + r * i as f64) - (offset + rate * i as f64);
        assert!(
            err.abs() <= 0.25,
            "frame {i}: {err:+.3} frames (offset {o:.3} rate {r:.6}, truth {offset:.3} {rate:.6})"
        );
    }
    assert!((r - rate).abs() < 2e-5, "rate {r} against {rate}");
    assert!(out.confidence() > 0.9, "{}", out.summary());
}

#[test]
fn a_long_recording_that_no_line_times_gets_the_warp() {
    // B's camera stopped for 300 frames halfway: the pieces' offsets part by 300 frames.
    let (a, b, ..) = long_event(300);
    let out = align(&a, &b, None, &AlignOptions::default()).unwrap();
    assert_eq!(
        out.time_model(),
        viewsync_core::epipolar::TimeModel::Warp,
        "{}",
        out.summary()
    );
    let reason = out.report().time_model_reason.unwrap_or_default();
    assert!(reason.contains("stray"), "{reason}");
    assert!(
        out.warnings().iter().any(|w| matches!(w, Warning::NotAffine { .. })),
        "{:?}",
        out.warnings()
    );
}

/// How far B→A, inverted, is from A→B: the mean and largest difference (frames of B) over
/// A's frames of the sub-frame mappings.
fn asymmetry(ab: &viewsync_types::Mapping, ba: &viewsync_types::Mapping) -> (f64, f64) {
    // B→A maps frames of B to times of A; inverted by linear interpolation (it increases).
    let inv = |i: f64| -> f64 {
        let (xs, ys) = (&ba.frame_b, &ba.frame_a);
        let k = xs.partition_point(|&x| x < i);
        if k == 0 {
            return ys[0] as f64;
        }
        if k >= xs.len() {
            return *ys.last().unwrap() as f64;
        }
        let (x0, x1, y0, y1) = (xs[k - 1], xs[k], ys[k - 1] as f64, ys[k] as f64);
        if x1 == x0 {
            y0
        } else {
            y0 + (y1 - y0) * (i - x0) / (x1 - x0)
        }
    };
    let d: Vec<f64> = ab
        .frame_a
        .iter()
        .zip(&ab.frame_b)
        .map(|(&i, &t)| (t - inv(i as f64)).abs())
        .collect();
    (
        d.iter().sum::<f64>() / d.len() as f64,
        d.iter().cloned().fold(0.0, f64::max),
    )
}

/// A↔B symmetry (issue 19, item 10): the default method is not symmetric by construction (it
/// times each frame of A in B: A's points are sampled, B's interpolated, and the sub-frame
/// mapping is per frame of A), so B→A inverted differs from A→B by a fraction of a frame. The
/// bound is measured (docs/eval.md, "A↔B symmetry") and held here.
#[test]
fn the_default_method_is_symmetric_within_its_documented_bound() {
    let c = curve(3, 1.0);
    let swapped = viewsync_types::Anchors::new(c.anchors.b.clone(), c.anchors.a.clone()).unwrap();
    let ab = align(&c.a, &c.b, Some(&c.anchors), &AlignOptions::default()).unwrap();
    let ba = align(&c.b, &c.a, Some(&swapped), &AlignOptions::default()).unwrap();
    let (mean, max) = asymmetry(&ab.mapping, &ba.mapping);
    assert!(
        mean <= 0.5 && max <= 1.5,
        "one point: mean {mean:.3}, max {max:.3} frames"
    );
    let j = case(&[], 2, 1.0);
    let ab = align(&j.a, &j.b, None, &AlignOptions::default()).unwrap();
    let ba = align(&j.b, &j.a, None, &AlignOptions::default()).unwrap();
    let (mean, max) = asymmetry(&ab.mapping, &ba.mapping);
    assert!(
        mean <= 0.15 && max <= 1.0,
        "18 joints: mean {mean:.3}, max {max:.3} frames"
    );
}

/// Every coordinate of a track through `f` (missing values stay missing).
fn mapped(t: &Track, f: impl Fn([f64; 2]) -> [f64; 2]) -> Track {
    let mut t = t.clone();
    for c in t.coords.iter_mut() {
        *c = f(*c);
    }
    t
}

/// Both views and the anchors through `f`.
fn both_mapped(c: &SynthCase, f: impl Fn([f64; 2]) -> [f64; 2] + Copy) -> (Track, Track, viewsync_types::Anchors) {
    let an = viewsync_types::Anchors::new(
        c.anchors.a.iter().map(|&p| f(p)).collect(),
        c.anchors.b.iter().map(|&p| f(p)).collect(),
    )
    .unwrap();
    (mapped(&c.a, f), mapped(&c.b, f), an)
}

/// The largest difference of two mappings over the frames of A they share.
fn largest_difference(x: &viewsync_types::Mapping, y: &viewsync_types::Mapping) -> f64 {
    x.frame_a
        .iter()
        .zip(&x.frame_b)
        .filter_map(|(fa, tb)| {
            let k = y.frame_a.iter().position(|q| q == fa)?;
            Some((y.frame_b[k] - tb).abs())
        })
        .fold(0.0, f64::max)
}

/// Issue 19, item 4: the default method does not depend on the units of the coordinates. The
/// eval's scalings and translation of both views (coordinates in 0..1, in thousandths of a
/// pixel, …) give the same mapping to rounding, the noise scale in the new units, and F in them.
#[test]
fn the_default_method_does_not_depend_on_the_units() {
    let point = curve(5, 1.0);
    let joints = case(&[], 4, 2.0);
    for (name, c, anchors) in [("one point", &point, true), ("18 joints", &joints, false)] {
        let base = align(&c.a, &c.b, anchors.then_some(&c.anchors), &AlignOptions::default()).unwrap();
        let g0 = base.geometry.clone().unwrap();
        for (k, t) in [(1.0 / 640.0, 0.0), (1000.0, 0.0), (1e6, 0.0), (1.0, 1e6)] {
            let (a, b, an) = both_mapped(c, |p| [k * p[0] + t, k * p[1] + t]);
            let out = align(&a, &b, anchors.then_some(&an), &AlignOptions::default()).unwrap();
            let d = largest_difference(&base.mapping, &out.mapping);
            assert!(d < 1e-3, "{name}, ×{k} +{t}: mappings differ by {d} frames");
            assert_eq!(base.mapping.frame_a, out.mapping.frame_a, "{name}, ×{k} +{t}");
            let g = out.geometry.unwrap();
            assert!(
                (g.scale_px / (k * g0.scale_px) - 1.0).abs() < 1e-6,
                "{name}, ×{k} +{t}: noise {} against {}",
                g.scale_px,
                g0.scale_px
            );
            assert!((g.confidence - g0.confidence).abs() < 1e-6, "{name}, ×{k} +{t}");
            // F in the new units puts A's point as far (in the new units) from B's epipolar line.
            let (pa, pb) = (c.a.at(10, 0), c.b.at(10, 0));
            let h = |p: [f64; 2], s: f64, u: f64| nalgebra::Vector3::new(s * p[0] + u, s * p[1] + u, 1.0);
            let dist = |f: &nalgebra::Matrix3<f64>, a: nalgebra::Vector3<f64>, b: nalgebra::Vector3<f64>| {
                let l = f * b;
                a.dot(&l) / l[0].hypot(l[1])
            };
            let (d0, d1) = (
                dist(&g0.f, h(pa, 1.0, 0.0), h(pb, 1.0, 0.0)),
                dist(&g.f, h(pa, k, t), h(pb, k, t)),
            );
            assert!(
                (d1 / k - d0).abs() < 1e-6 * (1.0 + d0.abs()),
                "{name}, ×{k} +{t}: epipolar distance {} against {d0}",
                d1 / k
            );
        }
    }
}

/// A track with no scale (every point at one place) is refused, not aligned with confidence.
#[test]
fn a_track_without_a_scale_is_refused() {
    let c = case(&[], 1, 1.0);
    let still = mapped(&c.b, |_| [3.0, 4.0]);
    let e = align(&c.a, &still, None, &AlignOptions::default()).unwrap_err();
    assert!(matches!(e, Error::Units { track: "B", .. }), "{e}");
    let huge = mapped(&c.a, |p| [p[0] * 1e306, p[1] * 1e306]);
    let e = align(&huge, &c.b, None, &AlignOptions::default()).unwrap_err();
    assert!(matches!(e, Error::Units { track: "A", .. }), "{e}");
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig { cases: 4, failure_persistence: None, ..Default::default() })]

    /// The default method under a homography of one view: exactly the same for a similarity
    /// (the units taken out per view), within a few points of frames for a mild perspective
    /// (the noise is then no longer the same in every part of the image).
    #[test]
    fn a_homography_of_one_view_leaves_the_alignment(
        scale in 0.2f64..5.0,
        angle in -3.1f64..3.1,
        shift in -1000.0f64..1000.0,
        (p1, p2) in (-3e-4f64..3e-4, -3e-4f64..3e-4),
    ) {
        let c = case(&[], 6, 1.0);
        let base = align(&c.a, &c.b, None, &AlignOptions::default()).unwrap();
        let acc0 = within_1(&base, &c);
        let (s, co) = angle.sin_cos();
        let similarity = move |p: [f64; 2]| [scale * (co * p[0] - s * p[1]) + shift, scale * (s * p[0] + co * p[1]) - shift];
        let b = mapped(&c.b, similarity);
        let out = align(&c.a, &b, None, &AlignOptions::default()).unwrap();
        // The same to rounding, but for the median point: taken per coordinate, it turns with
        // the view only approximately, which moves the working pixels by a fraction of one.
        let d = largest_difference(&base.mapping, &out.mapping);
        let acc1 = within_1(&out, &c);
        proptest::prop_assert!(d < 0.25 && (acc1 - acc0).abs() <= 1.0, "similarity: mappings differ by {} frames, {:.1} % within 1 frame against {:.1} %", d, acc1, acc0);
        // A perspective about the image's centre (320, 240).
        let perspective = move |p: [f64; 2]| {
            let (x, y) = (p[0] - 320.0, p[1] - 240.0);
            let w = 1.0 + p1 * x + p2 * y;
            [x / w + 320.0, y / w + 240.0]
        };
        let b = mapped(&c.b, move |p| similarity(perspective(p)));
        let out = align(&c.a, &b, None, &AlignOptions::default()).unwrap();
        let acc = within_1(&out, &c);
        proptest::prop_assert!(acc >= acc0 - 3.0, "perspective: {:.1} % within 1 frame against {:.1} %", acc, acc0);
    }
}

/// `t` with every point missing at the frame indices in `blank`.
fn blanked(t: &Track, blank: impl Fn(usize) -> bool) -> Track {
    let np = t.points.len();
    let mut coords = t.coords.clone();
    for f in (0..t.len()).filter(|&f| blank(f)) {
        coords[f * np..(f + 1) * np].fill([f64::NAN; 2]);
    }
    Track::new(t.frames.clone(), t.points.clone(), coords, t.confidence.clone()).unwrap()
}

#[test]
fn leading_empty_frames_and_a_long_inner_gap_are_missing_observations() {
    // Cameras of one event, 18 joints, no anchors: B sees nothing for its first 12 frames and
    // loses the performer for 30 frames in the middle. The default method aligns what it sees;
    // the methods that need complete frames refuse, naming the option that fills gaps.
    let getup = viewsync_io_free_motion(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../data/motions/getup_faceup.csv"
    ));
    let source = Source::Motion {
        motion: getup,
        points: Vec::new(),
    };
    let c = synthesize(&SynthOptions {
        affine: true,
        ..SynthOptions::new(source, 4, 1.0)
    })
    .unwrap();
    let n = c.b.len();
    let b = blanked(&c.b, |f| f < 12 || (n / 2..n / 2 + 30).contains(&f));
    let out = Aligner::new(AlignOptions::default()).align(&c.a, &b, None).unwrap();
    assert_eq!(out.rows[0].frame_b, b.frames[12], "the empty head is not aligned");
    assert!(out
        .alignment
        .path
        .windows(2)
        .all(|w| w[1].0 - w[0].0 <= 1 && w[1].1 - w[0].1 <= 1));
    let gap = (b.frames[n / 2], b.frames[n / 2 + 29]);
    assert_eq!(out.unobserved[1], vec![gap]);
    assert!(out.unobserved[0].is_empty());
    assert_eq!(out.report().frames_unobserved.b, vec![[gap.0, gap.1]]);
    // Scored where B observes the motion: the frames of A mapped outside the gap.
    let (ok, all) = c
        .truth
        .frame_a
        .iter()
        .zip(&c.truth.frame_b)
        .filter(|(_, tb)| **tb >= b.frames[12] as f64 && !(gap.0 as f64..=gap.1 as f64).contains(*tb))
        .fold((0, 0), |(ok, all), (fa, tb)| {
            let k = out.mapping.frame_a.iter().position(|x| x == fa);
            let hit = k.is_some_and(|k| (out.mapping.frame_b[k] - tb).abs() <= 1.0);
            (ok + hit as usize, all + 1)
        });
    assert!(ok as f64 >= 0.95 * all as f64, "{ok} of {all} observed frames within 1");
    let rank: AlignOptions = "euclidean".parse().unwrap();
    match align(&c.a, &b, None, &rank) {
        Err(Error::Options { option: "max_gap", .. }) => {}
        other => panic!("{other:?}"),
    }
}

#[test]
fn a_rate_between_the_common_frame_rate_ratios_is_timed_affinely() {
    // Cameras of one event whose rate is no ratio of common frame rates (a phone's average
    // rate, a slowed clip): the affine model finds it, and auto keeps the line.
    let getup = viewsync_io_free_motion(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../data/motions/getup_faceup.csv"
    ));
    for seed in [2, 10] {
        let c = synthesize(&SynthOptions {
            affine: true,
            continuous_rate: true,
            rate: None,
            ..SynthOptions::new(
                Source::Motion {
                    motion: getup.clone(),
                    points: Vec::new(),
                },
                seed,
                1.0,
            )
        })
        .unwrap();
        let (o, r) = c.affine.unwrap();
        let common = [24.0, 25.0, 30.0, 50.0, 60.0]
            .iter()
            .flat_map(|a| [24.0, 25.0, 30.0, 50.0, 60.0].map(|b| b / a))
            .any(|q| (r / q - 1.0).abs() < 0.01);
        assert!(!common, "seed {seed}: rate {r} is a common ratio");
        let out = Aligner::new(AlignOptions::default()).align(&c.a, &c.b, None).unwrap();
        assert_eq!(
            out.time_model(),
            viewsync_pipeline::TimeModel::Affine,
            "seed {seed}: {}",
            out.summary()
        );
        let (eo, er) = out.line.unwrap();
        let mid = c.truth.frame_a[c.truth.frame_a.len() / 2] as f64;
        assert!((er / r - 1.0).abs() < 0.003, "seed {seed}: rate {er} for {r}");
        assert!(
            ((eo + er * mid) - (o + r * mid)).abs() < 0.25,
            "seed {seed}: offset {eo} for {o}"
        );
    }
}

#[test]
fn anchors_on_one_plane_are_said_and_held_at_a_low_confidence() {
    // The joints5 case's anchors replaced by points of the floor (one plane of the scene), 1 px
    // of noise: the geometry they give is degenerate, which is detected (not only when exact).
    let c = case(
        &["head", "left_wrist", "right_wrist", "left_ankle", "right_ankle"],
        3,
        1.0,
    );
    let m = motion();
    let floor: Vec<[f64; 3]> = (0..12)
        .map(|k| {
            let p = m.xyz[k];
            let (dx, dy) = ((k % 4) as f64 * 0.6 - 0.9, (k / 4) as f64 * 0.7 - 0.7);
            [p[0] + dx, p[1] + dy, c.scene.floor_z]
        })
        .collect();
    let jitter = |k: usize, d: usize| 0.7 * (((k * 7 + d * 3) % 5) as f64 - 2.0) / 2.0;
    let view = |v: usize| -> Vec<[f64; 2]> {
        floor
            .iter()
            .enumerate()
            .map(|(k, x)| {
                let p = c.scene.cameras[v].project(*x);
                [p[0] + jitter(k, 2 * v), p[1] + jitter(k, 2 * v + 1)]
            })
            .collect()
    };
    let planar = viewsync_types::Anchors::new(view(0), view(1)).unwrap();
    let aligner = Aligner::new(AlignOptions::default());
    let out = aligner.align(&c.a, &c.b, Some(&planar)).unwrap();
    assert!(
        out.warnings()
            .iter()
            .any(|w| matches!(w, Warning::CoplanarAnchors { .. })),
        "{:?}",
        out.warnings()
    );
    assert!(out.confidence() <= viewsync_pipeline::COPLANAR_CONFIDENCE);
    // The case's own anchors (through the whole scene's depth) are not.
    let out = aligner.align(&c.a, &c.b, Some(&c.anchors)).unwrap();
    assert!(
        !out.warnings()
            .iter()
            .any(|w| matches!(w, Warning::CoplanarAnchors { .. })),
        "{:?}",
        out.warnings()
    );
}

/// `tracks` synced onto the first with the default method.
fn sync_default(tracks: &[(String, Track)]) -> viewsync_pipeline::sync::SyncResult {
    sync(
        tracks,
        0,
        &HashMap::new(),
        &Aligner::new(AlignOptions::default()),
        &Silent,
    )
    .unwrap()
}

#[test]
fn a_generated_camera_of_another_performance_is_left_out_of_the_sync() {
    // Three generated cameras of one dance (A views of three cases: the clip's own timing) and
    // a fourth filming another performance (a jump): its pairs contradict the others', so the
    // sync names it and times the three without it.
    let jump = viewsync_io_free_motion(concat!(env!("CARGO_MANIFEST_DIR"), "/../../data/motions/jump.csv"));
    let other = synthesize(&SynthOptions::new(
        Source::Motion {
            motion: jump,
            points: Vec::new(),
        },
        7,
        1.0,
    ))
    .unwrap();
    let mut tracks: Vec<(String, Track)> = (0..3)
        .map(|s| (format!("dance{s}"), case(&[], 50 + s, 1.0).a))
        .collect();
    tracks.insert(1, ("jump".to_string(), other.a));
    let r = sync_default(&tracks);
    let names: Vec<&str> = r.misfits.iter().map(|m| r.names[m.sequence].as_str()).collect();
    assert_eq!(names, ["jump"], "{:?}", r.consistency);
    assert!(r.to_reference.iter().all(|(s, _, _)| *s != 1));
    assert!(r.median_consistency() < 1.0, "{}", r.median_consistency());
    // The same cameras without it: nothing left out.
    tracks.remove(1);
    let r = sync_default(&tracks);
    assert!(r.misfits.is_empty(), "{:?}", r.consistency);
}

/// Two people in three generated cameras of one event (the clip's own timing in each: truth
/// offset 0): the dance, and a jump 1.2 m to the side. Each camera's people as candidates,
/// listed in the order `orders[c]` (0 = the dancer). Returns the candidates.
fn two_people(orders: &[[usize; 2]]) -> Vec<viewsync_pipeline::people::Candidates> {
    let dance = motion();
    let jump = viewsync_io_free_motion(concat!(env!("CARGO_MANIFEST_DIR"), "/../../data/motions/jump.csv"));
    // Ten joints and 70 frames: enough for the geometry, quick in a test.
    let keep: Vec<usize> = [
        "head",
        "neck",
        "left_wrist",
        "right_wrist",
        "left_elbow",
        "right_elbow",
        "left_knee",
        "right_knee",
        "left_ankle",
        "right_ankle",
    ]
    .iter()
    .map(|n| dance.points.iter().position(|p| p == n).unwrap())
    .collect();
    let point_names: Vec<String> = keep.iter().map(|&p| dance.points[p].clone()).collect();
    let np = keep.len();
    let n = 70.min(dance.n_frames);
    let mut xyz = Vec::with_capacity(n * 2 * np);
    for f in 0..n {
        xyz.extend(keep.iter().map(|&p| dance.at(f, p)));
        xyz.extend(keep.iter().map(|&p| {
            let x = jump.at(f.min(jump.n_frames - 1), p);
            [x[0] + 1.2, x[1] + 0.3, x[2]]
        }));
    }
    let names: Vec<String> = (0..2)
        .flat_map(|k| point_names.iter().map(move |p| format!("{p}#{k}")))
        .collect();
    let both = Motion {
        n_frames: n,
        points: names,
        xyz,
    };
    orders
        .iter()
        .enumerate()
        .map(|(c, order)| {
            let source = Source::Motion {
                motion: both.clone(),
                points: Vec::new(),
            };
            let t = synthesize(&SynthOptions::new(source, 300 + c as u64, 1.0)).unwrap().a;
            let person = |k: usize| {
                let mut s = t.select_points(&(k * np..(k + 1) * np).collect::<Vec<_>>());
                s.points = point_names.clone();
                s
            };
            viewsync_pipeline::people::Candidates {
                name: format!("cam{c}"),
                people: order.iter().map(|&k| person(k)).collect(),
            }
        })
        .collect()
}

#[test]
fn shuffled_people_are_matched_across_cameras_by_the_geometry() {
    use viewsync_pipeline::people::{identify, performer_tracks, timing_tracks};
    // Camera 1 lists the jumper first.
    let orders = [[0, 1], [1, 0], [0, 1]];
    let cams = two_people(&orders);
    let aligner = Aligner::new(AlignOptions::default());
    let ids = identify(&cams, &[], &aligner, &Silent).unwrap();
    // Whoever is followed, it is the same person in every camera.
    let followed: Vec<usize> = ids
        .cameras
        .iter()
        .zip(&orders)
        .map(|(ch, order)| order[ch.chosen.expect("every camera sees both")])
        .collect();
    assert!(followed.iter().all(|&p| p == followed[0]), "{followed:?}");
    // Every camera's matching pairs the dancer with the dancer, the jumper with the jumper.
    for (c, ch) in ids.cameras.iter().enumerate() {
        let hub_order = orders[ids.hub];
        for (k, id) in ch.identity.iter().enumerate() {
            assert_eq!(orders[c][k], hub_order[id.unwrap()], "camera {c}: {:?}", ch.identity);
        }
        if c != ids.hub {
            let (b, r) = (ch.best.as_ref().unwrap(), ch.runner_up.as_ref().unwrap());
            assert!(
                r.score > 3.0 * b.score,
                "the wrong matching fits far worse: {b:?} {r:?}"
            );
            assert!(!ch.is_close());
        }
    }
    // The chosen tracks synchronise (truth: offset 0 everywhere).
    let tracks: Vec<(String, Track)> = performer_tracks(&cams, &ids)
        .into_iter()
        .zip(&cams)
        .map(|(t, c)| (c.name.clone(), t.unwrap().clone()))
        .collect();
    let r = sync_default(&tracks);
    assert!(r.misfits.is_empty());
    for (_, f, t) in &r.to_reference {
        assert!((*f as f64 - t).abs() <= 1.0, "frame {f} mapped to {t}");
    }
    // Both people are matched in every camera: both time the cameras, each under one name
    // whatever index a camera gives them.
    let timing = timing_tracks(&cams, &ids)
        .unwrap()
        .expect("both people matched everywhere");
    assert_eq!(timing.identities, vec![0, 1]);
    for (c, t) in timing.tracks.iter().enumerate() {
        assert_eq!(t.points.len(), 2 * cams[c].people[0].points.len(), "camera {c}");
        for (k, id) in ids.cameras[c].identity.iter().enumerate() {
            let p = t
                .point_index(&format!("{}@{}", cams[c].people[k].points[0], id.unwrap()))
                .unwrap();
            assert_eq!(t.at(3, p), cams[c].people[k].at(3, 0), "camera {c}, person {k}");
        }
    }
    let joint: Vec<(String, Track)> = cams.iter().map(|c| c.name.clone()).zip(timing.tracks).collect();
    let r = sync_default(&joint);
    assert!(r.misfits.is_empty());
    for (_, f, t) in &r.to_reference {
        assert!((*f as f64 - t).abs() <= 1.0, "frame {f} mapped to {t}");
    }
    // An override picks the other person in camera 2, and every camera follows them.
    let other = 1 - orders[2][ids.cameras[2].chosen.unwrap()];
    let k2 = orders[2].iter().position(|&p| p == other).unwrap();
    let forced = identify(&cams, &[None, None, Some(k2)], &aligner, &Silent).unwrap();
    for (c, ch) in forced.cameras.iter().enumerate() {
        assert_eq!(orders[c][ch.chosen.unwrap()], other, "camera {c}");
    }
    assert!(forced.cameras[2].forced);
    // Identities forced are not trusted for the timing: each camera's followed person alone.
    assert!(timing_tracks(&cams, &forced).unwrap().is_none());
    // A person asked for that a camera does not have is refused by kind.
    let e = identify(&cams, &[Some(5)], &aligner, &Silent).unwrap_err();
    assert!(matches!(e, Error::Options { option: "person", .. }), "{e}");
}

#[test]
fn a_copy_of_another_cameras_view_is_not_followed() {
    use viewsync_pipeline::people::{identify, Candidates};
    // Four cameras of the dancer; camera 0 also holds camera 1's image of the dancer pasted in,
    // smaller and 10 frames later. To any one camera pair the copy is the dancer seen by
    // another camera (camera 1, late); against camera 1 it is one homography (no evidence).
    let full = two_people(&[[0, 1], [0, 1], [0, 1], [0, 1]]);
    let source = &full[1].people[0];
    let np = source.points.len();
    let n = source.len();
    let coords: Vec<[f64; 2]> = (0..n)
        .flat_map(|f| {
            (0..np).map(move |p| {
                if f + 10 < n {
                    let x = source.at(f + 10, p);
                    [0.8 * x[0] + 300.0, 0.8 * x[1] + 20.0]
                } else {
                    [f64::NAN; 2]
                }
            })
        })
        .collect();
    let copy = Track::new(source.frames.clone(), source.points.clone(), coords, None).unwrap();
    let cams: Vec<Candidates> = full
        .iter()
        .enumerate()
        .map(|(c, cam)| Candidates {
            name: cam.name.clone(),
            people: if c == 0 {
                vec![copy.clone(), cam.people[0].clone()]
            } else {
                vec![cam.people[0].clone()]
            },
        })
        .collect();
    let ids = identify(&cams, &[], &Aligner::new(AlignOptions::default()), &Silent).unwrap();
    let chosen: Vec<Option<usize>> = ids.cameras.iter().map(|c| c.chosen).collect();
    assert_eq!(chosen, vec![Some(1), Some(0), Some(0), Some(0)], "{ids:?}");
    // Camera 1 against the copy: no evidence at all.
    let c1 = &ids.cameras[1];
    let copy_fit = [&c1.best, &c1.runner_up]
        .into_iter()
        .flatten()
        .find(|m| m.matching == vec![Some(ids.cameras[0].identity[0].unwrap())])
        .unwrap();
    assert!(copy_fit.score.is_infinite(), "{copy_fit:?}");
}

#[test]
fn a_warp_on_a_partial_overlap_covers_the_overlap_it_finds_itself() {
    // B shows half of A's kick through a non-linear warp (no anchors): `auto` takes the partial
    // overlap and the warp; the affine fit's overlap is the line's, and the warp on it matched
    // 78 % of the frames within 1 frame (its ends cut short). On its own overlap: all of them.
    let kick = viewsync_io_free_motion(concat!(env!("CARGO_MANIFEST_DIR"), "/../../data/motions/kick.csv"));
    let mut opts = SynthOptions::new(
        Source::Motion {
            motion: kick,
            points: Vec::new(),
        },
        3,
        1.0,
    );
    opts.excerpt = Some(0.5);
    let c = synthesize(&opts).unwrap();
    let out = Aligner::new(AlignOptions::default()).align(&c.a, &c.b, None).unwrap();
    let w = within_1(&out, &c);
    assert!(w >= 95.0, "{w:.1} % within 1 frame: {}", out.summary());
    // The mapping's ends are the truth's, within 2 frames.
    let inside: Vec<i64> = out
        .mapping
        .frame_a
        .iter()
        .zip(&out.mapping.frame_b)
        .filter(|(_, b)| b.is_finite())
        .map(|(a, _)| *a)
        .collect();
    let (t0, t1) = (c.truth.frame_a[0], *c.truth.frame_a.last().unwrap());
    assert!(
        (inside[0] - t0).abs() <= 2 && (inside[inside.len() - 1] - t1).abs() <= 2,
        "{inside:?} vs {t0}..{t1}"
    );
}

#[test]
fn a_figure_that_is_nobody_is_left_out_of_the_matching() {
    use viewsync_pipeline::people::{identify, Candidates};
    // Three cameras of a dancer and a jumper; camera 2 sees the dancer and, instead of the
    // jumper, a figure nobody else sees (as a pile of clothes the estimator takes for a
    // person, or someone beside this camera only): its own view of the dancer played backwards,
    // moved aside. Every matching that pairs the figure with someone fits badly; the one that
    // leaves it out is kept, and the figure is no one's identity.
    let full = two_people(&[[0, 1], [0, 1], [0, 1]]);
    let dancer = &full[2].people[0];
    let np = dancer.points.len();
    let n = dancer.len();
    let coords: Vec<[f64; 2]> = (0..n)
        .flat_map(|f| {
            (0..np).map(move |p| {
                let x = dancer.at(n - 1 - f, p);
                [0.9 * x[0] + 250.0, 0.9 * x[1] + 30.0]
            })
        })
        .collect();
    let figure = Track::new(dancer.frames.clone(), dancer.points.clone(), coords, None).unwrap();
    let cams: Vec<Candidates> = full
        .iter()
        .enumerate()
        .map(|(c, cam)| Candidates {
            name: cam.name.clone(),
            people: if c == 2 {
                vec![cam.people[0].clone(), figure.clone()]
            } else {
                cam.people.clone()
            },
        })
        .collect();
    let ids = identify(&cams, &[], &Aligner::new(AlignOptions::default()), &Silent).unwrap();
    let dancer_id = ids.cameras[ids.hub].identity[0].unwrap();
    let c2 = &ids.cameras[2];
    assert_eq!(c2.identity, vec![Some(dancer_id), None], "{ids:?}");
    // Camera 1 still matches both people.
    assert_eq!(ids.cameras[1].identity.iter().flatten().count(), 2, "{ids:?}");
}

/// A timed case: A at a variable frame rate (±20 %), B dropping 2 % of its frames and a run of
/// 10; every frame's error in time, B's nominal frames.
fn timed_case(seed: u64) -> SynthCase {
    synthesize(&SynthOptions {
        affine: true,
        timing: viewsync_synth::Timing {
            jitter: 0.2,
            drops: 0.02,
            drop_run: 10,
        },
        ..SynthOptions::new(
            Source::Motion {
                motion: motion(),
                points: Vec::new(),
            },
            seed,
            1.0,
        )
    })
    .unwrap()
}

fn time_errors(mapping: &viewsync_types::Mapping, c: &SynthCase) -> Vec<f64> {
    use viewsync_pipeline::timing::lerp;
    let frames: Vec<f64> = c.b.frames.iter().map(|&f| f as f64).collect();
    let times = c.b.times.as_deref().unwrap();
    let fps = c.b.time_base().unwrap().fps;
    c.truth
        .frame_a
        .iter()
        .zip(&c.truth.frame_b)
        .map(|(fa, &tb)| match mapping.frame_a.binary_search(fa) {
            Ok(k) => (lerp(&frames, times, mapping.frame_b[k]) - lerp(&frames, times, tb)).abs() * fps,
            Err(_) => f64::INFINITY,
        })
        .collect()
}

#[test]
fn frame_times_are_aligned_in_time_where_frame_numbers_are_off_by_the_drops() {
    // Seed 3: B's run of drops early in a short overlap (once read as 48 swapped frames).
    for seed in [1, 3] {
        timed_case_is_aligned_in_time(seed);
    }
}

fn timed_case_is_aligned_in_time(seed: u64) {
    let c = timed_case(seed);
    let aligner = Aligner::new(AlignOptions::default());
    let out = aligner.align(&c.a, &c.b, None).unwrap();
    let e = time_errors(&out.mapping, &c);
    let within = e.iter().filter(|&&x| x <= 1.0).count() as f64 / e.len() as f64;
    assert!(within >= 0.98, "seed {seed}: {within}: {}", out.summary());
    assert_eq!(
        out.time_model(),
        viewsync_pipeline::TimeModel::Affine,
        "{}",
        out.summary()
    );
    assert!(out.warnings().is_empty(), "{:?}", out.warnings());
    // The line in seconds: B's clock at A's first overlapping frame within a quarter frame.
    let ((o, r), (to, tr)) = (out.seconds.unwrap(), c.seconds.unwrap());
    let t = c.a.times.as_ref().unwrap()[c.truth.frame_a[0] as usize];
    let fps_b = c.b.time_base().unwrap().fps;
    assert!(
        ((o + r * t) - (to + tr * t)).abs() * fps_b < 0.25,
        "{o} {r} vs {to} {tr}"
    );
    // Path and mapping in the files' frame numbers, the path monotone in unit steps.
    assert!(out.rows.windows(2).all(|w| {
        let (da, db) = (w[1].frame_a - w[0].frame_a, w[1].frame_b - w[0].frame_b);
        matches!((da, db), (1, 0) | (0, 1) | (1, 1))
    }));
    assert!(out
        .mapping
        .frame_b
        .iter()
        .all(|&b| b >= 0.0 && b <= (c.b.len() - 1) as f64));
    // Frame numbers taken for time: off by the drops.
    let (mut a, mut b) = (c.a.clone(), c.b.clone());
    a.times = None;
    b.times = None;
    let plain = aligner.align(&a, &b, None).unwrap();
    let ep = time_errors(&plain.mapping, &c);
    let plain_within = ep.iter().filter(|&&x| x <= 1.0).count() as f64 / ep.len() as f64;
    assert!(plain_within < 0.95, "seed {seed}: {plain_within}");
}

#[test]
fn times_at_a_constant_rate_change_nothing_but_add_seconds() {
    // The same tracks with times k / 30 s from a clock at 12.5 s, and with the rate alone: the
    // alignment is the one of frame numbers, and the seconds follow from the clocks.
    let c = case(&[], 2, 1.0);
    let with_rate = |t: &Track| t.clone().with_fps(30.0).unwrap();
    let with_times = |t: &Track, t0: f64| {
        let times = t.frames.iter().map(|&f| t0 + f as f64 / 30.0).collect();
        t.clone().with_fps(30.0).unwrap().with_times(times).unwrap()
    };
    let aligner = Aligner::new(AlignOptions::default());
    let plain = aligner.align(&with_rate(&c.a), &with_rate(&c.b), None).unwrap();
    let timed = aligner
        .align(&with_times(&c.a, 12.5), &with_times(&c.b, 3.0), None)
        .unwrap();
    assert_eq!(plain.mapping, timed.mapping);
    assert_eq!(plain.rows, timed.rows);
    assert_eq!(plain.line, timed.line);
    let (o, r) = plain.line.unwrap();
    let (os, rs) = timed.seconds.unwrap();
    // time_b = 3 + frame_b / 30, frame_b = o + r·30·(time_a − 12.5).
    assert!((rs - r).abs() < 1e-12 && (os - (3.0 + (o - r * 30.0 * 12.5) / 30.0)).abs() < 1e-9);
    assert!(plain.seconds.is_some_and(|(po, _)| (po - o / 30.0).abs() < 1e-12));
}
