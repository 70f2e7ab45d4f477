//! Why a value could not be built.
use thiserror::Error;

/// A value that breaks a type's invariant (what is wrong is in the message).
#[derive(Debug, Clone, PartialEq, Eq, Error)]
#[non_exhaustive]
pub enum TypesError {
    /// Lengths that must agree do not.
    #[error("{what}: expected {expected} values, found {found}")]
    Shape {
        /// What was being built.
        what: &'static str,
        /// The length the invariant requires.
        expected: usize,
        /// The length given.
        found: usize,
    },
    /// A value outside its domain (named in the message).
    #[error("{0}")]
    Invalid(String),
}
