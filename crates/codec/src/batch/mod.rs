//! The batch path: a whole clip into one versioned, CRC-checked container
//! ([`container`](crate::container)) and back.

pub(crate) mod decoder;
pub(crate) mod encoder;
pub(crate) mod sampler;
