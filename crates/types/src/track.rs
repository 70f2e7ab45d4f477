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
        })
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
        })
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
        }
    }
}
