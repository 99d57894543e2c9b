//! The per-segment building blocks the encoders and decoders share, public
//! for benchmarks and for embedding one step in another pipeline: rotation
//! vectors, the projection onto a joint's DOFs, predictors, the step grid
//! of an error bound, the residual coder configuration and the symbol
//! alphabets. Using them as the codec does gives the codec's bits.

pub use crate::core::predict::{exp, log, Dofs, Predictor, MODES, PRIMITIVE_FRAMES, TMODES};
pub use crate::core::residual::{grid_for, residual_coder, CLASSES, GRID_LEN, GRID_MIN_REL};
