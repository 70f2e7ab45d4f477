//! The native half of the `viewsync` Python package: thin functions over `viewsync-pipeline`
//! that take and give plain values (lists, bytes of little-endian `f64`, JSON text). The
//! Python half (`python/viewsync/`) turns them into numpy arrays, pandas frames, classes and
//! exceptions. Every call releases the GIL while it works and can be interrupted with Ctrl-C
//! (the work is cancelled at its next check).
use pyo3::exceptions::PyException;
use pyo3::prelude::*;
use pyo3::types::PyBytes;
use std::collections::HashMap;
use std::str::FromStr;
use viewsync_io::track::Gaps;
use viewsync_pipeline::{AlignOptions, Aligner, Cancel, Method, Par, TimeModel};
use viewsync_types::{Anchors, Track};

pyo3::create_exception!(
    _native,
    NativeError,
    PyException,
    "An error of the library: args are (kind, message)."
);

/// A track as it crosses the boundary: frames, point names, coordinates `(x, y)` per frame and
/// point as little-endian f64 bytes, optional confidences likewise, the frame rate if known.
type TrackParts<'py> = (
    Vec<i64>,
    Vec<String>,
    Bound<'py, PyBytes>,
    Option<Bound<'py, PyBytes>>,
    Option<f64>,
);
/// Anchors as they cross the boundary: the points in A and in B.
type AnchorParts = (Vec<[f64; 2]>, Vec<[f64; 2]>);
/// A track going back to Python (as [`TrackParts`]).
type TrackOut = (Vec<i64>, Vec<String>, Vec<u8>, Option<Vec<u8>>, Option<f64>);

fn f64s(b: &[u8]) -> PyResult<Vec<f64>> {
    if !b.len().is_multiple_of(8) {
        return Err(err(
            "input",
            "coordinate bytes are not a whole number of float64 values",
        ));
    }
    Ok(b.chunks_exact(8)
        .map(|c| f64::from_le_bytes(c.try_into().expect("8 bytes")))
        .collect())
}

fn bytes(v: impl IntoIterator<Item = f64>) -> Vec<u8> {
    v.into_iter().flat_map(|x| x.to_le_bytes()).collect()
}

fn err(kind: &str, message: impl Into<String>) -> PyErr {
    NativeError::new_err((kind.to_string(), message.into()))
}

/// The kind of a pipeline error, for the Python exception class.
fn pipeline_kind(e: &viewsync_pipeline::Error) -> &'static str {
    use viewsync_core::error::CoreError;
    use viewsync_pipeline::Error as E;
    match e {
        E::Cancelled | E::Core(CoreError::Cancelled) => "cancelled",
        E::Core(CoreError::NoOverlap { .. }) => "no_overlap",
        E::Core(CoreError::TooFewAnchors { .. } | CoreError::DegenerateAnchors(_)) => "geometry",
        E::Core(CoreError::InvalidOption(_) | CoreError::InvalidWindow(_) | CoreError::TooLarge(_)) => "input",
        E::Core(_) => "geometry",
        E::Pair { source, .. } => pipeline_kind(source),
        _ => "input",
    }
}

fn pipeline_err(e: viewsync_pipeline::Error) -> PyErr {
    err(pipeline_kind(&e), e.to_string())
}

fn vision_err(e: viewsync_vision::VisionError) -> PyErr {
    use viewsync_vision::VisionError as V;
    fn kind(e: &V) -> &'static str {
        match e {
            V::Video { source, .. } | V::Point { source, .. } => kind(source),
            V::Cancelled => "cancelled",
            V::Io(_) | V::Types(_) | V::Options { .. } | V::Input(_) => "input",
            V::Pipeline(p) => pipeline_kind(p),
            _ => "pose",
        }
    }
    err(kind(&e), e.to_string())
}

/// What the command line reads a track with for `method`: gaps kept for the default method,
/// filled up to its default `--max-gap` for the methods that need complete frames.
fn gaps_for(method: &viewsync_pipeline::Method) -> Gaps {
    if method.needs_complete_frames() {
        Gaps::Fill {
            max_gap: viewsync_io::track::DEFAULT_MAX_GAP,
        }
    } else {
        Gaps::Keep
    }
}

/// Gaps as the command line's `coach` and `recognize` read them: filled up to `--max-gap`'s
/// default.
const FILLED: Gaps = Gaps::Fill {
    max_gap: viewsync_io::track::DEFAULT_MAX_GAP,
};

/// `max_gap` as Python gives it: `None` keeps missing values (the default method's reading),
/// a number fills runs up to it.
fn gaps_of(max_gap: Option<usize>) -> Gaps {
    max_gap.map_or(Gaps::Keep, |max_gap| Gaps::Fill { max_gap })
}

fn to_track(p: &TrackParts<'_>, gaps: Gaps, what: &str) -> PyResult<Track> {
    let (frames, names, coords, conf, fps) = p;
    let c = f64s(coords.as_bytes())?;
    let coords: Vec<[f64; 2]> = c.chunks_exact(2).map(|v| [v[0], v[1]]).collect();
    let conf = conf.as_ref().map(|b| f64s(b.as_bytes())).transpose()?;
    let mut t =
        Track::new(frames.clone(), names.clone(), coords, conf).map_err(|e| err("input", format!("{what}: {e}")))?;
    if let Some(fps) = fps {
        t = t.with_fps(*fps).map_err(|e| err("input", format!("{what}: {e}")))?;
    }
    viewsync_io::track::apply_gaps(&mut t, what, gaps).map_err(|e| err("input", e.to_string()))?;
    Ok(t)
}

fn from_track(t: &Track) -> TrackOut {
    (
        t.frames.clone(),
        t.points.clone(),
        bytes(t.coords.iter().flat_map(|c| [c[0], c[1]])),
        t.confidence.as_ref().map(|c| bytes(c.iter().copied())),
        t.fps,
    )
}

/// Runs `work` off the GIL on a scoped thread; Ctrl-C (a pending signal) cancels it.
fn run<T: Send>(py: Python<'_>, work: impl FnOnce(&Cancel) -> T + Send) -> PyResult<T> {
    let cancel = Cancel::default();
    std::thread::scope(|s| {
        let (tx, rx) = std::sync::mpsc::channel();
        let c = &cancel;
        s.spawn(move || {
            let _ = tx.send(work(c));
        });
        let mut rx = rx;
        loop {
            // The receiver travels into the GIL-free closure and back (it is not `Sync`).
            let (got, back) = py.allow_threads(move || (rx.recv_timeout(std::time::Duration::from_millis(50)), rx));
            rx = back;
            match got {
                Ok(v) => return Ok(v),
                Err(std::sync::mpsc::RecvTimeoutError::Disconnected) => {
                    return Err(err("internal", "the work stopped without a result"))
                }
                Err(std::sync::mpsc::RecvTimeoutError::Timeout) => {
                    if let Err(e) = py.check_signals() {
                        cancel.cancel();
                        // Wait for the work to notice, then raise the signal's exception.
                        let _ = py.allow_threads(move || rx.recv());
                        return Err(e);
                    }
                }
            }
        }
    })
}

/// The aligner for a method label (`epipolar`, `rank+eq6`, … as `viewsync eval` writes them),
/// a time model, a minimum overlap, the excerpt switch and a thread count.
fn aligner(
    method: &str,
    time: Option<&str>,
    min_overlap: Option<f64>,
    subsequence: bool,
    threads: Option<usize>,
) -> PyResult<Aligner> {
    let mut o = AlignOptions::from_str(method).map_err(|e| err("input", format!("method '{method}': {e}")))?;
    match &mut o.method {
        Method::Epipolar(e) => {
            if let Some(t) = time {
                e.time = t
                    .parse::<TimeModel>()
                    .map_err(|e| err("input", format!("time '{t}': use {}", e.expected)))?;
            }
            if let Some(f) = min_overlap {
                e.min_overlap = f;
            }
        }
        _ if time.is_some_and(|t| t != "auto") || min_overlap.is_some() => {
            return Err(err("input", "time and min_overlap apply to method epipolar"));
        }
        _ => {}
    }
    o.subsequence = subsequence;
    Aligner::builder()
        .options(o)
        .par(Par::rayon(threads.unwrap_or(0)))
        .build()
        .map_err(pipeline_err)
}

/// A track from its parts: checked; gaps kept (`max_gap` None) or runs of at most `max_gap`
/// frames filled, as when a track CSV is read.
#[pyfunction]
#[pyo3(signature = (parts, max_gap = None))]
fn make_track(parts: TrackParts<'_>, max_gap: Option<usize>) -> PyResult<TrackOut> {
    Ok(from_track(&to_track(&parts, gaps_of(max_gap), "track")?))
}

/// A pose-file format by name (`None`: detected from the path).
fn pose_format(format: Option<&str>) -> PyResult<Option<viewsync_io::pose::PoseFormat>> {
    format
        .map(|f| {
            f.parse::<viewsync_io::pose::PoseFormat>()
                .map_err(|e| err("input", format!("format '{f}': use {}", e.expected)))
        })
        .transpose()
}

/// A track read from a file in any format the command line reads.
#[pyfunction]
#[pyo3(signature = (path, format = None, person = 0, max_gap = None))]
fn read_track(
    py: Python<'_>,
    path: std::path::PathBuf,
    format: Option<&str>,
    person: usize,
    max_gap: Option<usize>,
) -> PyResult<TrackOut> {
    let gaps = gaps_of(max_gap);
    // A video stands in for its keypoints, as on the command line: the person asked for (0, the
    // one doing the movement), gaps kept or filled up to `max_gap`.
    if format.is_none() && viewsync_io::pose::is_video(&path) {
        use viewsync_vision::pose::{estimate, PersonChoice, PoseParams};
        let params = PoseParams {
            person: if person == 0 {
                PersonChoice::Auto
            } else {
                PersonChoice::Rank(person)
            },
            ..PoseParams::default()
        };
        let mut track = run(py, |c| estimate(&path, &params, c))?.map_err(vision_err)?.track;
        viewsync_io::track::apply_gaps(&mut track, &path.display().to_string(), gaps)
            .map_err(|e| err("input", e.to_string()))?;
        return Ok(from_track(&track));
    }
    let format = pose_format(format)?;
    let opts = viewsync_io::pose::PoseOptions {
        person,
        track: viewsync_io::track::TrackOptions { gaps },
        ..Default::default()
    };
    let l = viewsync_io::pose::load_any(&path, format, &opts).map_err(|e| err("input", e.to_string()))?;
    Ok(from_track(&l.track))
}

/// Every person of an input, each a track (`viewsync sync` reads several-person inputs so): a
/// video's people as `pose --all-people` follows them (ranked, the one who moves most first), a
/// multi-person OpenPose or COCO file's people linked across frames, a track file's one.
#[pyfunction]
#[pyo3(signature = (path, format = None, max_gap = None))]
fn read_people(
    py: Python<'_>,
    path: std::path::PathBuf,
    format: Option<&str>,
    max_gap: Option<usize>,
) -> PyResult<Vec<TrackOut>> {
    let gaps = gaps_of(max_gap);
    if format.is_none() && viewsync_io::pose::is_video(&path) {
        use viewsync_vision::pose::{estimate_all, PoseParams};
        let all = run(py, |c| estimate_all(&path, &PoseParams::default(), c))?.map_err(vision_err)?;
        return all
            .into_iter()
            .map(|o| {
                let mut track = o.track;
                viewsync_io::track::apply_gaps(&mut track, &path.display().to_string(), gaps)
                    .map_err(|e| err("input", e.to_string()))?;
                Ok(from_track(&track))
            })
            .collect();
    }
    let format = pose_format(format)?;
    let opts = viewsync_io::pose::PoseOptions {
        track: viewsync_io::track::TrackOptions { gaps },
        ..Default::default()
    };
    let people = viewsync_io::pose::load_people(&path, format, &opts).map_err(|e| err("input", e.to_string()))?;
    Ok(people.iter().map(|l| from_track(&l.track)).collect())
}

/// Who is who across cameras (`viewsync sync` with several people): `cameras[c]` the tracks of
/// camera c's people, `overrides[c]` a person asked for. JSON: `hub`, `performer`, `motion`,
/// and per camera `chosen`, `identity`, `forced`, `unmatched`, `close`, and the kept and
/// runner-up matchings' `score` and per-person `slots`.
#[pyfunction]
#[pyo3(signature = (cameras, names, overrides, threads = None))]
fn identify(
    py: Python<'_>,
    cameras: Vec<Vec<TrackParts<'_>>>,
    names: Vec<String>,
    overrides: Vec<Option<usize>>,
    threads: Option<usize>,
) -> PyResult<(String, Option<Vec<TrackOut>>)> {
    use viewsync_pipeline::people::{identify, timing_tracks, Candidates};
    if names.len() != cameras.len() || overrides.len() != cameras.len() {
        return Err(err("input", "one name and one override (or None) per camera"));
    }
    let al = aligner("epipolar", None, None, false, threads)?;
    let cams: Vec<Candidates> = cameras
        .iter()
        .zip(&names)
        .map(|(people, n)| {
            Ok(Candidates {
                name: n.clone(),
                people: people
                    .iter()
                    .map(|p| to_track(p, gaps_for(&al.options().method), n))
                    .collect::<PyResult<_>>()?,
            })
        })
        .collect::<PyResult<_>>()?;
    let ids = run(py, |c| identify(&cams, &overrides, &al, c))?.map_err(pipeline_err)?;
    let shared = timing_tracks(&cams, &ids).map_err(pipeline_err)?;
    let matching = |m: &Option<viewsync_pipeline::people::MatchingScore>| {
        m.as_ref()
            .map(|m| serde_json::json!({"matching": m.matching, "score": m.score, "slots": m.slots}))
    };
    let json = serde_json::json!({
        "hub": ids.hub,
        "performer": ids.performer,
        "motion": ids.motion,
        "cameras": ids.cameras.iter().zip(&names).map(|(ch, n)| serde_json::json!({
            "name": n,
            "chosen": ch.chosen,
            "identity": ch.identity,
            "forced": ch.forced,
            "unmatched": ch.unmatched,
            "close": ch.is_close(),
            "best": matching(&ch.best),
            "runner_up": matching(&ch.runner_up),
        })).collect::<Vec<_>>(),
        "timing_identities": shared.as_ref().map(|t| t.identities.clone()),
    });
    Ok((
        json.to_string(),
        shared.map(|t| t.tracks.iter().map(from_track).collect()),
    ))
}

/// Writes a track CSV (long form), atomically.
#[pyfunction]
fn write_track(parts: TrackParts<'_>, path: std::path::PathBuf) -> PyResult<()> {
    let t = to_track(&parts, Gaps::Keep, "track")?;
    viewsync_io::track::write_track(&path, &t).map_err(|e| err("input", e.to_string()))
}

fn anchors_of(a: Option<AnchorParts>) -> PyResult<Option<Anchors>> {
    a.map(|(x, y)| Anchors::new(x, y).map_err(|e| err("input", format!("anchors: {e}"))))
        .transpose()
}

/// Anchors read from an anchors CSV: the points in A and in B.
#[pyfunction]
fn read_anchors(path: std::path::PathBuf) -> PyResult<AnchorParts> {
    let a = viewsync_io::anchors::load_anchors(&path).map_err(|e| err("input", e.to_string()))?;
    Ok((a.a.clone(), a.b.clone()))
}

/// Aligns B to A. Returns `(path [(i, j)], costs, mapping frames of A, mapping times of B,
/// report JSON)`.
#[pyfunction]
#[pyo3(signature = (a, b, anchors = None, method = "epipolar", time = None, min_overlap = None, subsequence = false, threads = None))]
#[allow(clippy::too_many_arguments, clippy::type_complexity)]
fn align(
    py: Python<'_>,
    a: TrackParts<'_>,
    b: TrackParts<'_>,
    anchors: Option<AnchorParts>,
    method: &str,
    time: Option<&str>,
    min_overlap: Option<f64>,
    subsequence: bool,
    threads: Option<usize>,
) -> PyResult<(Vec<(i64, i64)>, Vec<f64>, Vec<i64>, Vec<f64>, String)> {
    let al = aligner(method, time, min_overlap, subsequence, threads)?;
    let gaps = gaps_for(&al.options().method);
    let (ta, tb) = (to_track(&a, gaps, "A")?, to_track(&b, gaps, "B")?);
    let an = anchors_of(anchors)?;
    // The anchors are checked for the method's camera model (`fmatrix+affine`: 4 suffice), as
    // the command line checks them: after the method is parsed.
    if let Some(an) = &an {
        viewsync_pipeline::check_anchors(an, al.options().camera)
            .map_err(|e| err("geometry", format!("anchors: {e}")))?;
    }
    let out = run(py, |c| al.align_with(&ta, &tb, an.as_ref(), c))?.map_err(pipeline_err)?;
    let report = serde_json::to_string(&out.report()).map_err(|e| err("internal", e.to_string()))?;
    Ok((
        out.rows.iter().map(|r| (r.frame_a, r.frame_b)).collect(),
        out.rows.iter().map(|r| r.cost).collect(),
        out.mapping.frame_a.clone(),
        out.mapping.frame_b.clone(),
        report,
    ))
}

/// N tracks onto one timeline. Returns JSON: names, reference, to_reference rows, consistency
/// triples, offsets (when every pair is affine) and each pair's path.
#[pyfunction]
#[pyo3(signature = (tracks, names, reference = 0, method = "epipolar", time = None, threads = None))]
fn sync(
    py: Python<'_>,
    tracks: Vec<TrackParts<'_>>,
    names: Vec<String>,
    reference: usize,
    method: &str,
    time: Option<&str>,
    threads: Option<usize>,
) -> PyResult<String> {
    let al = aligner(method, time, None, false, threads)?;
    let ts = named_tracks(&tracks, &names, gaps_for(&al.options().method))?;
    let r = run(py, |c| {
        viewsync_pipeline::sync::sync(&ts, reference, &HashMap::new(), &al, c)
    })?
    .map_err(pipeline_err)?;
    let t = r.timeline();
    let mut json = timeline_json(&r.names, &t);
    json["pairs"] = r
        .pairs
        .iter()
        .map(|(a, b, out)| {
            serde_json::json!({
                "a": r.names[*a], "b": r.names[*b],
                "path": out.rows.iter().map(|x| (x.frame_a, x.frame_b)).collect::<Vec<_>>(),
                "report": out.report(),
            })
        })
        .collect();
    Ok(json.to_string())
}

/// One pair's timing as it crosses the boundary: `(a, b, time model, line, confidence,
/// mapping frames of A, mapping times of B)`.
type PairTimingParts = (usize, usize, String, Option<(f64, f64)>, f64, Vec<i64>, Vec<f64>);

/// Tracks with their names (one name per track).
fn named_tracks(tracks: &[TrackParts<'_>], names: &[String], gaps: Gaps) -> PyResult<Vec<(String, Track)>> {
    if names.len() != tracks.len() {
        return Err(err(
            "input",
            format!("{} names for {} tracks", names.len(), tracks.len()),
        ));
    }
    tracks
        .iter()
        .zip(names)
        .map(|(p, n)| to_track(p, gaps, n).map(|t| (n.clone(), t)))
        .collect()
}

/// The timeline of N tracks from the timings of their pairs aligned elsewhere (one task per
/// pair on a cluster): JSON as [`sync`] writes it, without the pairs.
#[pyfunction]
#[pyo3(signature = (tracks, names, pairs, reference = 0))]
fn timeline(
    tracks: Vec<TrackParts<'_>>,
    names: Vec<String>,
    pairs: Vec<PairTimingParts>,
    reference: usize,
) -> PyResult<String> {
    let ts = named_tracks(&tracks, &names, Gaps::Keep)?;
    let mut timings = Vec::new();
    for (a, b, model, line, confidence, fa, fb) in pairs {
        // A pair's timing is affine or a warp: `auto` is a request, not a result.
        let time_model = match model.parse::<TimeModel>() {
            Ok(m) if m != TimeModel::Auto => m,
            _ => return Err(err("input", format!("time model '{model}': affine or warp"))),
        };
        if fa.len() != fb.len() || a >= b || b >= ts.len() {
            return Err(err("input", format!("pair ({a}, {b}): a bad timing")));
        }
        let mapping = viewsync_types::Mapping {
            frame_a: fa,
            frame_b: fb,
        };
        timings.push((
            a,
            b,
            viewsync_pipeline::sync::PairTiming::new(time_model, line, confidence, mapping),
        ));
    }
    let t = viewsync_pipeline::sync::timeline(&ts, reference, &timings).map_err(pipeline_err)?;
    Ok(timeline_json(&names, &t).to_string())
}

fn timeline_json(names: &[String], t: &viewsync_pipeline::sync::Timeline) -> serde_json::Value {
    serde_json::json!({
        "names": names,
        "reference": t.reference,
        "inconsistent": t.misfits.iter().map(|m| &names[m.sequence]).collect::<Vec<_>>(),
        "to_reference": t.to_reference.iter().map(|(s, f, r)| (&names[*s], f, r)).collect::<Vec<_>>(),
        "consistency": t.consistency.iter().map(|x| serde_json::json!({
            "names": x.names, "frames": x.frames, "median_error": x.median_error,
            "mean_error": x.mean_error, "max_error": x.max_error,
        })).collect::<Vec<_>>(),
        "median_consistency": viewsync_core::stats::upper_median(
            &t.consistency.iter().map(|x| x.median_error).collect::<Vec<_>>()
        ).unwrap_or(0.0),
        "offsets": t.offsets.as_ref().map(|o| o.sequences.iter().enumerate().map(|(s, q)| serde_json::json!({
            "name": names[s], "offset_frames": q.offset, "rate": q.rate, "confidence": q.confidence,
        })).collect::<Vec<_>>()),
    })
}

/// Refuses a frame rate a track cannot have (`Track.with_fps`): the check `Track::set_fps` makes.
#[pyfunction]
fn check_fps(fps: f64) -> PyResult<()> {
    viewsync_types::track::check_fps(fps).map_err(|e| err("input", e.to_string()))
}

/// Recognition's method label, as `viewsync recognize` runs it (the Python constant
/// `RECOGNITION_METHOD`).
#[pyfunction]
fn recognition_method() -> String {
    viewsync_pipeline::recognize::recognition_options().label()
}

/// The library entries nearest to the query: `([(index, distance)], [(index, why skipped)])`.
/// As `viewsync recognize`: recognition's defaults where `method` is not given (a label given
/// keeps its own), coarse to fine unless `exhaustive` (or `top` above 1, which aligns every
/// entry in full).
#[pyfunction]
#[pyo3(signature = (library, query, method = None, top = 1, exhaustive = false, threads = None))]
#[allow(clippy::type_complexity, clippy::too_many_arguments)]
fn recognize(
    py: Python<'_>,
    library: Vec<(String, String, TrackParts<'_>)>,
    query: TrackParts<'_>,
    method: Option<&str>,
    top: usize,
    exhaustive: bool,
    threads: Option<usize>,
) -> PyResult<(Vec<(usize, f64)>, Vec<(usize, String)>)> {
    use viewsync_pipeline::recognize::{rank_with, recognition_aligner, Given, Library, RankParams};
    let q = to_track(&query, FILLED, "query")?;
    let lib: Vec<viewsync_pipeline::recognize::Entry> = library
        .iter()
        .map(|(label, name, p)| {
            to_track(p, FILLED, name).map(|track| viewsync_pipeline::recognize::Entry {
                label: label.clone(),
                name: name.clone(),
                track,
            })
        })
        .collect::<PyResult<_>>()?;
    let base = aligner(method.unwrap_or("epipolar"), None, None, false, threads)?;
    let given = Given {
        method: method.is_some(),
        ..Given::default()
    };
    let al = recognition_aligner(&base, given).map_err(pipeline_err)?;
    let lib = Library::new(lib);
    let params = RankParams::default().with_top(top.max(1)).with_prune(!exhaustive);
    let r = run(py, |c| rank_with(&q, &lib, &al, &params, c))?.map_err(pipeline_err)?;
    Ok((
        r.ranked,
        r.skipped.into_iter().map(|s| (s.entry, s.error.to_string())).collect(),
    ))
}

/// Coaching: the report (JSON, as `report.json`).
#[pyfunction]
#[pyo3(signature = (master, trainee, fps = 30.0, anchors = None, threads = None))]
fn coach(
    py: Python<'_>,
    master: TrackParts<'_>,
    trainee: TrackParts<'_>,
    fps: f64,
    anchors: Option<AnchorParts>,
    threads: Option<usize>,
) -> PyResult<String> {
    let (m, t) = (
        to_track(&master, FILLED, "master")?,
        to_track(&trainee, FILLED, "trainee")?,
    );
    let an = anchors_of(anchors)?;
    let al = aligner("epipolar", None, None, false, threads)?;
    let a = run(py, |_| viewsync_pipeline::coach::coach(&m, &t, an.as_ref(), &al, fps))?.map_err(pipeline_err)?;
    serde_json::to_string(&a.report).map_err(|e| err("internal", e.to_string()))
}

/// Body keypoints of one person through a video (`viewsync pose`).
#[pyfunction]
#[pyo3(signature = (video, person = None, every = 1, all_landmarks = false, min_visibility = 0.5))]
fn pose(
    py: Python<'_>,
    video: std::path::PathBuf,
    person: Option<usize>,
    every: usize,
    all_landmarks: bool,
    min_visibility: f64,
) -> PyResult<TrackOut> {
    use viewsync_vision::pose::{estimate, PersonChoice, PoseParams};
    let params = PoseParams {
        person: person.map_or(PersonChoice::Auto, PersonChoice::Rank),
        every,
        all_landmarks,
        min_visibility,
        python: None,
    };
    let out = run(py, |c| estimate(&video, &params, c))?.map_err(vision_err)?;
    Ok(from_track(&out.track))
}

/// The native module.
#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("NativeError", m.py().get_type::<NativeError>())?;
    m.add_function(wrap_pyfunction!(make_track, m)?)?;
    m.add_function(wrap_pyfunction!(read_track, m)?)?;
    m.add_function(wrap_pyfunction!(read_people, m)?)?;
    m.add_function(wrap_pyfunction!(identify, m)?)?;
    m.add_function(wrap_pyfunction!(write_track, m)?)?;
    m.add_function(wrap_pyfunction!(read_anchors, m)?)?;
    m.add_function(wrap_pyfunction!(align, m)?)?;
    m.add_function(wrap_pyfunction!(sync, m)?)?;
    m.add_function(wrap_pyfunction!(timeline, m)?)?;
    m.add_function(wrap_pyfunction!(recognize, m)?)?;
    m.add_function(wrap_pyfunction!(recognition_method, m)?)?;
    m.add_function(wrap_pyfunction!(check_fps, m)?)?;
    m.add_function(wrap_pyfunction!(coach, m)?)?;
    m.add_function(wrap_pyfunction!(pose, m)?)?;
    Ok(())
}
