//! A sideslip estimator (extended Kalman filter) for the 14-DOF car's sensors, written the
//! way an ESC embeds symdyn's output: `#![no_std]`, fixed sizes, no allocation, no panic.
//!
//! Its model is its own: the planar single-track model `model-spec/estimator/planar3.model`
//! (states v_x, v_y, r; inputs the measured steering-wheel angle and longitudinal
//! acceleration; Dugoff lateral forces at static axle loads), generated at build time
//! (`build.rs`, `symdyn_codegen::Builder`: `no_std`, only rhs, jacobian, input_jacobian,
//! outputs and output_jacobian) as [`planar3`].
//!
//! Per control period `h` (../shared/reference/estimation.md):
//! predict `x⁻ = Φ(x, u)` with the runtime's RK4 map and its exact `A_d`, `B_d`,
//! `P⁻ = A_d P A_dᵀ + B_d R_u B_dᵀ + Q h` (the input sensors' noise enters through `B_d`);
//! correct with `z = (a_y, r, ω_fl, ω_fr, ω_rl, ω_rr)`, `H` from `output_jacobian`,
//! `K = P⁻Hᵀ(HP⁻Hᵀ + R)⁻¹` by Cholesky, and the Joseph form for `P`.
//!
//! `Q` (model mismatch: load transfer, combined slip, roll and pitch the planar model
//! lacks) was tuned once on the `step_steer_30` and `j_turn` scenarios, not on the ones
//! the estimator is reported on.
//!
//! Driving straight at 20 m/s with the filter started at 18 m/s: the wheel speeds pull
//! `v_x` to the truth, sideslip stays zero, and a broken sensor is refused, not absorbed:
//!
//! ```
//! use symdyn_estimator::{planar3, EkfError, Measurement, Noise, SideslipEkf, Tuning};
//!
//! let p = planar3::Params::default();
//! let (h, v) = (0.01, 20.0);
//! let mut ekf = SideslipEkf::new(p, h, 18.0, Noise::default(), Tuning::default(), true)
//!     .expect("a valid period");
//! let z = Measurement { a_y: 0.0, a_x: 0.0, r: 0.0, omega: [v / p.R_e; 4], delta_sw: 0.0 };
//! for _ in 0..200 {
//!     ekf.step(&z).expect("finite measurements");
//! }
//! assert!((ekf.state()[0] - v).abs() < 0.05, "{:?}", ekf.state());
//! assert!(ekf.beta().abs() < 1e-9);
//!
//! let before = ekf.state();
//! let broken = Measurement { r: f64::NAN, ..z };
//! assert_eq!(ekf.step(&broken), Err(EkfError::NonFinite));
//! assert_eq!(ekf.state(), before);
//! ```

#![no_std]

use nalgebra::{SMatrix, SVector};
use symdyn_runtime::discrete::{Discrete, DiscreteError, DiscreteMethod, GeneratedModel};
use symdyn_runtime::generated_model;

// The generated planar model (`no_std` flavour): `pub mod planar3`, written by build.rs
// through symdyn's build API.
include!(concat!(env!("OUT_DIR"), "/planar3.rs"));

use planar3 as m;

const N: usize = m::N_STATES;
const NU: usize = m::N_INPUTS;
/// Measurements used in the correction: a_y, r and the four wheel speeds.
const NZ: usize = 6;
/// Their rows in the model's outputs.
const Z_ROWS: [usize; NZ] = [
    m::output::a_y_m,
    m::output::r_m,
    m::output::omega_fl,
    m::output::omega_fr,
    m::output::omega_rl,
    m::output::omega_rr,
];

/// One sample of the sensors.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Measurement {
    /// Lateral acceleration at the CG, body frame, with the gravity component of roll
    /// [m/s²].
    pub a_y: f64,
    /// Longitudinal acceleration, body frame [m/s²].
    pub a_x: f64,
    /// Yaw rate [rad/s].
    pub r: f64,
    /// Wheel speeds fl, fr, rl, rr [rad/s].
    pub omega: [f64; 4],
    /// Steering-wheel angle \[rad\].
    pub delta_sw: f64,
}

/// Standard deviations of the sensors' noise (the defaults of estimation.md).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Noise {
    /// Lateral accelerometer [m/s²].
    pub a_y: f64,
    /// Longitudinal accelerometer [m/s²].
    pub a_x: f64,
    /// Yaw-rate gyro [rad/s].
    pub r: f64,
    /// Wheel speeds [rad/s].
    pub omega: f64,
    /// Steering-wheel angle \[rad\].
    pub delta_sw: f64,
}

impl Default for Noise {
    fn default() -> Self {
        let deg = core::f64::consts::PI / 180.0;
        Noise {
            a_y: 0.05,
            a_x: 0.05,
            r: 0.2 * deg,
            omega: 0.1,
            delta_sw: 0.1 * deg,
        }
    }
}

impl Noise {
    /// Every σ times `k`.
    pub fn scaled(self, k: f64) -> Self {
        Noise {
            a_y: self.a_y * k,
            a_x: self.a_x * k,
            r: self.r * k,
            omega: self.omega * k,
            delta_sw: self.delta_sw * k,
        }
    }
}

/// How much the estimator trusts its model (process noise spectral densities, per
/// second) and the free-rolling assumption of the wheel speeds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tuning {
    /// Process noise of v_x, v_y [m²/s³], r [rad²/s³] and the stiffness scale [1/s].
    pub q: [f64; N],
    /// Wheel slip the wheel-speed model tolerates (fraction of ω, added to their σ).
    pub slip: f64,
    /// Lateral-acceleration model error (added to the sensor's σ) [m/s²].
    pub a_y_model: f64,
}

impl Default for Tuning {
    fn default() -> Self {
        Tuning {
            q: [0.05, 0.02, 0.002, 0.01],
            slip: 0.004,
            a_y_model: 0.3,
        }
    }
}

/// Why a step failed (the estimator keeps its previous estimate).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum EkfError {
    /// The discrete map failed (bad step, non-finite state).
    Map(DiscreteError),
    /// The innovation covariance is not positive definite (non-finite measurements).
    Innovation,
    /// A measurement is not finite.
    NonFinite,
}

impl core::fmt::Display for EkfError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            EkfError::Map(e) => write!(f, "prediction: {e}"),
            EkfError::Innovation => {
                f.write_str("the innovation covariance is not positive definite")
            }
            EkfError::NonFinite => f.write_str("a measurement is not finite"),
        }
    }
}

impl core::error::Error for EkfError {}

/// The extended Kalman filter on the planar model.
#[derive(Clone, Copy)]
pub struct SideslipEkf {
    map: Discrete<GeneratedModel<m::Params, N, NU>, N, NU>,
    x: [f64; N],
    p: SMatrix<f64, N, N>,
    noise: Noise,
    tuning: Tuning,
    updates: bool,
    u_prev: Option<[f64; NU]>,
}

impl SideslipEkf {
    /// An estimator with model parameters `params`, control period `h`, starting at
    /// speed `v_x0` driving straight; `updates = false` runs the model open loop
    /// (prediction only), the baseline the corrections are judged against.
    pub fn new(
        params: m::Params,
        h: f64,
        v_x0: f64,
        noise: Noise,
        tuning: Tuning,
        updates: bool,
    ) -> Result<Self, EkfError> {
        let map = Discrete::new(generated_model!(m, params), DiscreteMethod::Rk4, h)
            .map_err(EkfError::Map)?;
        let mut p = SMatrix::<f64, N, N>::zeros();
        p[(0, 0)] = 0.5f64 * 0.5;
        p[(1, 1)] = 0.1f64 * 0.1;
        p[(2, 2)] = 0.01f64 * 0.01;
        p[(3, 3)] = 0.2f64 * 0.2;
        Ok(SideslipEkf {
            map,
            x: [v_x0, 0.0, 0.0, 1.0],
            p,
            noise,
            tuning,
            updates,
            u_prev: None,
        })
    }

    /// The estimate (v_x, v_y, r, cornering-stiffness scale).
    pub fn state(&self) -> [f64; N] {
        self.x
    }

    /// The estimated sideslip at the CG \[rad\].
    pub fn beta(&self) -> f64 {
        libm::atan2(self.x[1], self.x[0].max(1.0))
    }

    /// The estimate's covariance.
    pub fn covariance(&self) -> [[f64; N]; N] {
        let mut out = [[0.0; N]; N];
        for (i, row) in out.iter_mut().enumerate() {
            for (j, v) in row.iter_mut().enumerate() {
                *v = self.p[(i, j)];
            }
        }
        out
    }

    /// One control period: predict over the last period with the inputs measured at its
    /// start, then correct with `z` (the sensors now). On an error the estimate is kept.
    pub fn step(&mut self, z: &Measurement) -> Result<(), EkfError> {
        let finite = [z.a_y, z.a_x, z.r, z.delta_sw]
            .iter()
            .chain(&z.omega)
            .all(|v| v.is_finite());
        if !finite {
            return Err(EkfError::NonFinite);
        }
        let (mut x, mut p) = (self.x, self.p);
        if let Some(u) = self.u_prev {
            self.predict(&u, &mut x, &mut p)?;
        }
        if self.updates {
            self.correct(z, &[z.delta_sw, z.a_x], &mut x, &mut p)?;
        }
        self.x = x;
        self.p = p;
        self.u_prev = Some([z.delta_sw, z.a_x]);
        Ok(())
    }

    fn predict(
        &self,
        u: &[f64; NU],
        x: &mut [f64; N],
        p: &mut SMatrix<f64, N, N>,
    ) -> Result<(), EkfError> {
        let (mut x1, mut ad, mut bd) = ([0.0; N], [[0.0; N]; N], [[0.0; NU]; N]);
        self.map
            .step_with_sensitivities(0.0, x, u, &mut x1, &mut ad, &mut bd)
            .map_err(EkfError::Map)?;
        let a = SMatrix::<f64, N, N>::from_fn(|i, j| ad[i][j]);
        let b = SMatrix::<f64, N, NU>::from_fn(|i, j| bd[i][j]);
        let ru = SMatrix::<f64, NU, NU>::from_diagonal(&SVector::from([
            self.noise.delta_sw * self.noise.delta_sw,
            self.noise.a_x * self.noise.a_x,
        ]));
        let h = self.map.h();
        let q = SMatrix::<f64, N, N>::from_diagonal(&SVector::from(self.tuning.q)) * h;
        *p = a * *p * a.transpose() + b * ru * b.transpose() + q;
        *x = x1;
        Ok(())
    }

    fn correct(
        &self,
        z: &Measurement,
        u: &[f64; NU],
        x: &mut [f64; N],
        p: &mut SMatrix<f64, N, N>,
    ) -> Result<(), EkfError> {
        let params = &self.map.model.params;
        let mut y = [0.0; m::N_OUTPUTS];
        m::outputs(0.0, x, u, params, &mut y);
        let mut c = [[0.0; N]; m::N_OUTPUTS];
        m::output_jacobian(0.0, x, u, params, &mut c);
        let meas = [z.a_y, z.r, z.omega[0], z.omega[1], z.omega[2], z.omega[3]];
        let hm = SMatrix::<f64, NZ, N>::from_fn(|i, j| c[Z_ROWS[i]][j]);
        let innov = SVector::<f64, NZ>::from_fn(|i, _| meas[i] - y[Z_ROWS[i]]);
        let (n, t) = (self.noise, self.tuning);
        let mut r = SMatrix::<f64, NZ, NZ>::zeros();
        r[(0, 0)] = n.a_y * n.a_y + t.a_y_model * t.a_y_model;
        r[(1, 1)] = n.r * n.r;
        for k in 0..4 {
            let slip = t.slip * z.omega[k];
            r[(2 + k, 2 + k)] = n.omega * n.omega + slip * slip;
        }
        let s = hm * *p * hm.transpose() + r;
        let chol = s.cholesky().ok_or(EkfError::Innovation)?;
        // K = P Hᵀ S⁻¹, as the solve Kᵀ = S⁻¹ H P (S and P symmetric).
        let k = chol.solve(&(hm * *p)).transpose();
        let dx = k * innov;
        for i in 0..N {
            x[i] += dx[i];
        }
        let ikh = SMatrix::<f64, N, N>::identity() - k * hm;
        *p = ikh * *p * ikh.transpose() + k * r * k.transpose();
        Ok(())
    }
}
