//! The named studies.
