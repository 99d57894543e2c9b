//! Segmentation of joint rotation tracks at zero-crossings of angular acceleration (not built yet).
