//! Not a library: see this crate's `Cargo.toml`. It only pins the features of shared
//! dependencies, so that the builds of the binary, the test suite and the Python module share
//! their compiled crates.
