//! `viewsync sync … --export DIR`: every camera cut to the common span on one frame grid
//! (FORMATS.md, "Export"): `DIR/<name>.mp4` for videos, `DIR/<name>.csv` for every camera,
//! `DIR/<name>/` for OpenPose folders, `DIR/timeline.json`.
use anyhow::{bail, Context, Result};
use std::path::{Path, PathBuf};
use viewsync_io::track::write_track;
use viewsync_io::video::{Encoding, VideoReader, VideoWriter};
use viewsync_pipeline::export::{plan, track_on_grid, CameraPlan, ExportPlan};
use viewsync_pipeline::sync::SyncResult;
use viewsync_types::Track;

/// What a camera was given as.
pub enum Source {
    /// A video (its frames are exported).
    Video(PathBuf),
    /// An OpenPose folder (its files are renamed to the common frames).
    OpenPose(PathBuf),
    /// A track file alone.
    Track,
}

/// The files an export of these cameras writes, relative to DIR (checked before any work).
pub fn files(names: &[String], sources: &[Source]) -> Vec<PathBuf> {
    let mut out = vec![PathBuf::from("timeline.json")];
    for (name, src) in names.iter().zip(sources) {
        out.push(PathBuf::from(format!("{name}.csv")));
        if let Source::Video(_) = src {
            out.push(PathBuf::from(format!("{name}.mp4")));
        }
    }
    out
}

/// OpenPose's per-frame file name for common frame `k`.
fn openpose_name(name: &str, k: usize) -> String {
    format!("{name}_{k:012}_keypoints.json")
}

/// Writes the export of `result` into `dir` (a staging folder). Returns the plan and a line for
/// the summary.
pub fn write(
    dir: &Path,
    tracks: &[(String, Track)],
    sources: &[Source],
    result: &SyncResult,
    fps: Option<f64>,
    workers: usize,
) -> Result<(ExportPlan, String)> {
    let p = plan(tracks, result, fps)?;
    std::fs::create_dir_all(dir).with_context(|| format!("{}: cannot create folder", dir.display()))?;
    for c in &p.cameras {
        let (name, track) = &tracks[c.sequence];
        write_track(&dir.join(format!("{name}.csv")), &track_on_grid(track, c, p.fps)?)?;
        if let Source::OpenPose(folder) = &sources[c.sequence] {
            rename_openpose(folder, &dir.join(name), name, c)?;
        }
    }
    // Videos side by side, each decoded once.
    let videos: Vec<(&CameraPlan, &Path)> = p
        .cameras
        .iter()
        .filter_map(|c| match &sources[c.sequence] {
            Source::Video(v) => Some((c, v.as_path())),
            _ => None,
        })
        .collect();
    let bar = crate::progress::Progress::new(Some("{bar:40} {pos}/{len} exported frames {elapsed} ({eta} left)"));
    let done = std::sync::atomic::AtomicUsize::new(0);
    let total = videos.len() * p.frames;
    let results = crate::args::side_by_side(videos.len(), workers, |i| {
        let (c, v) = videos[i];
        let out = dir.join(format!("{}.mp4", tracks[c.sequence].0));
        retime_video(v, &out, &c.nearest(), p.fps, &|| {
            let k = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
            bar.set(k, total);
        })
    });
    bar.finish();
    results.into_iter().collect::<Result<Vec<()>>>()?;
    write_timeline(&dir.join("timeline.json"), tracks, result, &p)?;
    let span = p.frames as f64 / p.fps;
    let line = format!(
        "exported {} frames at {:.3} fps ({span:.2} s, the span every camera covers) for {} cameras{}",
        p.frames,
        p.fps,
        p.cameras.len(),
        if videos.is_empty() {
            String::new()
        } else {
            format!(
                "; {} videos re-encoded (H.264, a frame-accurate cut needs it: a stream copy cuts at key frames only)",
                videos.len()
            )
        }
    );
    Ok((p, line))
}

/// Decodes `video` once and writes, for every common frame, its frame `wanted[k]` (non-
/// decreasing), at `fps`.
fn retime_video(video: &Path, out: &Path, wanted: &[i64], fps: f64, tick: &(dyn Fn() + Sync)) -> Result<()> {
    let mut reader = VideoReader::open(video)?;
    let (w, h) = (reader.info().width, reader.info().height);
    let mut writer = VideoWriter::create_with(out, w, h, fps, Encoding::Balanced)?;
    let mut index: i64 = -1;
    let mut frame = None;
    for &want in wanted {
        while index < want {
            match reader.next_frame()? {
                Some(f) => {
                    frame = Some(f);
                    index += 1;
                }
                None => bail!(
                    "{}: the video ends at frame {index}, before frame {want} its track has",
                    video.display()
                ),
            }
        }
        writer.write(frame.as_ref().expect("a frame was read"))?;
        tick();
    }
    writer.finish()?;
    Ok(())
}

/// `folder`'s `*_keypoints.json` copied as `out/<name>_<k>_keypoints.json`, the nearest frame
/// of each common frame `k` (a frame the folder lacks: no people).
fn rename_openpose(folder: &Path, out: &Path, name: &str, c: &CameraPlan) -> Result<()> {
    let files = viewsync_io::pose::openpose_files(folder)?;
    std::fs::create_dir_all(out).with_context(|| format!("{}: cannot create folder", out.display()))?;
    for (k, f) in c.nearest().into_iter().enumerate() {
        let dest = out.join(openpose_name(name, k));
        match files.binary_search_by_key(&f, |(n, _)| *n) {
            Ok(i) => {
                std::fs::copy(&files[i].1, &dest).with_context(|| format!("{}: cannot write", dest.display()))?;
            }
            Err(_) => viewsync_io::atomic::write_bytes(&dest, br#"{"version":1.3,"people":[]}"#)?,
        }
    }
    Ok(())
}

/// `timeline.json`: `{"fps", "frames", "cameras": {name: {offset_frames, rate, offset_seconds,
/// first_frame}}}` (FORMATS.md, "Export"); besides, per camera `rate_seconds`, `last_frame`
/// (fractional, its own frames at the first and last common frame) and `shown_frames` (the frame
/// of its own each common frame shows), and the reference's start on its own frames.
fn write_timeline(path: &Path, tracks: &[(String, Track)], r: &SyncResult, p: &ExportPlan) -> Result<()> {
    let mut cameras = serde_json::Map::new();
    for c in &p.cameras {
        let s = c.sequence;
        let q = r.offsets.as_ref().map(|o| o.sequences[s]);
        // A warp's timeline: the least-squares line through its frames on the reference's,
        // inside the overlap (beyond it the mapping is held at its ends).
        let line = q.map(|q| (q.offset, q.rate)).or_else(|| {
            let rows: Vec<(f64, f64)> = r
                .to_reference
                .iter()
                .filter(|x| x.0 == s && x.2.is_finite())
                .map(|x| (x.1 as f64, x.2))
                .collect();
            let lo = rows.iter().map(|x| x.1).fold(f64::INFINITY, f64::min);
            let hi = rows.iter().map(|x| x.1).fold(f64::NEG_INFINITY, f64::max);
            let (xs, ys): (Vec<f64>, Vec<f64>) = rows.into_iter().filter(|x| x.1 > lo && x.1 < hi).unzip();
            viewsync_core::stats::line_fit(&xs, &ys)
        });
        // In seconds: the joint solution's, else the line's through the two time bases.
        let bases = (tracks[s].1.time_base(), tracks[r.reference].1.time_base());
        let seconds = q.and_then(|q| q.seconds).or_else(|| match (line, bases) {
            (Some(l), (Some(a), Some(b))) => Some(viewsync_pipeline::timing::seconds_line(l, a, b)),
            _ => None,
        });
        cameras.insert(
            tracks[s].0.clone(),
            serde_json::json!({
                "offset_frames": line.map(|l| l.0),
                "rate": line.map(|l| l.1),
                "offset_seconds": seconds.map(|x| x.0),
                "rate_seconds": seconds.map(|x| x.1),
                "first_frame": c.source[0],
                "last_frame": c.source[c.source.len() - 1],
                "shown_frames": c.nearest(),
            }),
        );
    }
    let json = serde_json::json!({
        "fps": p.fps,
        "frames": p.frames,
        "reference": tracks[r.reference].0,
        "reference_start_frame": p.reference_start,
        "cameras": cameras,
    });
    viewsync_io::atomic::write_bytes(path, serde_json::to_string_pretty(&json)?.as_bytes())?;
    Ok(())
}
