//! Project automation tasks (`cargo xtask ...`).
fn main() {}
