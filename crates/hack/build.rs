//! Empty: a package's build dependencies take part in the build only when it has a build script.
fn main() {}
