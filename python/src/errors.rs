//! One Python exception class per kind of library error, chosen here in Rust from the typed
//! error (as polars maps its errors): the classes live in `viewsync._errors` (plain Python, so
//! that `InputError` can also be a `ValueError`), Ctrl-C's cancellation is a
//! `KeyboardInterrupt`.
use pyo3::exceptions::{PyKeyboardInterrupt, PyRuntimeError};
use pyo3::prelude::*;
use pyo3::types::PyType;

/// The kinds, each a class of `viewsync._errors`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// A malformed input, mismatched shapes, an unknown option: `InputError` (a `ValueError`).
    Input,
    /// The views' geometry cannot be estimated: `GeometryError`.
    Geometry,
    /// The recordings do not overlap: `NoOverlapError`.
    NoOverlap,
    /// The pose runtime is missing or failed: `PoseError`.
    Pose,
    /// The call was cancelled (Ctrl-C): `KeyboardInterrupt`.
    Cancelled,
}

impl Kind {
    fn class(self) -> &'static str {
        match self {
            Kind::Input => "InputError",
            Kind::Geometry => "GeometryError",
            Kind::NoOverlap => "NoOverlapError",
            Kind::Pose => "PoseError",
            Kind::Cancelled => "KeyboardInterrupt",
        }
    }
}

/// The exception of `kind` with `message`.
pub fn err(kind: Kind, message: impl Into<String>) -> PyErr {
    let message = message.into();
    if kind == Kind::Cancelled {
        return PyKeyboardInterrupt::new_err(message);
    }
    Python::with_gil(|py| {
        let class = py
            .import("viewsync._errors")
            .and_then(|m| m.getattr(kind.class()))
            .and_then(|c| c.downcast_into::<PyType>().map_err(PyErr::from));
        match class {
            Ok(c) => PyErr::from_type(c, message),
            Err(e) => PyRuntimeError::new_err(format!("{message} (viewsync._errors: {e})")),
        }
    })
}

/// The kind of a pipeline error.
pub fn pipeline_kind(e: &viewsync_pipeline::Error) -> Kind {
    use viewsync_core::error::CoreError;
    use viewsync_pipeline::Error as E;
    match e {
        E::Cancelled | E::Core(CoreError::Cancelled) => Kind::Cancelled,
        E::Core(CoreError::NoOverlap { .. }) => Kind::NoOverlap,
        E::Core(CoreError::TooFewAnchors { .. } | CoreError::DegenerateAnchors(_)) => Kind::Geometry,
        E::Core(CoreError::InvalidOption(_) | CoreError::InvalidWindow(_) | CoreError::TooLarge(_)) => Kind::Input,
        E::Core(_) => Kind::Geometry,
        E::Pair { source, .. } => pipeline_kind(source),
        _ => Kind::Input,
    }
}

/// A pipeline error as its exception.
pub fn pipeline_err(e: viewsync_pipeline::Error) -> PyErr {
    err(pipeline_kind(&e), e.to_string())
}

/// A vision error (pose) as its exception.
pub fn vision_err(e: viewsync_vision::VisionError) -> PyErr {
    use viewsync_vision::VisionError as V;
    fn kind(e: &V) -> Kind {
        match e {
            V::Video { source, .. } | V::Point { source, .. } => kind(source),
            V::Cancelled => Kind::Cancelled,
            V::Io(_) | V::Types(_) | V::Options { .. } | V::Input(_) => Kind::Input,
            V::Pipeline(p) => pipeline_kind(p),
            _ => Kind::Pose,
        }
    }
    err(kind(&e), e.to_string())
}

/// A file-format error as its exception (always an input error).
pub fn io_err(e: impl std::fmt::Display) -> PyErr {
    err(Kind::Input, e.to_string())
}
