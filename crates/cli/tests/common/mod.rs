//! Helpers shared by the binary's test suites (`cli`, `video`): each suite uses some of them.
#![allow(dead_code)]
use std::path::Path;
use std::process::{Command, Output};

/// The `viewsync` binary under test.
pub fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_viewsync"))
}

/// Runs the binary with `args`.
pub fn run(args: &[&str]) -> Output {
    bin().args(args).output().expect("run viewsync")
}

/// Runs the binary and fails the test, with the arguments and stderr, unless it succeeds.
pub fn run_ok(args: &[&str]) -> Output {
    let out = run(args);
    assert!(
        out.status.success(),
        "viewsync {} failed: {}",
        args.join(" "),
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

/// [`run_ok`]'s standard output.
pub fn ok(args: &[&str]) -> String {
    String::from_utf8_lossy(&run_ok(args).stdout).into_owned()
}

/// A path as a command-line argument.
pub fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}
