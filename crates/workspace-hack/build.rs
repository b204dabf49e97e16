//! Empty: a build script makes the build-dependencies (host features) count.
fn main() {}
