//! The `mocap` command-line tool.
fn main() {}
