//! `humotion eval`: the paper's evaluation end to end (sampling density, fPC against the
//! DMP on the four obstacle classes, the arm on the daily-living tasks), its statistics and
//! its report.

pub mod stats;
