//! The UW-SBEL Lower Fidelity Dynamic Models' 18- and 24-DOF cars (Sedan on TMeasyNr
//! tyres, HMMWV on TMeasy tyres with a torque converter), written as symdyn specs in
//! `model-spec/lfdm/` and generated here at build time. Each module has the generated
//! API's `rhs`, `position_rhs`, `outputs`, `rhs_and_outputs`, `Params` and the name and size constants; the
//! root crate's `lfdm` module drives them as their solver does.
//!
//! ```
//! use symdyn_lfdm_models::lfdm18_sedan as car;
//! let mut dx = [0.0; car::N_STATES];
//! let mut u = [0.0; car::N_INPUTS];
//! u[car::input::gear] = 0.0;
//! car::rhs(0.0, &car::X0, &u, &car::Params::DEFAULT, &mut dx);
//! // At rest with no throttle the car stays at rest.
//! assert!(dx.iter().all(|d| d.abs() < 1e-9));
//! ```

include!(concat!(env!("OUT_DIR"), "/sedan18.rs"));
include!(concat!(env!("OUT_DIR"), "/hmmwv18.rs"));
include!(concat!(env!("OUT_DIR"), "/sedan24.rs"));
include!(concat!(env!("OUT_DIR"), "/hmmwv24.rs"));
