//! The results as pyo3 classes holding the Rust values: `Alignment`, `SyncResult`,
//! `CoachReport`, `Ranking`. Arrays are numpy arrays; reports are the serde values the command
//! line writes, given as dicts; every class pickles (Dask moves them between processes).
use crate::errors::{err, Kind};
use numpy::{PyArray1, PyArray2, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyTuple};
use viewsync_pipeline::sync::{PairTiming, Summary};
use viewsync_pipeline::{AlignOutput, AlignReport, Mapping, PathRow, TimeModel};

/// A serde value as Python objects (dicts, lists, numbers, strings, None).
pub fn to_py(py: Python<'_>, v: &serde_json::Value) -> PyResult<PyObject> {
    use serde_json::Value as V;
    Ok(match v {
        V::Null => py.None(),
        V::Bool(b) => b.into_pyobject(py)?.to_owned().into_any().unbind(),
        V::Number(n) => match n.as_i64() {
            Some(i) => i.into_pyobject(py)?.into_any().unbind(),
            None => n.as_f64().unwrap_or(f64::NAN).into_pyobject(py)?.into_any().unbind(),
        },
        V::String(s) => s.into_pyobject(py)?.into_any().unbind(),
        V::Array(a) => PyList::new(py, a.iter().map(|x| to_py(py, x)).collect::<PyResult<Vec<_>>>()?)?
            .into_any()
            .unbind(),
        V::Object(o) => {
            let d = PyDict::new(py);
            for (k, x) in o {
                d.set_item(k, to_py(py, x)?)?;
            }
            d.into_any().unbind()
        }
    })
}

/// Python objects (as [`to_py`] gives them) back as a serde value; floats exactly.
pub fn from_py(v: &Bound<'_, PyAny>) -> PyResult<serde_json::Value> {
    use pyo3::types::{PyBool, PyFloat, PyInt, PyString};
    use serde_json::Value as V;
    Ok(if v.is_none() {
        V::Null
    } else if v.is_instance_of::<PyBool>() {
        V::Bool(v.extract()?)
    } else if v.is_instance_of::<PyInt>() {
        V::from(v.extract::<i64>()?)
    } else if v.is_instance_of::<PyFloat>() {
        serde_json::Number::from_f64(v.extract()?).map_or(V::Null, V::Number)
    } else if v.is_instance_of::<PyString>() {
        V::String(v.extract()?)
    } else if let Ok(d) = v.downcast::<PyDict>() {
        let mut o = serde_json::Map::new();
        for (k, x) in d.iter() {
            o.insert(k.extract()?, from_py(&x)?);
        }
        V::Object(o)
    } else {
        V::Array(v.try_iter()?.map(|x| from_py(&x?)).collect::<PyResult<_>>()?)
    })
}

fn json<T: serde::Serialize>(v: &T) -> PyResult<serde_json::Value> {
    serde_json::to_value(v).map_err(|e| err(Kind::Input, e.to_string()))
}

/// The result of :func:`align`: ``path`` (``(n, 2)`` int array of frame pairs, monotone),
/// ``costs``, ``mapping`` (``(frames of A, 2)``: A's frame and B's fractional time),
/// ``offset``, ``rate`` (``frame_b = offset + rate · frame_a``), ``confidence``,
/// ``time_model``, ``fundamental_matrix``, ``warnings`` and ``report`` (the ``--report`` JSON
/// as a dict).
#[pyclass(name = "Alignment", module = "viewsync", frozen)]
#[derive(Clone)]
pub struct PyAlignment {
    pub rows: Vec<PathRow>,
    pub mapping: Mapping,
    pub report: AlignReport,
}

impl PyAlignment {
    pub fn of(out: &AlignOutput) -> Self {
        Self {
            rows: out.rows.clone(),
            mapping: out.mapping.clone(),
            report: out.report(),
        }
    }

    /// What the timeline needs of this alignment.
    pub fn timing(&self) -> PyResult<PairTiming> {
        let time_model = match self.report.time_model.parse::<TimeModel>() {
            Ok(m) if m != TimeModel::Auto => m,
            _ => {
                return Err(err(
                    Kind::Input,
                    format!("time model '{}': affine or warp", self.report.time_model),
                ))
            }
        };
        let line = self.report.offset_frames.zip(self.report.rate);
        Ok(PairTiming::new(
            time_model,
            line,
            self.report.confidence.unwrap_or(0.0),
            self.mapping.clone(),
        ))
    }
}

#[pymethods]
impl PyAlignment {
    /// Frame pairs ``(frame_a, frame_b)``, ``(n, 2)`` int64.
    #[getter]
    fn path<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<i64>>> {
        let flat: Vec<i64> = self.rows.iter().flat_map(|r| [r.frame_a, r.frame_b]).collect();
        PyArray1::from_vec(py, flat).reshape([self.rows.len(), 2])
    }

    /// Each step's local cost.
    #[getter]
    fn costs<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_vec(py, self.rows.iter().map(|r| r.cost).collect())
    }

    /// A's frames and B's fractional times, ``(frames of A, 2)``.
    #[getter]
    fn mapping<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let m = &self.mapping;
        let flat: Vec<f64> = m
            .frame_a
            .iter()
            .zip(&m.frame_b)
            .flat_map(|(&a, &b)| [a as f64, b])
            .collect();
        PyArray1::from_vec(py, flat).reshape([m.frame_a.len(), 2])
    }

    /// The alignment report (FORMATS.md, "Alignment report") as a dict.
    #[getter]
    fn report(&self, py: Python<'_>) -> PyResult<PyObject> {
        to_py(py, &json(&self.report)?)
    }

    /// ``frame_b = offset + rate · frame_a``: the offset (None when unknown).
    #[getter]
    fn offset(&self) -> Option<f64> {
        self.report.offset_frames
    }

    /// The rate (None when unknown).
    #[getter]
    fn rate(&self) -> Option<f64> {
        self.report.rate
    }

    /// ``time_b = offset_seconds + rate_seconds · time_a`` on the cameras' clocks, where both
    /// tracks have frame times or frame rates: the offset (None otherwise).
    #[getter]
    fn offset_seconds(&self) -> Option<f64> {
        self.report.offset_seconds
    }

    /// B's seconds per second of A (None without frame times or rates).
    #[getter]
    fn rate_seconds(&self) -> Option<f64> {
        self.report.rate_seconds
    }

    /// The confidence in 0..1 (None for methods that do not estimate one).
    #[getter]
    fn confidence(&self) -> Option<f64> {
        self.report.confidence
    }

    /// ``affine`` or ``warp``.
    #[getter]
    fn time_model(&self) -> String {
        self.report.time_model.clone()
    }

    /// F (``x_bᵀ F x_a = 0``), a 3×3 array, or None.
    #[getter]
    fn fundamental_matrix<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyArray2<f64>>>> {
        self.report
            .fundamental_matrix
            .map(|f| PyArray1::from_vec(py, f.iter().flatten().copied().collect()).reshape([3, 3]))
            .transpose()
    }

    /// Why the result may be untrustworthy (empty when it looks trustworthy).
    #[getter]
    fn warnings(&self) -> Vec<String> {
        self.report.warnings.clone()
    }

    /// The path as a DataFrame (``frame_a, frame_b, cost``, the alignment CSV's columns).
    fn to_pandas<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let d = PyDict::new(py);
        d.set_item(
            "frame_a",
            PyArray1::from_vec(py, self.rows.iter().map(|r| r.frame_a).collect()),
        )?;
        d.set_item(
            "frame_b",
            PyArray1::from_vec(py, self.rows.iter().map(|r| r.frame_b).collect()),
        )?;
        d.set_item("cost", self.costs(py))?;
        py.import("pandas")?.getattr("DataFrame")?.call1((d,))
    }

    fn __repr__(&self) -> String {
        let r = &self.report;
        format!(
            "Alignment({} steps, {}, offset {}, rate {}, confidence {})",
            self.rows.len(),
            r.time_model,
            r.offset_frames.map_or("None".into(), |o| format!("{o:.3}")),
            r.rate.map_or("None".into(), |o| format!("{o:.5}")),
            r.confidence.map_or("None".into(), |o| format!("{o:.3}")),
        )
    }

    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyTuple>)> {
        let py = slf.py();
        let a = slf.get();
        let rows: Vec<(i64, i64, f64)> = a.rows.iter().map(|r| (r.frame_a, r.frame_b, r.cost)).collect();
        // The report as Python values: floats travel exactly (a JSON text would round them).
        let report = to_py(py, &json(&a.report)?)?;
        let args = (rows, a.mapping.frame_a.clone(), a.mapping.frame_b.clone(), report).into_pyobject(py)?;
        Ok((py.import("viewsync._native")?.getattr("_alignment")?, args))
    }
}

/// Rebuilds a pickled `Alignment`.
#[pyfunction]
pub fn _alignment(
    rows: Vec<(i64, i64, f64)>,
    frame_a: Vec<i64>,
    frame_b: Vec<f64>,
    report: &Bound<'_, PyAny>,
) -> PyResult<PyAlignment> {
    let report: AlignReport =
        serde_json::from_value(from_py(report)?).map_err(|e| err(Kind::Input, format!("a pickled Alignment: {e}")))?;
    Ok(PyAlignment {
        rows: rows
            .into_iter()
            .map(|(frame_a, frame_b, cost)| PathRow { frame_a, frame_b, cost })
            .collect(),
        mapping: Mapping { frame_a, frame_b },
        report,
    })
}

/// N recordings on one timeline (:func:`sync`, :func:`timeline`): ``names``, ``reference``,
/// ``inconsistent`` (the names left out), ``to_reference`` (``(name, frame, reference_frame)``
/// rows), ``consistency`` (triples), ``median_consistency``, ``offsets`` (per sequence
/// ``offset_frames``, ``rate``, ``confidence``, when every pair is affine) and ``pairs`` (``(a,
/// b, Alignment)``). ``to_dict()`` is ``OUT/sync.json`` of ``viewsync sync`` plus the pairs;
/// ``result["offsets"]`` reads the dict.
#[pyclass(name = "SyncResult", module = "viewsync", frozen)]
#[derive(Clone)]
pub struct PySyncResult {
    pub summary: Summary,
    pub pairs: Vec<(String, String, PyAlignment)>,
}

#[pymethods]
impl PySyncResult {
    /// Sequence names, in input order.
    #[getter]
    fn names(&self) -> Vec<String> {
        self.summary.names.clone()
    }

    /// The reference's index.
    #[getter]
    fn reference(&self) -> usize {
        self.summary.reference
    }

    /// The names of the sequences that do not fit the others (left out of the timeline).
    #[getter]
    fn inconsistent(&self) -> Vec<String> {
        self.summary.inconsistent.clone()
    }

    /// ``(name, frame, reference_frame)`` rows.
    #[getter]
    fn to_reference(&self) -> Vec<(String, i64, f64)> {
        self.summary.to_reference.clone()
    }

    /// Every triple: ``names``, ``frames``, ``median_error``, ``mean_error``, ``max_error``.
    #[getter]
    fn consistency(&self, py: Python<'_>) -> PyResult<PyObject> {
        to_py(py, &json(&self.summary.consistency)?)
    }

    /// The median over triples of their median error, frames.
    #[getter]
    fn median_consistency(&self) -> f64 {
        self.summary.median_consistency
    }

    /// Per sequence ``name``, ``offset_frames``, ``rate``, ``confidence``; None unless every
    /// pair is affine.
    #[getter]
    fn offsets(&self, py: Python<'_>) -> PyResult<PyObject> {
        to_py(py, &json(&self.summary.offsets)?)
    }

    /// ``(a, b, Alignment)`` for every pair.
    #[getter]
    fn pairs(&self) -> Vec<(String, String, PyAlignment)> {
        self.pairs.clone()
    }

    /// Everything as plain Python values (the pairs' paths as lists, their reports as dicts).
    fn to_dict(&self, py: Python<'_>) -> PyResult<PyObject> {
        let mut v = json(&self.summary)?;
        let pairs: Vec<serde_json::Value> = self
            .pairs
            .iter()
            .map(|(a, b, al)| {
                Ok(serde_json::json!({
                    "a": a, "b": b,
                    "path": al.rows.iter().map(|r| [r.frame_a, r.frame_b]).collect::<Vec<_>>(),
                    "report": json(&al.report)?,
                }))
            })
            .collect::<PyResult<_>>()?;
        v["pairs"] = serde_json::Value::Array(pairs);
        to_py(py, &v)
    }

    fn __getitem__(&self, py: Python<'_>, key: &str) -> PyResult<PyObject> {
        let d = self.to_dict(py)?;
        d.bind(py).get_item(key).map(|v| v.unbind())
    }

    fn __eq__(&self, other: &Bound<'_, PyAny>) -> PyResult<PyObject> {
        let py = other.py();
        match other.downcast::<PySyncResult>() {
            Ok(o) => {
                let (x, y) = (self.to_dict(py)?, o.get().to_dict(py)?);
                Ok(x.bind(py)
                    .eq(y.bind(py))?
                    .into_pyobject(py)?
                    .to_owned()
                    .into_any()
                    .unbind())
            }
            Err(_) => Ok(py.NotImplemented()),
        }
    }

    fn __repr__(&self) -> String {
        format!(
            "SyncResult({} sequences, reference {}, median consistency {:.3}{})",
            self.summary.names.len(),
            self.summary
                .names
                .get(self.summary.reference)
                .map_or("?", String::as_str),
            self.summary.median_consistency,
            if self.summary.inconsistent.is_empty() {
                String::new()
            } else {
                format!(", inconsistent {}", self.summary.inconsistent.join(", "))
            }
        )
    }

    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyTuple>)> {
        let py = slf.py();
        let s = slf.get();
        let summary = to_py(py, &json(&s.summary)?)?;
        let args = (summary, s.pairs.clone()).into_pyobject(py)?;
        Ok((py.import("viewsync._native")?.getattr("_sync_result")?, args))
    }
}

/// Rebuilds a pickled `SyncResult`.
#[pyfunction]
pub fn _sync_result(summary: &Bound<'_, PyAny>, pairs: Vec<(String, String, PyAlignment)>) -> PyResult<PySyncResult> {
    let summary: Summary = serde_json::from_value(from_py(summary)?)
        .map_err(|e| err(Kind::Input, format!("a pickled SyncResult: {e}")))?;
    Ok(PySyncResult { summary, pairs })
}

/// A trainee compared with a master (:func:`coach`): ``pauses``, ``slower``, ``faster``,
/// ``deviations``, ``findings``, ``per_point``, ``noise_px``, ``fps``; ``to_dict()`` is the
/// command line's ``report.json``; ``report["findings"]`` reads the dict.
#[pyclass(name = "CoachReport", module = "viewsync", frozen)]
pub struct PyCoachReport {
    pub report: serde_json::Value,
}

#[pymethods]
impl PyCoachReport {
    /// Plain-language findings.
    #[getter]
    fn findings(&self, py: Python<'_>) -> PyResult<PyObject> {
        to_py(py, &self.report["findings"])
    }

    /// Trainee pauses (master and trainee frames, durations).
    #[getter]
    fn pauses(&self, py: Python<'_>) -> PyResult<PyObject> {
        to_py(py, &self.report["pauses"])
    }

    /// Stretches where the trainee is slower.
    #[getter]
    fn slower(&self, py: Python<'_>) -> PyResult<PyObject> {
        to_py(py, &self.report["slower"])
    }

    /// Stretches where the trainee is faster.
    #[getter]
    fn faster(&self, py: Python<'_>) -> PyResult<PyObject> {
        to_py(py, &self.report["faster"])
    }

    /// Movements that differ.
    #[getter]
    fn deviations(&self, py: Python<'_>) -> PyResult<PyObject> {
        to_py(py, &self.report["deviations"])
    }

    /// Per point, its median residual over the trainee sequence.
    #[getter]
    fn per_point(&self, py: Python<'_>) -> PyResult<PyObject> {
        to_py(py, &self.report["per_point"])
    }

    /// The robust residual scale the thresholds are built on.
    #[getter]
    fn noise_px(&self) -> f64 {
        self.report["noise_px"].as_f64().unwrap_or(f64::NAN)
    }

    /// The frame rate the durations use.
    #[getter]
    fn fps(&self) -> f64 {
        self.report["fps"].as_f64().unwrap_or(f64::NAN)
    }

    /// The report as a dict (``report.json``).
    fn to_dict(&self, py: Python<'_>) -> PyResult<PyObject> {
        to_py(py, &self.report)
    }

    fn __getitem__(&self, py: Python<'_>, key: &str) -> PyResult<PyObject> {
        self.to_dict(py)?.bind(py).get_item(key).map(|v| v.unbind())
    }

    fn __contains__(&self, key: &str) -> bool {
        self.report.get(key).is_some()
    }

    fn __repr__(&self) -> String {
        let n = |k: &str| self.report[k].as_array().map_or(0, Vec::len);
        format!(
            "CoachReport({} pauses, {} slower, {} faster, {} deviations)",
            n("pauses"),
            n("slower"),
            n("faster"),
            n("deviations")
        )
    }
}

/// The library ranked against a query (:func:`recognize`): a sequence of ``(label, name,
/// distance)``, nearest first (it compares equal to the list of them), with ``skipped``
/// (``(name, why)`` of the entries that could not be aligned) and ``pruned`` (names of the
/// entries the coarse level ruled out).
#[pyclass(name = "Ranking", module = "viewsync", frozen)]
pub struct PyRanking {
    pub ranked: Vec<(String, String, f64)>,
    pub skipped: Vec<(String, String)>,
    pub pruned: Vec<String>,
}

#[pymethods]
impl PyRanking {
    /// ``(label, name, distance)``, nearest first.
    #[getter]
    fn ranked(&self) -> Vec<(String, String, f64)> {
        self.ranked.clone()
    }

    /// ``(name, why)`` of the entries skipped.
    #[getter]
    fn skipped(&self) -> Vec<(String, String)> {
        self.skipped.clone()
    }

    /// Names of the entries ruled out by the coarse level.
    #[getter]
    fn pruned(&self) -> Vec<String> {
        self.pruned.clone()
    }

    fn __len__(&self) -> usize {
        self.ranked.len()
    }

    fn __iter__<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, pyo3::types::PyIterator>> {
        PyList::new(py, self.ranked.clone())?.as_any().try_iter()
    }

    fn __getitem__(&self, py: Python<'_>, k: &Bound<'_, PyAny>) -> PyResult<PyObject> {
        Ok(PyList::new(py, self.ranked.clone())?.as_any().get_item(k)?.unbind())
    }

    fn __eq__(&self, other: &Bound<'_, PyAny>) -> PyResult<PyObject> {
        let py = other.py();
        let mine = PyList::new(py, self.ranked.clone())?;
        if let Ok(o) = other.downcast::<PyRanking>() {
            let theirs = PyList::new(py, o.get().ranked.clone())?;
            return Ok(mine.eq(theirs)?.into_pyobject(py)?.to_owned().into_any().unbind());
        }
        if other.downcast::<PyList>().is_ok() || other.downcast::<PyTuple>().is_ok() {
            let theirs = PyList::new(py, other.try_iter()?.collect::<PyResult<Vec<_>>>()?)?;
            return Ok(mine.eq(theirs)?.into_pyobject(py)?.to_owned().into_any().unbind());
        }
        Ok(py.NotImplemented())
    }

    fn __repr__(&self) -> String {
        format!("Ranking({:?})", self.ranked)
    }
}
