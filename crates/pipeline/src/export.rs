//! Synchronized footage to take away: every camera on one constant frame grid over the span all
//! of them cover (`viewsync sync … --export DIR`).
//!
//! The grid is the reference's clock: common frame `k` is the instant `T0 + k / fps` of the
//! reference (its frame times where it has them, else its frames at its rate), `T0` its first
//! frame after the latest start among the cameras, the grid ending at the earliest end. Each camera's frame at that
//! instant comes from the sync's timeline (`to_reference`, inverted): a fractional frame number
//! of its own. A video shows its nearest frame there; a track is interpolated there.
use crate::sync::SyncResult;
use crate::timing::lerp;
use crate::Error;
use viewsync_types::Track;

/// One camera's part of an [`ExportPlan`].
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct CameraPlan {
    /// The sequence's index among the sync's inputs.
    pub sequence: usize,
    /// Per common frame, the camera's own (fractional) frame number at that instant.
    pub source: Vec<f64>,
}

impl CameraPlan {
    /// Per common frame, the camera's frame shown: the nearest of its own.
    pub fn nearest(&self) -> Vec<i64> {
        self.source.iter().map(|f| f.round() as i64).collect()
    }
}

/// Every camera on one constant frame grid.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct ExportPlan {
    /// Frames per second of the grid.
    pub fps: f64,
    /// Common frames (the same in every camera).
    pub frames: usize,
    /// The reference's (fractional) frame number at common frame 0.
    pub reference_start: f64,
    /// The cameras on the timeline (the sync's misfits left out), in input order.
    pub cameras: Vec<CameraPlan>,
}

/// The reference's seconds at each of its frames: its times, or its frame numbers at its rate.
fn seconds_of(track: &Track, fps: f64) -> Vec<f64> {
    match &track.times {
        Some(t) => t.clone(),
        None => track.frames.iter().map(|&f| f as f64 / fps).collect(),
    }
}

/// The plan of an export of `result` (the sync of `tracks`) at `fps` frames per second (the
/// reference's own rate when `None`). Refused when the reference's rate is unknown and none is
/// given, or when the cameras cover no instant together.
pub fn plan(tracks: &[(String, Track)], result: &SyncResult, fps: Option<f64>) -> Result<ExportPlan, Error> {
    let r = result.reference;
    let reference = &tracks[r].1;
    let ref_fps = reference.time_base().map(|t| t.fps).or(reference.fps);
    let Some(grid_fps) = fps.or(ref_fps) else {
        return Err(Error::options(
            "export_fps",
            format!(
                "the reference '{}' has no frame rate or frame times: give the export's frame rate",
                tracks[r].0
            ),
        ));
    };
    if !(grid_fps.is_finite() && grid_fps > 0.0) {
        return Err(Error::options(
            "export_fps",
            format!("{grid_fps} is not a positive frame rate"),
        ));
    }
    // The reference's seconds against its frame numbers (its own rate, whatever the grid's).
    let ref_frames: Vec<f64> = reference.frames.iter().map(|&f| f as f64).collect();
    let ref_secs = seconds_of(reference, ref_fps.unwrap_or(grid_fps));
    // Each camera: its frames against the reference's frames, increasing.
    let kept: Vec<usize> = (0..tracks.len()).filter(|&s| !result.is_misfit(s)).collect();
    let mut maps: Vec<(usize, Vec<f64>, Vec<f64>)> = Vec::new();
    let (mut start, mut end) = (f64::NEG_INFINITY, f64::INFINITY);
    for &s in &kept {
        let mut rows: Vec<(f64, f64)> = result
            .to_reference
            .iter()
            .filter(|x| x.0 == s && x.2.is_finite())
            .map(|x| (x.1 as f64, x.2))
            .collect();
        rows.sort_by(|a, b| a.0.total_cmp(&b.0));
        let (Some(first), Some(last)) = (rows.first(), rows.last()) else {
            return Err(Error::TooFew(format!("'{}' has no frame on the timeline", tracks[s].0)));
        };
        start = start.max(first.1.min(last.1));
        end = end.min(first.1.max(last.1));
        // Beyond the pair's overlap a warp's mapping is held at its ends: of those frames only
        // the one at the overlap's edge is the instant (the others are not seen by the reference).
        let (lo, hi) = (first.1.min(last.1), first.1.max(last.1));
        let first_lo = rows.iter().rposition(|x| x.1 == lo).unwrap_or(0);
        let first_hi = rows.iter().position(|x| x.1 == hi).unwrap_or(rows.len() - 1);
        let rows = rows[first_lo..=first_hi.max(first_lo)].to_vec();
        let (own, refs): (Vec<f64>, Vec<f64>) = rows.into_iter().unzip();
        maps.push((s, own, refs));
    }
    // In the reference's seconds, from the first of its own frames inside the span: the
    // reference shows whole frames, the others round only their own sub-frame offsets (from the
    // span's fractional start, the demo's camera 0.45 frame off the reference was shown a frame
    // late on every common frame).
    let start = (start - 1e-9).ceil();
    let (t0, t1) = (lerp(&ref_frames, &ref_secs, start), lerp(&ref_frames, &ref_secs, end));
    if t1.is_nan() || t0.is_nan() || t1 < t0 {
        return Err(Error::TooFew(
            "the cameras cover no instant together: nothing to export".into(),
        ));
    }
    // Frames on the grid: every instant inside the span (a hair of rounding allowed at its end).
    let frames = ((t1 - t0) * grid_fps + 1e-6).floor() as usize + 1;
    let ref_at: Vec<f64> = (0..frames)
        .map(|k| lerp(&ref_secs, &ref_frames, t0 + k as f64 / grid_fps))
        .collect();
    let cameras = maps
        .into_iter()
        .map(|(s, own, refs)| {
            let lo = own[0];
            let hi = own[own.len() - 1];
            CameraPlan {
                sequence: s,
                source: ref_at.iter().map(|&x| lerp(&refs, &own, x).clamp(lo, hi)).collect(),
            }
        })
        .collect();
    Ok(ExportPlan {
        fps: grid_fps,
        frames,
        reference_start: ref_at[0],
        cameras,
    })
}

/// `track` on the grid of `camera`: frame `k` the common frame, its values interpolated at the
/// camera's own fractional frame (missing where either neighbour is, unless within half a frame
/// of the other), `time` the seconds from the span's start.
pub fn track_on_grid(track: &Track, camera: &CameraPlan, fps: f64) -> Result<Track, Error> {
    let np = track.points.len();
    let frames: Vec<f64> = track.frames.iter().map(|&f| f as f64).collect();
    let index: Vec<f64> = (0..track.len()).map(|i| i as f64).collect();
    let n = camera.source.len();
    let mut coords = Vec::with_capacity(n * np);
    let mut conf = track.confidence.as_ref().map(|_| Vec::with_capacity(n * np));
    for &f in &camera.source {
        let x = lerp(&frames, &index, f).clamp(0.0, (track.len() - 1) as f64);
        let lo = x.floor() as usize;
        let hi = (lo + 1).min(track.len() - 1);
        let u = x - lo as f64;
        for p in 0..np {
            let (a, b) = (track.coords[lo * np + p], track.coords[hi * np + p]);
            let (xy, w) = match (a[0].is_nan(), b[0].is_nan()) {
                (false, false) => ([a[0] + u * (b[0] - a[0]), a[1] + u * (b[1] - a[1])], Some((lo, hi, u))),
                (false, true) if u <= 0.5 => (a, Some((lo, lo, 0.0))),
                (true, false) if u >= 0.5 => (b, Some((hi, hi, 0.0))),
                _ => ([f64::NAN; 2], None),
            };
            coords.push(xy);
            if let (Some(out), Some(c)) = (conf.as_mut(), track.confidence.as_ref()) {
                out.push(w.map_or(0.0, |(i, j, u)| c[i * np + p] + u * (c[j * np + p] - c[i * np + p])));
            }
        }
    }
    let out = Track::new((0..n as i64).collect(), track.points.clone(), coords, conf)?
        .with_fps(fps)?
        .with_times((0..n).map(|k| k as f64 / fps).collect())?;
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sync::sync;
    use crate::{AlignOptions, Aligner, Silent};
    use std::collections::HashMap;

    /// Six points of a moving body seen from a camera turned by `tilt`, `shift` frames late.
    fn view(shift: f64, tilt: f64, n: i64) -> Track {
        let mut xy = Vec::new();
        for f in 0..n {
            let t = (f as f64 + shift) * 0.08;
            for p in 0..6 {
                let (u, z) = (p as f64, 5.0 + (p as f64 * 0.7).sin());
                let (x, y) = ((u * 1.3 + t).sin() * 2.0 + 0.4 * t, (u * 0.9 + 2.0 * t).cos());
                let (xr, zr) = (x * tilt.cos() + z * tilt.sin(), -x * tilt.sin() + z * tilt.cos() + 4.0);
                xy.push([300.0 * xr / zr + 320.0, 300.0 * y / zr + 240.0]);
            }
        }
        Track::new((0..n).collect(), (0..6).map(|p| format!("p{p}")).collect(), xy, None)
            .unwrap()
            .with_fps(30.0)
            .unwrap()
    }

    #[test]
    fn every_camera_gets_the_same_frames_over_the_common_span() {
        // B starts 4 frames after A (its frame k is A's k + 4), C 7 frames before.
        let cams = vec![
            ("A".to_string(), view(0.0, 0.0, 80)),
            ("B".into(), view(4.0, 0.5, 80)),
            ("C".into(), view(-7.0, -0.4, 80)),
        ];
        let r = sync(
            &cams,
            0,
            &HashMap::new(),
            &Aligner::new(AlignOptions::default()),
            &Silent,
        )
        .unwrap();
        let p = plan(&cams, &r, None).unwrap();
        // A's frames 7..=75 are seen by all: B shows A's 4..83, C A's -7..72.
        assert_eq!(p.fps, 30.0);
        assert!((p.reference_start - 4.0).abs() < 0.5, "{}", p.reference_start);
        assert!((p.frames as i64 - 69).abs() <= 1, "{}", p.frames);
        for c in &p.cameras {
            assert_eq!(c.source.len(), p.frames);
        }
        // Frame k: A's 4 + k, B's k, C's 11 + k.
        let k = 20;
        let got: Vec<i64> = p.cameras.iter().map(|c| c.nearest()[k]).collect();
        assert_eq!(
            got,
            vec![24, 20, 31],
            "{:?}",
            p.cameras.iter().map(|c| c.source[k]).collect::<Vec<_>>()
        );
        let t = track_on_grid(&cams[1].1, &p.cameras[1], p.fps).unwrap();
        assert_eq!(t.len(), p.frames);
        assert_eq!(t.times.as_ref().unwrap()[30], 1.0);
        // At 15 fps: half the frames, the same span.
        let half = plan(&cams, &r, Some(15.0)).unwrap();
        assert_eq!(half.frames, (p.frames - 1) / 2 + 1);
        assert!(plan(&cams, &r, Some(0.0)).is_err());
    }
}
