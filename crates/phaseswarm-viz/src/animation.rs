//! Animation frames of recorded runs (owned by the animation work; empty for now).
