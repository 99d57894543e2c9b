//! Per-joint motion-primitive database: clustering and DB format (not built yet).
