//! Measured data and the fit: CSV channels and windows, parameter files, and the
//! replay and Levenberg-Marquardt fit of any generated model along measured inputs.

pub mod fit;
pub mod measured;
pub mod params;
