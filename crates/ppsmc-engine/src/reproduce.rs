//! The engine of `ppsmc reproduce` (filled in by the next commit).
