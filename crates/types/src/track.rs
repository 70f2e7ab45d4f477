//! Tracked 2-D points over frames.
use crate::TypesError;

/// Tracked points: every point has a value (possibly `NaN`, missing) at every frame.
///
/// Built with [`Track::new`], which checks the invariants below; the fields can be read
/// directly (they are the layout numeric code wants) but not assembled outside this crate.
///
/// ```
/// use viewsync_types::Track;
/// let t = Track::new(vec![0, 1], vec!["hand".into()], vec![[1.0, 2.0], [3.0, f64::NAN]], None).unwrap();
/// assert_eq!(t.at(1, 0)[0], 3.0);
/// assert!(Track::new(vec![1, 0], vec!["hand".into()], vec![[0.0; 2]; 2], None).is_err());
/// ```
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct Track {
    /// Frame numbers, strictly increasing.
    pub frames: Vec<i64>,
    /// Point names, distinct, in order of first appearance.
    pub points: Vec<String>,
    /// `frames.len() × points.len()` coordinates, frame-major; `NaN` = missing.
    pub coords: Vec<[f64; 2]>,
    /// Per-(frame, point) confidence in 0..1, when the source has it.
    pub confidence: Option<Vec<f64>>,
    /// Frames per second, when known (a video's container rate, or given by the user): two
    /// tracks that both know theirs are timed at the rate their ratio gives.
    pub fps: Option<f64>,
    /// Capture time of each frame in seconds on the camera's own clock (strictly increasing),
    /// when known (a `time` column, a video's presentation times): variable frame rates and
    /// dropped frames are expressed by it, frame numbers counting the frames held.
    pub times: Option<Vec<f64>>,
}

/// A track's frame numbers against seconds: `seconds = t0 + (clock − f0) / fps`, where a frame's
/// clock is its frame number for a track without times, and `f0 + (time − t0) · fps` for one
/// with times (the frame number it would have at a constant rate with nothing dropped).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TimeBase {
    /// Frame numbers per second: the frame rate, or for a track with times the median rate
    /// between its frames (a dropped frame or a jittered interval does not move it).
    pub fps: f64,
    /// The first frame's time, seconds.
    pub t0: f64,
    /// The first frame's number.
    pub f0: f64,
}

impl TimeBase {
    /// Seconds at clock `c` (nominal frames).
    pub fn seconds(&self, c: f64) -> f64 {
        self.t0 + (c - self.f0) / self.fps
    }

    /// Clock (nominal frames) at `seconds`.
    pub fn clock(&self, seconds: f64) -> f64 {
        self.f0 + (seconds - self.t0) * self.fps
    }
}

/// A track whose clock is within this many frames of its frame numbers at every frame is
/// regular: times rounded to a container's millisecond ticks are still a constant rate.
pub const REGULAR_CLOCK_FRAMES: f64 = 0.05;

/// Frame times a track can have: one per frame, finite, strictly increasing.
pub fn check_times(frames: &[i64], times: &[f64]) -> Result<(), TypesError> {
    if times.len() != frames.len() {
        return Err(TypesError::Shape {
            what: "frame times",
            expected: frames.len(),
            found: times.len(),
        });
    }
    if let Some(k) = times.iter().position(|t| !t.is_finite()) {
        return Err(TypesError::Invalid(format!(
            "the time of frame {} is not a finite number of seconds",
            frames[k]
        )));
    }
    if let Some(k) = (1..times.len()).find(|&k| times[k] <= times[k - 1]) {
        return Err(TypesError::Invalid(format!(
            "frame times must increase: frame {} is at {} s, frame {} at {} s",
            frames[k],
            times[k],
            frames[k - 1],
            times[k - 1]
        )));
    }
    Ok(())
}

/// A frame rate a track can have: frames per second, finite and positive (the one check every
/// front end makes).
pub fn check_fps(fps: f64) -> Result<(), TypesError> {
    if !(fps.is_finite() && fps > 0.0) {
        return Err(TypesError::Invalid(format!(
            "frame rate {fps} is not a positive number of frames per second"
        )));
    }
    Ok(())
}

impl Track {
    /// A track, checked: frames strictly increasing, point names distinct and not empty, one
    /// coordinate (finite or `NaN`) and, when given, one confidence (0..1 or `NaN`) per frame
    /// and point.
    pub fn new(
        frames: Vec<i64>,
        points: Vec<String>,
        coords: Vec<[f64; 2]>,
        confidence: Option<Vec<f64>>,
    ) -> Result<Self, TypesError> {
        let cells = frames.len() * points.len();
        if coords.len() != cells {
            return Err(TypesError::Shape {
                what: "track coordinates",
                expected: cells,
                found: coords.len(),
            });
        }
        if let Some(c) = &confidence {
            if c.len() != cells {
                return Err(TypesError::Shape {
                    what: "track confidences",
                    expected: cells,
                    found: c.len(),
                });
            }
            if let Some(v) = c.iter().find(|v| !(v.is_nan() || (0.0..=1.0).contains(*v))) {
                return Err(TypesError::Invalid(format!("confidence {v} is outside 0..1")));
            }
        }
        if let Some(w) = frames.windows(2).find(|w| w[1] <= w[0]) {
            return Err(TypesError::Invalid(format!(
                "frame numbers must increase: {} follows {}",
                w[1], w[0]
            )));
        }
        for (k, p) in points.iter().enumerate() {
            if p.is_empty() {
                return Err(TypesError::Invalid("a point name is empty".into()));
            }
            if points[..k].contains(p) {
                return Err(TypesError::Invalid(format!("point '{p}' is named twice")));
            }
        }
        if let Some(v) = coords.iter().flatten().find(|v| v.is_infinite()) {
            return Err(TypesError::Invalid(format!("coordinate {v} is not finite")));
        }
        Ok(Self {
            frames,
            points,
            coords,
            confidence,
            fps: None,
            times: None,
        })
    }

    /// The same track with each frame's capture time (seconds, finite, strictly increasing, one
    /// per frame); refused otherwise.
    ///
    /// ```
    /// use viewsync_types::Track;
    /// let t = Track::new(vec![0, 1, 2, 3], vec!["hand".into()], vec![[0.0; 2]; 4], None)?;
    /// // 25 fps, the frame at 0.12 s dropped: the rate is still 25, frame 3's clock 4.
    /// let timed = t.clone().with_times(vec![0.0, 0.04, 0.08, 0.16])?;
    /// assert_eq!(timed.time_base().unwrap().fps, 25.0);
    /// assert!(!timed.is_regular() && (timed.clock()[3] - 4.0).abs() < 1e-9);
    /// assert!(t.clone().with_times(vec![0.0, 0.0, 0.1, 0.2]).is_err());
    /// assert!(t.with_times(vec![0.0, 0.1]).is_err());
    /// # Ok::<(), viewsync_types::TypesError>(())
    /// ```
    pub fn with_times(mut self, times: Vec<f64>) -> Result<Self, TypesError> {
        check_times(&self.frames, &times)?;
        self.times = Some(times);
        Ok(self)
    }

    /// Frame numbers against seconds (see [`TimeBase`]): from the times when the track has
    /// them, else from its frame rate; `None` when it has neither.
    pub fn time_base(&self) -> Option<TimeBase> {
        let f0 = *self.frames.first()? as f64;
        match &self.times {
            Some(t) if t.len() >= 2 => {
                let mut rates: Vec<f64> = (1..t.len())
                    .map(|k| (self.frames[k] - self.frames[k - 1]) as f64 / (t[k] - t[k - 1]))
                    .collect();
                rates.sort_by(f64::total_cmp);
                let n = rates.len();
                let fps = if n % 2 == 1 {
                    rates[n / 2]
                } else {
                    0.5 * (rates[n / 2 - 1] + rates[n / 2])
                };
                Some(TimeBase { fps, t0: t[0], f0 })
            }
            Some(t) => Some(TimeBase {
                fps: self.fps.unwrap_or(1.0),
                t0: t[0],
                f0,
            }),
            None => self.fps.map(|fps| TimeBase { fps, t0: f0 / fps, f0 }),
        }
    }

    /// Every frame's clock: its frame number at a constant rate with nothing dropped (the frame
    /// number itself for a track without times).
    pub fn clock(&self) -> Vec<f64> {
        match (&self.times, self.time_base()) {
            (Some(t), Some(tb)) => t.iter().map(|&s| tb.clock(s)).collect(),
            _ => self.frames.iter().map(|&f| f as f64).collect(),
        }
    }

    /// True when the clock is the frame numbers (no times, or times at a constant rate with
    /// nothing dropped, within [`REGULAR_CLOCK_FRAMES`]).
    pub fn is_regular(&self) -> bool {
        self.times.is_none()
            || self
                .clock()
                .iter()
                .zip(&self.frames)
                .all(|(c, &f)| (c - f as f64).abs() <= REGULAR_CLOCK_FRAMES)
    }

    /// The same track with its frame rate known (frames per second, finite and positive).
    ///
    /// ```
    /// use viewsync_types::Track;
    /// let t = Track::new(vec![0], vec!["hand".into()], vec![[1.0, 2.0]], None).unwrap();
    /// assert_eq!(t.clone().with_fps(50.0).unwrap().fps, Some(50.0));
    /// assert!(t.with_fps(0.0).is_err());
    /// ```
    pub fn with_fps(mut self, fps: f64) -> Result<Self, TypesError> {
        self.set_fps(fps)?;
        Ok(self)
    }

    /// Sets the frame rate (frames per second, finite and positive); refused, the track
    /// unchanged, otherwise.
    pub fn set_fps(&mut self, fps: f64) -> Result<(), TypesError> {
        check_fps(fps)?;
        self.fps = Some(fps);
        Ok(())
    }

    /// Number of frames.
    pub fn len(&self) -> usize {
        self.frames.len()
    }

    /// True when there are no frames.
    pub fn is_empty(&self) -> bool {
        self.frames.is_empty()
    }

    /// Index of a point by name.
    pub fn point_index(&self, name: &str) -> Option<usize> {
        self.points.iter().position(|p| p == name)
    }

    /// The coordinate of point `p` at frame index `f`.
    pub fn at(&self, f: usize, p: usize) -> [f64; 2] {
        self.coords[f * self.points.len() + p]
    }

    /// A new recording made of the frames at indices `keep` (strictly increasing, each below
    /// [`Track::len`]), numbered from 0, confidences kept: a clip that starts later, or a camera
    /// at a lower frame rate. Its frame rate is unknown (the frames kept need not be evenly
    /// spaced).
    ///
    /// ```
    /// use viewsync_types::Track;
    /// let t = Track::new(vec![10, 11, 12], vec!["hand".into()], vec![[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]], None).unwrap();
    /// let r = t.resample(&[1, 2]).unwrap();
    /// assert_eq!((r.frames.clone(), r.at(0, 0)[0]), (vec![0, 1], 1.0));
    /// assert!(t.resample(&[2, 1]).is_err() && t.resample(&[3]).is_err());
    /// ```
    pub fn resample(&self, keep: &[usize]) -> Result<Track, TypesError> {
        if let Some(w) = keep.windows(2).find(|w| w[1] <= w[0]) {
            return Err(TypesError::Invalid(format!(
                "frame indices must increase: {} follows {}",
                w[1], w[0]
            )));
        }
        if let Some(&f) = keep.iter().find(|&&f| f >= self.len()) {
            return Err(TypesError::Invalid(format!(
                "frame index {f} is beyond the track's {} frames",
                self.len()
            )));
        }
        // The kept frames' rows of a frame-major table (coordinates, confidences).
        fn rows<T: Copy>(v: &[T], keep: &[usize], np: usize) -> Vec<T> {
            keep.iter()
                .flat_map(|&f| v[f * np..(f + 1) * np].iter().copied())
                .collect()
        }
        let np = self.points.len();
        Ok(Track {
            frames: (0..keep.len() as i64).collect(),
            points: self.points.clone(),
            coords: rows(&self.coords, keep, np),
            confidence: self.confidence.as_deref().map(|c| rows(c, keep, np)),
            fps: None,
            times: self.times.as_deref().map(|t| keep.iter().map(|&f| t[f]).collect()),
        })
    }

    /// Indices of the first and last frames where some point has a value: the part of the
    /// recording that shows anything (`None` when no frame does). Empty frames before and after
    /// it are not part of an alignment.
    ///
    /// ```
    /// use viewsync_types::Track;
    /// let nan = [f64::NAN; 2];
    /// let t = Track::new(vec![0, 1, 2, 3], vec!["hand".into()], vec![nan, [1.0, 2.0], nan, [3.0, 4.0]], None)?;
    /// assert_eq!(t.span(), Some((1, 3)));
    /// # Ok::<(), viewsync_types::TypesError>(())
    /// ```
    pub fn span(&self) -> Option<(usize, usize)> {
        let np = self.points.len();
        let seen = |f: &usize| (0..np).any(|p| !self.coords[f * np + p][0].is_nan());
        let first = (0..self.len()).find(seen)?;
        let last = (0..self.len()).rev().find(seen)?;
        Some((first, last))
    }

    /// The frames at indices `lo..=hi` (each below [`Track::len`], `lo <= hi`), frame numbers,
    /// confidences and frame rate kept.
    pub fn frames_between(&self, lo: usize, hi: usize) -> Track {
        let np = self.points.len();
        let hi = hi.min(self.len().saturating_sub(1));
        let cells = lo * np..(hi + 1) * np;
        Track {
            frames: self.frames[lo..=hi].to_vec(),
            points: self.points.clone(),
            coords: self.coords[cells.clone()].to_vec(),
            confidence: self.confidence.as_ref().map(|c| c[cells].to_vec()),
            fps: self.fps,
            times: self.times.as_ref().map(|t| t[lo..=hi].to_vec()),
        }
    }

    /// The track with a frame for every frame number from its first to its last: a number the
    /// track skips (rows missing from a file) becomes a frame where every point is missing, so
    /// that frame numbers and frame indices step together. `Err((k, jump))` when frame `k`
    /// follows its predecessor by more than `max_jump` numbers (a number beyond any plausible
    /// recording), the track unchanged.
    ///
    /// ```
    /// use viewsync_types::Track;
    /// let t = Track::new(vec![3, 4, 7], vec!["hand".into()], vec![[0.0, 0.0]; 3], None)?;
    /// let t = t.with_missing_frames(10).unwrap();
    /// assert_eq!(t.frames, vec![3, 4, 5, 6, 7]);
    /// assert!(t.at(2, 0)[0].is_nan() && t.at(4, 0)[0] == 0.0);
    /// # Ok::<(), viewsync_types::TypesError>(())
    /// ```
    pub fn with_missing_frames(self, max_jump: i64) -> Result<Track, (usize, i64)> {
        if let Some(k) = (1..self.len()).find(|&k| self.frames[k] - self.frames[k - 1] > max_jump) {
            return Err((k, self.frames[k] - self.frames[k - 1]));
        }
        if self.frames.windows(2).all(|w| w[1] == w[0] + 1) {
            return Ok(self);
        }
        let np = self.points.len();
        let (first, last) = (self.frames[0], self.frames[self.len() - 1]);
        let nf = (last - first + 1) as usize;
        let mut coords = vec![[f64::NAN; 2]; nf * np];
        let mut conf = self.confidence.as_ref().map(|_| vec![f64::NAN; nf * np]);
        for (k, &f) in self.frames.iter().enumerate() {
            let at = (f - first) as usize * np;
            coords[at..at + np].copy_from_slice(&self.coords[k * np..(k + 1) * np]);
            if let (Some(dst), Some(src)) = (conf.as_mut(), self.confidence.as_ref()) {
                dst[at..at + np].copy_from_slice(&src[k * np..(k + 1) * np]);
            }
        }
        // A skipped number's time: between its neighbours' (it holds no observation).
        let times = self.times.as_ref().map(|t| {
            let (fs, ts): (Vec<f64>, Vec<f64>) = self.frames.iter().map(|&f| f as f64).zip(t.iter().copied()).unzip();
            (first..=last)
                .map(|f| {
                    let f = f as f64;
                    let k = fs.partition_point(|&x| x <= f).clamp(1, fs.len() - 1);
                    ts[k - 1] + (f - fs[k - 1]) / (fs[k] - fs[k - 1]) * (ts[k] - ts[k - 1])
                })
                .collect()
        });
        Ok(Track {
            frames: (first..=last).collect(),
            points: self.points,
            coords,
            confidence: conf,
            fps: self.fps,
            times,
        })
    }

    /// Runs of frames (first and last frame number) where none of the points at `points` has a
    /// value: the times a view did not observe.
    pub fn unobserved_runs(&self, points: &[usize]) -> Vec<(i64, i64)> {
        let np = self.points.len();
        let mut runs = Vec::new();
        let mut start: Option<usize> = None;
        for f in 0..=self.len() {
            let empty = f < self.len() && points.iter().all(|&p| self.coords[f * np + p][0].is_nan());
            match (empty, start) {
                (true, None) => start = Some(f),
                (false, Some(s)) => {
                    runs.push((self.frames[s], self.frames[f - 1]));
                    start = None;
                }
                _ => {}
            }
        }
        runs
    }

    /// The track restricted to the points at `keep` (in that order), confidences kept.
    pub fn select_points(&self, keep: &[usize]) -> Track {
        let np = self.points.len();
        let pick = |f: usize| keep.iter().map(move |&p| f * np + p);
        Track {
            frames: self.frames.clone(),
            points: keep.iter().map(|&p| self.points[p].clone()).collect(),
            coords: (0..self.len()).flat_map(pick).map(|i| self.coords[i]).collect(),
            confidence: self
                .confidence
                .as_ref()
                .map(|c| (0..self.len()).flat_map(pick).map(|i| c[i]).collect()),
            fps: self.fps,
            times: self.times.clone(),
        }
    }
}
