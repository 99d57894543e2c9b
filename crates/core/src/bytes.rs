//! (filled in by the split)
