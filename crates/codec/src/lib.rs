//! Facade wiring the mocap codec stages together (not built yet).
