//! The native half of the `viewsync` Python package: pyo3 classes holding the Rust values
//! (`Track`, `Alignment`, `SyncResult`, `CoachReport`, `Ranking`, with numpy arrays) and the
//! functions over `viewsync-pipeline` that the command line runs, with its defaults, checks and
//! messages; one Python exception class per kind of error, chosen here (`errors`). The Python
//! half (`python/viewsync/`) re-exports them with `viewsync.dask`. Every call releases the GIL
//! while it works and can be interrupted with Ctrl-C (the work is cancelled at its next check).
use pyo3::prelude::*;
use pyo3::types::PyTuple;
use std::collections::HashMap;
use std::path::Path;
use std::str::FromStr;
use viewsync_io::track::Gaps;
use viewsync_pipeline::{AlignOptions, Aligner, Anchors, Cancel, Method, Par, TimeModel, Track};

mod errors;
mod results;
mod track;

use errors::{err, io_err, pipeline_err, vision_err, Kind};
use results::{to_py, PyAlignment, PyCoachReport, PyRanking, PySyncResult};
use track::{gaps_of, path_arg, track_arg, PyTrack};

/// What the command line reads a track with for `method`: gaps kept for the default method,
/// filled up to its default `--max-gap` for the methods that need complete frames.
fn gaps_for(method: &Method) -> Gaps {
    if method.needs_complete_frames() {
        FILLED
    } else {
        Gaps::Keep
    }
}

/// Gaps as the command line's `coach` and `recognize` read them: filled up to `--max-gap`'s
/// default.
const FILLED: Gaps = Gaps::Fill {
    max_gap: viewsync_io::track::DEFAULT_MAX_GAP,
};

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
                    return Err(pyo3::exceptions::PyRuntimeError::new_err(
                        "the work stopped without a result",
                    ))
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
    let mut o = AlignOptions::from_str(method).map_err(|e| err(Kind::Input, format!("method '{method}': {e}")))?;
    match &mut o.method {
        Method::Epipolar(e) => {
            if let Some(t) = time {
                e.time = t
                    .parse::<TimeModel>()
                    .map_err(|e| err(Kind::Input, format!("time '{t}': use {}", e.expected)))?;
            }
            if let Some(f) = min_overlap {
                e.min_overlap = f;
            }
        }
        _ if time.is_some_and(|t| t != "auto") || min_overlap.is_some() => {
            return Err(err(Kind::Input, "time and min_overlap apply to method epipolar"));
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

/// A pose-file format by name (`None`: detected from the path).
fn pose_format(format: Option<&str>) -> PyResult<Option<viewsync_io::pose::PoseFormat>> {
    format
        .map(|f| {
            f.parse::<viewsync_io::pose::PoseFormat>()
                .map_err(|e| err(Kind::Input, format!("format '{f}': use {}", e.expected)))
        })
        .transpose()
}

/// A track read as the command line reads an input: a video's keypoints (the person asked
/// for, 0 the one doing the movement) or a file in any format, gaps kept or filled.
fn read(py: Python<'_>, path: &Path, format: Option<&str>, person: usize, gaps: Gaps) -> PyResult<Track> {
    if format.is_none() && viewsync_io::pose::is_video(path) {
        use viewsync_vision::pose::{estimate, PersonChoice, PoseParams};
        let params = PoseParams {
            person: if person == 0 {
                PersonChoice::Auto
            } else {
                PersonChoice::Rank(person)
            },
            ..PoseParams::default()
        };
        let mut track = run(py, |c| estimate(path, &params, c))?.map_err(vision_err)?.track;
        viewsync_io::track::apply_gaps(&mut track, &path.display().to_string(), gaps).map_err(io_err)?;
        return Ok(track);
    }
    let format = pose_format(format)?;
    let opts = viewsync_io::pose::PoseOptions {
        person,
        track: viewsync_io::track::TrackOptions { gaps },
        ..Default::default()
    };
    Ok(viewsync_io::pose::load_any(path, format, &opts).map_err(io_err)?.track)
}

/// Reads a track in any format the command line reads: track CSV (long or wide), an OpenPose
/// JSON folder, COCO keypoint JSON, a DeepLabCut CSV (``format`` detected from the path), or a
/// video (its body keypoints, as :func:`pose` finds them: the ``person`` asked for, 0 the one
/// doing the movement). Missing values stay missing, and skipped frame numbers become missing
/// frames; ``max_gap`` a number fills runs of at most that many frames and refuses longer ones
/// (what the command line does for the methods that need complete frames). :func:`align` and
/// :func:`sync` fill what their method needs, as the command line does.
#[pyfunction]
#[pyo3(signature = (path, format = None, person = 0, max_gap = None))]
fn read_track(
    py: Python<'_>,
    path: std::path::PathBuf,
    format: Option<&str>,
    person: usize,
    max_gap: Option<usize>,
) -> PyResult<PyTrack> {
    Ok(PyTrack {
        inner: read(py, &path, format, person, gaps_of(max_gap))?,
    })
}

/// Every person of an input, each a :class:`Track`: a video's people followed through the
/// clip (the one who moves most for their size first; needs the pose runtime), a multi-person
/// OpenPose folder's or COCO file's people linked across frames, a track file's one.
#[pyfunction]
#[pyo3(signature = (path, format = None, max_gap = None))]
fn read_people(
    py: Python<'_>,
    path: std::path::PathBuf,
    format: Option<&str>,
    max_gap: Option<usize>,
) -> PyResult<Vec<PyTrack>> {
    let gaps = gaps_of(max_gap);
    if format.is_none() && viewsync_io::pose::is_video(&path) {
        use viewsync_vision::pose::{estimate_all, PoseParams};
        let all = run(py, |c| estimate_all(&path, &PoseParams::default(), c))?.map_err(vision_err)?;
        return all
            .into_iter()
            .map(|o| {
                let mut track = o.track;
                viewsync_io::track::apply_gaps(&mut track, &path.display().to_string(), gaps).map_err(io_err)?;
                Ok(PyTrack { inner: track })
            })
            .collect();
    }
    let format = pose_format(format)?;
    let opts = viewsync_io::pose::PoseOptions {
        track: viewsync_io::track::TrackOptions { gaps },
        ..Default::default()
    };
    let people = viewsync_io::pose::load_people(&path, format, &opts).map_err(io_err)?;
    Ok(people.into_iter().map(|l| PyTrack { inner: l.track }).collect())
}

/// The names `sync` gives its inputs: a path's file stem, else ``seq<k>`` (from 1).
#[pyfunction]
fn default_names(items: Vec<Bound<'_, PyAny>>) -> Vec<String> {
    items.iter().enumerate().map(|(k, t)| default_name(t, k)).collect()
}

/// The name `sync` gives input `k`: a path's file stem, else ``seq<k+1>``.
fn default_name(t: &Bound<'_, PyAny>, k: usize) -> String {
    path_arg(t)
        .and_then(|p| p.file_stem().map(|s| s.to_string_lossy().into_owned()))
        .unwrap_or_else(|| format!("seq{}", k + 1))
}

/// Who is who across cameras (as ``viewsync sync`` does with several people): ``cameras`` a
/// list per camera of its people's tracks (as :func:`read_people` gives them). Each camera's
/// people are matched to those of the camera that sees the most by one geometry; the person
/// followed is the one who moves most. ``person``: an int for every camera, or ``{name: k}``.
/// Returns a dict with ``hub``, ``performer``, ``motion`` and per camera ``chosen`` (the index
/// followed), ``identity``, ``close`` (the runner-up fits nearly as well), ``forced``,
/// ``unmatched``, ``best`` and ``runner_up`` matchings (``score``, per-person ``slots``), and
/// ``tracks``: each camera's track of the person followed, and ``timing``: the tracks
/// ``viewsync sync`` times the cameras on (every person matched in several cameras side by
/// side, ``<point>@<identity>``, or the same as ``tracks`` when only the performer is matched),
/// both ready for :func:`sync`.
#[pyfunction]
#[pyo3(signature = (cameras, names = None, person = None, threads = None))]
fn identify(
    py: Python<'_>,
    cameras: Vec<Vec<Bound<'_, PyAny>>>,
    names: Option<Vec<String>>,
    person: Option<Bound<'_, PyAny>>,
    threads: Option<usize>,
) -> PyResult<PyObject> {
    use viewsync_pipeline::people::{identify, timing_tracks, Candidates};
    let names = names.unwrap_or_else(|| (1..=cameras.len()).map(|k| format!("cam{k}")).collect());
    if names.len() != cameras.len() {
        return Err(err(Kind::Input, "one name per camera"));
    }
    let overrides: Vec<Option<usize>> = match &person {
        None => vec![None; cameras.len()],
        Some(p) if p.extract::<usize>().is_ok() => vec![Some(p.extract::<usize>()?); cameras.len()],
        Some(p) => {
            let map: HashMap<String, usize> = p
                .extract()
                .map_err(|_| err(Kind::Input, "person: an int for every camera, or {name: k}"))?;
            let mut unknown: Vec<String> = map
                .keys()
                .filter(|n| !names.contains(n))
                .map(|n| format!("'{n}'"))
                .collect();
            unknown.sort();
            if !unknown.is_empty() {
                return Err(err(
                    Kind::Input,
                    format!(
                        "person: no camera is named {} (cameras: {})",
                        unknown.join(", "),
                        names.join(", ")
                    ),
                ));
            }
            names.iter().map(|n| map.get(n).copied()).collect()
        }
    };
    let al = aligner("epipolar", None, None, false, threads)?;
    let cams: Vec<Candidates> = cameras
        .iter()
        .zip(&names)
        .map(|(people, n)| {
            Ok(Candidates {
                name: n.clone(),
                people: people
                    .iter()
                    .map(|p| track_arg(py, p, gaps_for(&al.options().method)))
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
    let out = to_py(py, &json)?;
    let d = out.bind(py);
    let chosen: Vec<Option<PyTrack>> = ids
        .cameras
        .iter()
        .zip(&cams)
        .map(|(ch, cam)| {
            ch.chosen.map(|k| PyTrack {
                inner: cam.people[k].clone(),
            })
        })
        .collect();
    d.set_item("tracks", chosen.clone())?;
    match shared {
        Some(t) => d.set_item(
            "timing",
            t.tracks.into_iter().map(|inner| PyTrack { inner }).collect::<Vec<_>>(),
        )?,
        None => d.set_item("timing", chosen)?,
    }
    Ok(out)
}

/// Anchors as Python gives them: an anchors CSV path, or a ``(2, k, 2)`` array (points in A,
/// then in B).
fn anchors_arg(anchors: Option<&Bound<'_, PyAny>>) -> PyResult<Option<Anchors>> {
    let Some(a) = anchors.filter(|a| !a.is_none()) else {
        return Ok(None);
    };
    if let Some(path) = path_arg(a) {
        return viewsync_io::anchors::load_anchors(&path).map(Some).map_err(io_err);
    }
    let shape_error = || {
        err(
            Kind::Input,
            "anchors must have shape (2, k, 2): the points in A, then in B",
        )
    };
    let arr = numpy::PyArrayLikeDyn::<f64, numpy::AllowTypeChange>::extract_bound(a).map_err(|_| shape_error())?;
    let ro = numpy::PyArrayMethods::readonly(&**arr);
    let shape = ro.as_array().shape().to_vec();
    if shape.len() != 3 || shape[0] != 2 || shape[2] != 2 {
        return Err(shape_error());
    }
    let v: Vec<f64> = ro.as_array().iter().copied().collect();
    let pts = |s: &[f64]| -> Vec<[f64; 2]> { s.chunks_exact(2).map(|c| [c[0], c[1]]).collect() };
    let half = v.len() / 2;
    Anchors::new(pts(&v[..half]), pts(&v[half..]))
        .map(Some)
        .map_err(|e| err(Kind::Input, format!("anchors: {e}")))
}

/// Aligns track (or video, or file) ``b`` to ``a``.
///
/// - ``anchors``: ``(2, k, 2)`` array (points in A, then in B), an anchors CSV path, or None
///   (the default method needs none with several points per frame).
/// - ``method``: ``epipolar`` (default, the best measured), ``rank``, ``euclidean``, ``fmatrix``,
///   ``linear``, or any label of ``viewsync eval`` (``rank+eq6+pyr3seed``, ``epipolar+dtw``…).
/// - ``time``: ``auto`` (chooses by the evidence), ``affine`` (cameras filming one event: offset
///   and rate, partial overlap), ``warp`` (a free warp: different performances).
/// - ``min_overlap``: the shortest overlap accepted, fraction of the shorter track (default 1/3).
/// - ``subsequence``: the shorter track is an excerpt of the longer.
/// - ``threads``: cores to use (default all; more than the cores are not used).
///
/// The path is identical to ``viewsync align`` on the same files.
#[pyfunction]
#[pyo3(signature = (a, b, anchors = None, method = "epipolar", time = None, min_overlap = None, subsequence = false, threads = None))]
#[allow(clippy::too_many_arguments)]
fn align(
    py: Python<'_>,
    a: Bound<'_, PyAny>,
    b: Bound<'_, PyAny>,
    anchors: Option<Bound<'_, PyAny>>,
    method: &str,
    time: Option<&str>,
    min_overlap: Option<f64>,
    subsequence: bool,
    threads: Option<usize>,
) -> PyResult<PyAlignment> {
    let al = aligner(method, time, min_overlap, subsequence, threads)?;
    let gaps = gaps_for(&al.options().method);
    let (ta, tb) = (track_arg(py, &a, gaps)?, track_arg(py, &b, gaps)?);
    let an = anchors_arg(anchors.as_ref())?;
    // The anchors are checked for the method's camera model (`fmatrix+affine`: 4 suffice), as
    // the command line checks them: after the method is parsed.
    if let Some(an) = &an {
        viewsync_pipeline::check_anchors(an, al.options().camera)
            .map_err(|e| err(Kind::Geometry, format!("anchors: {e}")))?;
    }
    let out = run(py, |c| al.align_with(&ta, &tb, an.as_ref(), c))?.map_err(pipeline_err)?;
    Ok(PyAlignment::of(&out))
}

/// Tracks with their names (``default_names`` when not given).
fn named(
    py: Python<'_>,
    tracks: &[Bound<'_, PyAny>],
    names: Option<Vec<String>>,
    gaps: Gaps,
) -> PyResult<Vec<(String, Track)>> {
    let names = names.unwrap_or_else(|| default_names(tracks.to_vec()));
    if names.len() != tracks.len() {
        return Err(err(
            Kind::Input,
            format!("{} names for {} tracks", names.len(), tracks.len()),
        ));
    }
    tracks
        .iter()
        .zip(names)
        .map(|(t, n)| track_arg(py, t, gaps).map(|t| (n, t)))
        .collect()
}

/// N recordings onto one timeline (``viewsync sync``): a :class:`SyncResult`.
#[pyfunction]
#[pyo3(signature = (tracks, names = None, reference = 0, method = "epipolar", time = None, threads = None))]
fn sync(
    py: Python<'_>,
    tracks: Vec<Bound<'_, PyAny>>,
    names: Option<Vec<String>>,
    reference: usize,
    method: &str,
    time: Option<&str>,
    threads: Option<usize>,
) -> PyResult<PySyncResult> {
    let al = aligner(method, time, None, false, threads)?;
    let ts = named(py, &tracks, names, gaps_for(&al.options().method))?;
    let r = run(py, |c| {
        viewsync_pipeline::sync::sync(&ts, reference, &HashMap::new(), &al, c)
    })?
    .map_err(pipeline_err)?;
    Ok(PySyncResult {
        summary: r.summary(),
        pairs: r
            .pairs
            .iter()
            .map(|(a, b, out)| (r.names[*a].clone(), r.names[*b].clone(), PyAlignment::of(out)))
            .collect(),
    })
}

/// The timeline of N tracks from their pairs' alignments made elsewhere (``alignments[k]``
/// aligns ``tracks[i]`` to ``tracks[j]`` for ``pairs[k] == (i, j)``, ``i < j``, every pair once):
/// the :class:`SyncResult` :func:`sync` gives. :mod:`viewsync.dask` uses it to run one task per
/// pair.
#[pyfunction]
#[pyo3(signature = (tracks, pairs, alignments, names = None, reference = 0))]
fn timeline(
    py: Python<'_>,
    tracks: Vec<Bound<'_, PyAny>>,
    pairs: Vec<(usize, usize)>,
    alignments: Vec<PyRef<'_, PyAlignment>>,
    names: Option<Vec<String>>,
    reference: usize,
) -> PyResult<PySyncResult> {
    let ts = named(py, &tracks, names, Gaps::Keep)?;
    if pairs.len() != alignments.len() {
        return Err(err(
            Kind::Input,
            format!("{} pairs for {} alignments", pairs.len(), alignments.len()),
        ));
    }
    let mut timings = Vec::new();
    for (&(a, b), al) in pairs.iter().zip(&alignments) {
        if a >= b || b >= ts.len() {
            return Err(err(
                Kind::Input,
                format!("pair ({a}, {b}): i < j < {} needed", ts.len()),
            ));
        }
        timings.push((a, b, al.timing()?));
    }
    let t = viewsync_pipeline::sync::timeline(&ts, reference, &timings).map_err(pipeline_err)?;
    let names: Vec<String> = ts.iter().map(|(n, _)| n.clone()).collect();
    Ok(PySyncResult {
        summary: t.summary(&names),
        pairs: pairs
            .iter()
            .zip(&alignments)
            .map(|(&(a, b), al)| (names[a].clone(), names[b].clone(), (**al).clone()))
            .collect(),
    })
}

/// Recognition's method label, as `viewsync recognize` runs it (the Python constant
/// `RECOGNITION_METHOD`).
#[pyfunction]
fn recognition_method() -> String {
    viewsync_pipeline::recognize::recognition_options().label()
}

/// The ``top`` library entries nearest to ``query`` by view-invariant matching: a
/// :class:`Ranking` of ``(label, name, distance)``, nearest first. ``library`` holds ``(label,
/// track)`` or ``(label, name, track)`` items. Entries that cannot be aligned are skipped with a
/// warning. As ``viewsync recognize``: without ``method``, recognition's defaults
/// (:data:`RECOGNITION_METHOD`); with one, the time model and warp of recognition unless the
/// label sets them; coarse to fine for ``top=1`` (the same answer as ``exhaustive=True``,
/// faster).
#[pyfunction]
#[pyo3(signature = (library, query, top = 1, method = None, threads = None, exhaustive = false))]
fn recognize(
    py: Python<'_>,
    library: Vec<Bound<'_, PyTuple>>,
    query: Bound<'_, PyAny>,
    top: usize,
    method: Option<&str>,
    threads: Option<usize>,
    exhaustive: bool,
) -> PyResult<PyRanking> {
    use viewsync_pipeline::recognize::{rank_with, recognition_aligner, Entry, Given, Library, RankParams};
    let q = track_arg(py, &query, FILLED)?;
    let mut entries = Vec::new();
    for (k, item) in library.iter().enumerate() {
        let (label, name, t) = match item.len() {
            2 => {
                let t = item.get_item(1)?;
                (item.get_item(0)?.str()?.to_string(), default_name(&t, k), t)
            }
            3 => (
                item.get_item(0)?.str()?.to_string(),
                item.get_item(1)?.str()?.to_string(),
                item.get_item(2)?,
            ),
            n => {
                return Err(err(
                    Kind::Input,
                    format!("library entry {k}: (label, track) or (label, name, track), got {n} items"),
                ))
            }
        };
        entries.push(Entry {
            label,
            name,
            track: track_arg(py, &t, FILLED)?,
        });
    }
    let base = aligner(method.unwrap_or("epipolar"), None, None, false, threads)?;
    let given = Given {
        method: method.is_some(),
        ..Given::default()
    };
    let al = recognition_aligner(&base, given).map_err(pipeline_err)?;
    let lib = Library::new(entries);
    let params = RankParams::default().with_top(top.max(1)).with_prune(!exhaustive);
    let r = run(py, |c| rank_with(&q, &lib, &al, &params, c))?.map_err(pipeline_err)?;
    let e = lib.entries();
    let skipped: Vec<(String, String)> = r
        .skipped
        .iter()
        .map(|s| (e[s.entry].name.clone(), s.error.to_string()))
        .collect();
    let warn = py.get_type::<pyo3::exceptions::PyUserWarning>();
    for (name, why) in &skipped {
        let msg = std::ffi::CString::new(format!("library entry {name} skipped: {why}")).unwrap_or_default();
        PyErr::warn(py, &warn, &msg, 1)?;
    }
    Ok(PyRanking {
        ranked: r
            .ranked
            .iter()
            .take(top)
            .map(|&(k, d)| (e[k].label.clone(), e[k].name.clone(), d))
            .collect(),
        skipped,
        pruned: r.pruned.iter().map(|&(k, _)| e[k].name.clone()).collect(),
    })
}

/// Compares a trainee with a master (``viewsync coach``): a :class:`CoachReport` (pauses,
/// slower and faster segments, deviations, findings, per-point deviation).
#[pyfunction]
#[pyo3(signature = (master, trainee, fps = 30.0, anchors = None, threads = None))]
fn coach(
    py: Python<'_>,
    master: Bound<'_, PyAny>,
    trainee: Bound<'_, PyAny>,
    fps: f64,
    anchors: Option<Bound<'_, PyAny>>,
    threads: Option<usize>,
) -> PyResult<PyCoachReport> {
    let (m, t) = (track_arg(py, &master, FILLED)?, track_arg(py, &trainee, FILLED)?);
    let an = anchors_arg(anchors.as_ref())?;
    let al = aligner("epipolar", None, None, false, threads)?;
    let a = run(py, |_| viewsync_pipeline::coach::coach(&m, &t, an.as_ref(), &al, fps))?.map_err(pipeline_err)?;
    Ok(PyCoachReport {
        report: serde_json::to_value(&a.report).map_err(|e| err(Kind::Input, e.to_string()))?,
    })
}

/// Body keypoints of one person through a video (``viewsync pose``): 17 COCO names (33 with
/// ``all_landmarks``), the person present and moving most by default (``person=K`` for the
/// K-th of the ranking). Needs the pose runtime (``scripts/setup.sh`` installs it). The
/// keypoints are kept in the user's cache folder and read back by the next call (or command)
/// on the same video with the same options; ``cache=False`` computes them again.
#[pyfunction]
#[pyo3(signature = (video, person = None, every = 1, all_landmarks = false, min_visibility = 0.5, cache = true))]
fn pose(
    py: Python<'_>,
    video: std::path::PathBuf,
    person: Option<Bound<'_, PyAny>>,
    every: usize,
    all_landmarks: bool,
    min_visibility: f64,
    cache: bool,
) -> PyResult<PyTrack> {
    use viewsync_vision::pose::{estimate, CacheUse, PersonChoice, PoseParams};
    let person = match person {
        None => PersonChoice::Auto,
        Some(p) if p.extract::<String>().is_ok_and(|s| s == "auto") => PersonChoice::Auto,
        Some(p) => PersonChoice::Rank(
            p.extract::<usize>()
                .map_err(|_| err(Kind::Input, "person: 'auto' or a rank (1 = who moves most)"))?,
        ),
    };
    let params = PoseParams {
        person,
        every,
        all_landmarks,
        min_visibility,
        python: None,
        cache: if cache { CacheUse::Default } else { CacheUse::Off },
        workers: 0,
    };
    let out = run(py, |c| estimate(&video, &params, c))?.map_err(vision_err)?;
    Ok(PyTrack { inner: out.track })
}

/// The native module.
#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyTrack>()?;
    m.add_class::<PyAlignment>()?;
    m.add_class::<PySyncResult>()?;
    m.add_class::<PyCoachReport>()?;
    m.add_class::<PyRanking>()?;
    m.add_function(wrap_pyfunction!(read_track, m)?)?;
    m.add_function(wrap_pyfunction!(read_people, m)?)?;
    m.add_function(wrap_pyfunction!(default_names, m)?)?;
    m.add_function(wrap_pyfunction!(identify, m)?)?;
    m.add_function(wrap_pyfunction!(align, m)?)?;
    m.add_function(wrap_pyfunction!(sync, m)?)?;
    m.add_function(wrap_pyfunction!(timeline, m)?)?;
    m.add_function(wrap_pyfunction!(recognize, m)?)?;
    m.add_function(wrap_pyfunction!(recognition_method, m)?)?;
    m.add_function(wrap_pyfunction!(coach, m)?)?;
    m.add_function(wrap_pyfunction!(pose, m)?)?;
    m.add_function(wrap_pyfunction!(results::_alignment, m)?)?;
    m.add_function(wrap_pyfunction!(results::_sync_result, m)?)?;
    Ok(())
}
