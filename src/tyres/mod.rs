//! Tyre property files: the .tir reader, its checks and warnings, and the evaluator of
//! the Magic Formula tyre they fill.

pub mod tyre;
