//! Tracks with frame times (variable frame rates, dropped frames): aligned on a constant grid of
//! their clocks, the results mapped back to the tracks' own frame numbers.
//!
//! A frame's *clock* is the frame number it would have at the track's nominal rate with nothing
//! dropped ([`TimeBase`]); a track whose clock is its frame numbers is regular and aligned as it
//! is. When either track is not, both are sampled at every whole clock value (a sample between
//! two frames is interpolated, one inside a run of dropped frames is missing), the grids are
//! aligned with the same options, and the mapping is carried back through each track's clock:
//! A's frame → A's clock → B's clock → B's (fractional) frame number. Lines (`offset`, `rate`)
//! are then in nominal frames, and in seconds through the time bases.
use viewsync_types::{TimeBase, Track, TypesError};

/// A grid sample between two frames at most this many nominal frames apart is interpolated;
/// across a longer hole (a run of dropped frames) it is missing: motion over more than two
/// frames is not a straight line.
pub const GRID_BRIDGE_FRAMES: f64 = 2.5;

/// The clock of every frame of `track` on `base` (the time base of the track the frames come
/// from: a part of a track keeps the whole one's clock): its frame numbers when regular.
pub fn clock(track: &Track, base: Option<TimeBase>) -> Vec<f64> {
    match (&track.times, base) {
        (Some(t), Some(tb)) if !track.is_regular() => t.iter().map(|&s| tb.clock(s)).collect(),
        _ => track.frames.iter().map(|&f| f as f64).collect(),
    }
}

/// `v` at `x` on the piecewise-linear function through `(xs, ys)` (`xs` non-decreasing),
/// extended along the end segments.
pub fn lerp(xs: &[f64], ys: &[f64], x: f64) -> f64 {
    match xs.len() {
        0 => f64::NAN,
        1 => ys[0] + (x - xs[0]),
        n => {
            let k = xs.partition_point(|&v| v <= x).clamp(1, n - 1);
            let dx = xs[k] - xs[k - 1];
            if dx > 0.0 {
                ys[k - 1] + (x - xs[k - 1]) / dx * (ys[k] - ys[k - 1])
            } else {
                ys[k - 1] // a step (xs repeated): its first value
            }
        }
    }
}

/// `track` sampled at every whole clock value from its first frame's to its last's: frames are
/// those clock values, coordinates and confidences interpolated between the two frames around
/// each (missing when either is, unless the sample is within half a frame of the other; missing
/// across a hole longer than [`GRID_BRIDGE_FRAMES`]), the frame rate the time base's, no times.
pub fn on_grid(track: &Track, clocks: &[f64], base: Option<TimeBase>) -> Result<Track, TypesError> {
    let np = track.points.len();
    let (Some(&c0), Some(&c1)) = (clocks.first(), clocks.last()) else {
        return Ok(track.clone());
    };
    let frames: Vec<i64> = (c0.ceil() as i64..=c1.floor() as i64).collect();
    let mut coords = Vec::with_capacity(frames.len() * np);
    let mut conf = track.confidence.as_ref().map(|_| Vec::with_capacity(frames.len() * np));
    for &g in &frames {
        let g = g as f64;
        let k = clocks.partition_point(|&c| c <= g).clamp(1, clocks.len().max(2) - 1);
        let (lo, hi) = (k - 1, k.min(clocks.len() - 1));
        let span = clocks[hi] - clocks[lo];
        let u = if span > 0.0 {
            ((g - clocks[lo]) / span).clamp(0.0, 1.0)
        } else {
            0.0
        };
        let bridged = span <= GRID_BRIDGE_FRAMES;
        for p in 0..np {
            let (a, b) = (track.coords[lo * np + p], track.coords[hi * np + p]);
            let near = |q: usize| (clocks[q] - g).abs() <= 0.5;
            let (xy, w) = match (a[0].is_nan(), b[0].is_nan()) {
                (false, false) if bridged => ([a[0] + u * (b[0] - a[0]), a[1] + u * (b[1] - a[1])], Some((lo, hi, u))),
                (false, _) if near(lo) => (a, Some((lo, lo, 0.0))),
                (_, false) if near(hi) => (b, Some((hi, hi, 0.0))),
                _ => ([f64::NAN; 2], None),
            };
            coords.push(xy);
            if let (Some(out), Some(c)) = (conf.as_mut(), track.confidence.as_ref()) {
                out.push(w.map_or(f64::NAN, |(i, j, u)| {
                    c[i * np + p] + u * (c[j * np + p] - c[i * np + p])
                }));
            }
        }
    }
    let mut out = Track::new(frames, track.points.clone(), coords, conf)?;
    out.fps = base.map(|b| b.fps).or(track.fps);
    Ok(out)
}

/// `time_b = offset_s + rate_s · time_a` from a line `clock_b = offset + rate · clock_a` and the
/// two time bases.
pub fn seconds_line((o, r): (f64, f64), a: TimeBase, b: TimeBase) -> (f64, f64) {
    // clock_a = f0a + (t − t0a)·fa; time_b = t0b + (clock_b − f0b)/fb.
    let rate = r * a.fps / b.fps;
    let offset = b.t0 + (o + r * (a.f0 - a.t0 * a.fps) - b.f0) / b.fps;
    (offset, rate)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn timed(times: Vec<f64>) -> Track {
        let n = times.len();
        let xy = times.iter().map(|&t| [10.0 * t, 0.0]).collect();
        Track::new((0..n as i64).collect(), vec!["p".into()], xy, None)
            .unwrap()
            .with_times(times)
            .unwrap()
    }

    #[test]
    fn a_dropped_frame_moves_the_clock_and_the_grid_fills_it() {
        // 10 fps, frame at 0.3 s dropped: the file's frame 3 is at 0.4 s.
        let t = timed(vec![0.0, 0.1, 0.2, 0.4, 0.5, 0.6]);
        assert!(!t.is_regular());
        let base = t.time_base();
        let c = clock(&t, base);
        assert!((c[3] - 4.0).abs() < 1e-9 && (c[5] - 6.0).abs() < 1e-9);
        let g = on_grid(&t, &c, base).unwrap();
        assert_eq!(g.frames, (0..=6).collect::<Vec<_>>());
        // x = 10·t: the sample at clock 3 (0.3 s) is interpolated between 0.2 s and 0.4 s.
        assert!((g.at(3, 0)[0] - 3.0).abs() < 1e-9);
        assert_eq!(g.fps.map(f64::round), Some(10.0));
    }

    #[test]
    fn a_long_hole_stays_missing_on_the_grid() {
        let t = timed(vec![0.0, 0.1, 0.2, 0.6, 0.7, 0.8, 0.9]);
        let base = t.time_base();
        let g = on_grid(&t, &clock(&t, base), base).unwrap();
        assert!(g.at(4, 0)[0].is_nan() && g.at(3, 0)[0].is_nan());
        assert!(!g.at(2, 0)[0].is_nan() && !g.at(6, 0)[0].is_nan());
    }

    #[test]
    fn a_regular_track_keeps_its_frame_numbers() {
        let t = timed((0..10).map(|k| 5.0 + k as f64 / 30.0).collect());
        assert!(t.is_regular());
        assert_eq!(clock(&t, t.time_base()), (0..10).map(f64::from).collect::<Vec<_>>());
    }

    #[test]
    fn the_seconds_line_follows_from_the_clocks() {
        // A at 30 fps from 2 s, B at 60 fps from 10 s: B's clock = 7 + 2·A's clock.
        let a = TimeBase {
            fps: 30.0,
            t0: 2.0,
            f0: 0.0,
        };
        let b = TimeBase {
            fps: 60.0,
            t0: 10.0,
            f0: 0.0,
        };
        let (o, r) = seconds_line((7.0, 2.0), a, b);
        for ta in [2.0, 3.5, 7.0] {
            let cb = 7.0 + 2.0 * a.clock(ta);
            assert!((b.seconds(cb) - (o + r * ta)).abs() < 1e-12);
        }
        assert!((r - 1.0).abs() < 1e-12);
    }
}
