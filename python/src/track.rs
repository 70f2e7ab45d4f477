//! `viewsync.Track`: a pyo3 class holding the Rust [`Track`], its arrays given to Python as
//! numpy arrays, built from numpy (or anything array-like), pandas or files with the same
//! checks and readers as the command line.
use crate::errors::{err, io_err, Kind};
use numpy::{AllowTypeChange, PyArray1, PyArray2, PyArray3, PyArrayLike1, PyArrayLikeDyn, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyString, PyTuple};
use viewsync_io::track::{Gaps, TrackOptions};
use viewsync_types::Track;

/// Keypoints per frame: ``xy`` of shape ``(frames, points, 2)`` (NaN for missing), point
/// ``names``, integer ``frames``, optional ``confidence`` of shape ``(frames, points)`` and
/// optional ``fps`` (frames per second: a video's own rate, or given). Two tracks that both
/// know their ``fps`` are timed at the rate their ratio gives (50 against 60 fps: 0.8333).
///
/// Build one with ``Track(frames, names, xy)``, :meth:`from_numpy`, :meth:`from_pandas` or
/// :func:`read_track`. Tracks pickle and compare equal when every value does (NaN equal to NaN).
#[pyclass(name = "Track", module = "viewsync", frozen)]
#[derive(Clone)]
pub struct PyTrack {
    pub inner: Track,
}

/// `max_gap` as Python gives it: `None` keeps missing values (the default method's reading),
/// a number fills runs up to it.
pub fn gaps_of(max_gap: Option<usize>) -> Gaps {
    max_gap.map_or(Gaps::Keep, |max_gap| Gaps::Fill { max_gap })
}

/// A checked track from its arrays, gaps applied.
fn build(
    frames: Vec<i64>,
    names: Vec<String>,
    xy: &[f64],
    shape: &[usize],
    confidence: Option<(Vec<f64>, Vec<usize>)>,
    fps: Option<f64>,
    gaps: Gaps,
) -> PyResult<Track> {
    let (n, p) = (frames.len(), names.len());
    if shape.len() != 3 || shape[2] != 2 {
        return Err(err(
            Kind::Input,
            format!("xy must have shape (frames, points, 2), got {shape:?}"),
        ));
    }
    if shape[1] != p {
        return Err(err(
            Kind::Input,
            format!("xy has {} points but {p} names were given", shape[1]),
        ));
    }
    if shape[0] != n {
        return Err(err(
            Kind::Input,
            format!("xy has {} frames but {n} frame numbers were given", shape[0]),
        ));
    }
    let coords: Vec<[f64; 2]> = xy.chunks_exact(2).map(|v| [v[0], v[1]]).collect();
    let confidence = match confidence {
        None => None,
        Some((c, s)) if s.iter().product::<usize>() == n * p && (s.len() == 2 || s.len() == 1) => Some(c),
        Some((_, s)) => {
            return Err(err(
                Kind::Input,
                format!("confidence must have shape (frames, points) = ({n}, {p}), got {s:?}"),
            ))
        }
    };
    let mut t = Track::new(frames, names, coords, confidence).map_err(|e| err(Kind::Input, format!("track: {e}")))?;
    if let Some(fps) = fps {
        t = t.with_fps(fps).map_err(|e| err(Kind::Input, format!("track: {e}")))?;
    }
    viewsync_io::track::apply_gaps(&mut t, "track", gaps).map_err(io_err)?;
    Ok(t)
}

fn array(a: &PyArrayLikeDyn<'_, f64, AllowTypeChange>) -> (Vec<f64>, Vec<usize>) {
    let ro = a.readonly();
    let shape = ro.as_array().shape().to_vec();
    (ro.as_array().iter().copied().collect(), shape)
}

#[pymethods]
impl PyTrack {
    #[new]
    #[pyo3(signature = (frames, names, xy, confidence = None, fps = None, times = None))]
    fn new(
        frames: PyArrayLike1<'_, i64, AllowTypeChange>,
        names: Vec<String>,
        xy: PyArrayLikeDyn<'_, f64, AllowTypeChange>,
        confidence: Option<PyArrayLikeDyn<'_, f64, AllowTypeChange>>,
        fps: Option<f64>,
        times: Option<PyArrayLike1<'_, f64, AllowTypeChange>>,
    ) -> PyResult<Self> {
        // Missing values kept (no `max_gap`), as a track CSV is read.
        Self::from_numpy(xy, names, Some(frames), confidence, None, fps, times)
    }

    /// A track from ``xy`` of shape ``(frames, points, 2)``, NaN for missing values.
    ///
    /// ``frames`` defaults to ``0..n``. Missing values stay missing (``max_gap`` None: the
    /// default method takes them as missing observations, as the command line does); with
    /// ``max_gap`` a number they are filled as the command line fills them for the methods
    /// that need complete frames (one point per frame: runs of at most ``max_gap`` missing
    /// frames interpolated; several points: frames where every point is missing).
    ///
    /// >>> import numpy as np, viewsync
    /// >>> t = viewsync.Track.from_numpy(np.zeros((5, 2, 2)), ["a", "b"])
    /// >>> t.xy.shape, t.frames.tolist()
    /// ((5, 2, 2), [0, 1, 2, 3, 4])
    ///
    /// ``times``: each frame's capture time in seconds (increasing), as a track's ``time``
    /// column: variable frame rates and dropped frames are then aligned in time.
    #[staticmethod]
    #[pyo3(signature = (xy, names, frames = None, confidence = None, max_gap = None, fps = None, times = None))]
    fn from_numpy(
        xy: PyArrayLikeDyn<'_, f64, AllowTypeChange>,
        names: Vec<String>,
        frames: Option<PyArrayLike1<'_, i64, AllowTypeChange>>,
        confidence: Option<PyArrayLikeDyn<'_, f64, AllowTypeChange>>,
        max_gap: Option<usize>,
        fps: Option<f64>,
        times: Option<PyArrayLike1<'_, f64, AllowTypeChange>>,
    ) -> PyResult<Self> {
        let (xy, shape) = array(&xy);
        let frames: Vec<i64> = match frames {
            Some(f) => f.readonly().as_array().to_vec(),
            None => (0..shape.first().copied().unwrap_or(0) as i64).collect(),
        };
        let t = build(
            frames,
            names,
            &xy,
            &shape,
            confidence.as_ref().map(array),
            fps,
            gaps_of(max_gap),
        )?;
        let t = match times {
            Some(ts) => t
                .with_times(ts.readonly().as_array().to_vec())
                .map_err(|e| err(Kind::Input, format!("track: {e}")))?,
            None => t,
        };
        Ok(Self { inner: t })
    }

    /// A track from a pandas DataFrame in the track CSV's long form (``frame, point, x,
    /// y[, confidence]``, one row per frame and point), read by the command line's own CSV
    /// reader: the same checks and messages.
    #[staticmethod]
    #[pyo3(signature = (df, max_gap = None))]
    fn from_pandas(df: &Bound<'_, PyAny>, max_gap: Option<usize>) -> PyResult<Self> {
        let kwargs = PyDict::new(df.py());
        kwargs.set_item("index", false)?;
        kwargs.set_item("float_format", "%.17g")?;
        let text: String = df.call_method("to_csv", (), Some(&kwargs))?.extract()?;
        let opts = TrackOptions { gaps: gaps_of(max_gap) };
        let l = viewsync_io::track::parse_track(text.as_bytes(), "DataFrame", &opts).map_err(io_err)?;
        Ok(Self { inner: l.track })
    }

    /// Frame numbers, ``int64`` array.
    #[getter]
    fn frames<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<i64>> {
        PyArray1::from_slice(py, &self.inner.frames)
    }

    /// Point names.
    #[getter]
    fn names(&self) -> Vec<String> {
        self.inner.points.clone()
    }

    /// Coordinates, ``(frames, points, 2)`` (a copy).
    #[getter]
    fn xy<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray3<f64>>> {
        let (n, p) = (self.inner.len(), self.inner.points.len());
        let flat: Vec<f64> = self.inner.coords.iter().flat_map(|c| [c[0], c[1]]).collect();
        PyArray1::from_vec(py, flat).reshape([n, p, 2])
    }

    /// Confidences, ``(frames, points)``, or None.
    #[getter]
    fn confidence<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyArray2<f64>>>> {
        let (n, p) = (self.inner.len(), self.inner.points.len());
        self.inner
            .confidence
            .as_ref()
            .map(|c| PyArray1::from_slice(py, c).reshape([n, p]))
            .transpose()
    }

    /// Frames per second, or None when unknown.
    #[getter]
    fn fps(&self) -> Option<f64> {
        self.inner.fps
    }

    /// Each frame's capture time in seconds (a ``time`` column, a video's presentation times),
    /// ``float64`` array, or None.
    #[getter]
    fn times<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray1<f64>>> {
        self.inner.times.as_deref().map(|t| PyArray1::from_slice(py, t))
    }

    /// The same track with its frame rate set (``None``: unknown).
    ///
    /// >>> import numpy as np, viewsync
    /// >>> viewsync.Track.from_numpy(np.zeros((5, 2, 2)), ["a", "b"]).with_fps(50)
    /// Track(5 frames, 2 points, 50 fps)
    #[pyo3(signature = (fps))]
    fn with_fps(&self, fps: Option<f64>) -> PyResult<Self> {
        let mut t = self.inner.clone();
        match fps {
            Some(f) => t = t.with_fps(f).map_err(|e| err(Kind::Input, e.to_string()))?,
            None => t.fps = None,
        }
        Ok(Self { inner: t })
    }

    /// The coordinates, shape ``(frames, points, 2)``.
    fn to_numpy<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray3<f64>>> {
        self.xy(py)
    }

    /// The long form (``frame, point, x, y[, confidence]``) as a pandas DataFrame.
    fn to_pandas<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let t = &self.inner;
        let p = t.points.len();
        let d = PyDict::new(py);
        let frames: Vec<i64> = t.frames.iter().flat_map(|&f| std::iter::repeat_n(f, p)).collect();
        d.set_item("frame", PyArray1::from_vec(py, frames))?;
        let names: Vec<&str> = (0..t.len()).flat_map(|_| t.points.iter().map(String::as_str)).collect();
        d.set_item("point", PyList::new(py, names)?)?;
        d.set_item("x", PyArray1::from_vec(py, t.coords.iter().map(|c| c[0]).collect()))?;
        d.set_item("y", PyArray1::from_vec(py, t.coords.iter().map(|c| c[1]).collect()))?;
        if let Some(c) = &t.confidence {
            d.set_item("confidence", PyArray1::from_slice(py, c))?;
        }
        py.import("pandas")?.getattr("DataFrame")?.call1((d,))
    }

    /// Writes the track CSV (long form), atomically.
    fn write(&self, path: std::path::PathBuf) -> PyResult<()> {
        viewsync_io::track::write_track(&path, &self.inner).map_err(io_err)
    }

    fn __len__(&self) -> usize {
        self.inner.len()
    }

    fn __repr__(&self) -> String {
        let rate = self.inner.fps.map_or(String::new(), |f| format!(", {f} fps"));
        format!(
            "Track({} frames, {} points{rate})",
            self.inner.len(),
            self.inner.points.len()
        )
    }

    fn __eq__(&self, other: &Bound<'_, PyAny>) -> PyResult<PyObject> {
        let py = other.py();
        match other.downcast::<PyTrack>() {
            Ok(o) => Ok(same(&self.inner, &o.get().inner)
                .into_pyobject(py)?
                .to_owned()
                .into_any()
                .unbind()),
            Err(_) => Ok(py.NotImplemented()),
        }
    }

    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyTuple>)> {
        let py = slf.py();
        let t = slf.get();
        let args = PyTuple::new(
            py,
            [
                t.frames(py).into_any(),
                PyList::new(py, &t.inner.points)?.into_any(),
                t.xy(py)?.into_any(),
                t.confidence(py)?.map_or(py.None().into_bound(py), |c| c.into_any()),
                t.inner.fps.into_pyobject(py)?.into_any(),
                t.times(py).map_or(py.None().into_bound(py), |x| x.into_any()),
            ],
        )?;
        Ok((py.get_type::<PyTrack>().into_any(), args))
    }
}

/// Equal values, NaN equal to NaN.
fn same(a: &Track, b: &Track) -> bool {
    let eq = |x: f64, y: f64| x == y || (x.is_nan() && y.is_nan());
    a.frames == b.frames
        && a.points == b.points
        && a.fps == b.fps
        && a.times == b.times
        && a.coords.len() == b.coords.len()
        && a.coords
            .iter()
            .zip(&b.coords)
            .all(|(p, q)| eq(p[0], q[0]) && eq(p[1], q[1]))
        && match (&a.confidence, &b.confidence) {
            (None, None) => true,
            (Some(x), Some(y)) => x.len() == y.len() && x.iter().zip(y).all(|(&u, &v)| eq(u, v)),
            _ => false,
        }
}

/// A track argument: a `Track`, or a path read as `read_track` reads it (gaps as `gaps`).
pub fn track_arg(py: Python<'_>, obj: &Bound<'_, PyAny>, gaps: Gaps) -> PyResult<Track> {
    if let Ok(t) = obj.downcast::<PyTrack>() {
        let mut t = t.get().inner.clone();
        viewsync_io::track::apply_gaps(&mut t, "track", gaps).map_err(io_err)?;
        return Ok(t);
    }
    if let Some(path) = path_arg(obj) {
        return crate::read(py, &path, None, 0, gaps);
    }
    Err(err(
        Kind::Input,
        format!(
            "expected a viewsync.Track or a path, got {}",
            obj.get_type().name().map_or("?".into(), |n| n.to_string())
        ),
    ))
}

/// A `str` or `os.PathLike` as a path.
pub fn path_arg(obj: &Bound<'_, PyAny>) -> Option<std::path::PathBuf> {
    if obj.is_instance_of::<PyString>() || obj.hasattr("__fspath__").unwrap_or(false) {
        obj.extract::<std::path::PathBuf>().ok()
    } else {
        None
    }
}
