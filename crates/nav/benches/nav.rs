//! Benchmarks of hirl-nav (filled in below).
fn main() {}
