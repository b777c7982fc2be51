//! ppsmc-sim
