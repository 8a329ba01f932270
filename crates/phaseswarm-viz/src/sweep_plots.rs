//! Plots of sweep results (owned by the sweep work; empty for now).
