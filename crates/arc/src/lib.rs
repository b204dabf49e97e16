//! Active roll control (ARC) for the 14-DOF car, written the way a controller on an ECU
//! embeds symdyn's output: `#![no_std]`, no allocation, and the generated model
//! ([`vehicle`], from `model-spec/vehicle/vehicle14_magic_formula.model`) made at build
//! time by `symdyn_codegen::Builder` in `build.rs` and placed with `include!`.
//!
//! The control law (../shared/reference/vehicle14.md): a roll moment
//! `M = -m_s a_y h_phi - (k_p phi + k_i ∫phi + k_d dphi)`, saturated at `m_max`, split
//! over the axles as `F_a,fl = -F_a,fr = lambda_f M / t_f`,
//! `F_a,rl = -F_a,rr = (1 - lambda_f) M / t_r`. The feed-forward term cancels the
//! lateral-acceleration roll moment of the model's roll equation exactly; the PID
//! removes what remains (the gravity term, transients, the sample-and-hold delay).
//!
//! Default gains, chosen against the passive roll stiffness
//! `K_phi = 62 858 N m/rad` and roll inertia `I_xx = 900 kg m^2` of the default car:
//! `k_p = 60 000 N m/rad` roughly doubles the roll stiffness, `k_d = 6 000 N m s/rad`
//! adds to the passive roll damping (about 5 600 N m s/rad) so the roll mode stays
//! well damped, `k_i = 40 000 N m/(rad s)` removes the steady remainder within about
//! a second, and `m_max = 20 000 N m` is an actuator limit (about 0.9 g of roll moment).

#![no_std]

// The generated 14-DOF model (Magic Formula tyres), `no_std` flavour: `pub mod vehicle`,
// written by build.rs through symdyn's build API.
include!(concat!(env!("OUT_DIR"), "/vehicle.rs"));

/// Controller gains and limits.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Gains {
    /// Proportional gain on roll angle [N m/rad].
    pub kp: f64,
    /// Integral gain [N m/(rad s)].
    pub ki: f64,
    /// Derivative gain on roll rate [N m s/rad].
    pub kd: f64,
    /// Front share of the roll moment, in [0, 1].
    pub lambda_f: f64,
    /// Whether the lateral-acceleration roll moment is fed forward.
    pub feed_forward: bool,
    /// Actuator limit on the total roll moment [N m].
    pub m_max: f64,
}

impl Gains {
    /// Default `kp`.
    pub fn default_kp() -> f64 {
        60_000.0
    }
    /// Default `ki`.
    pub fn default_ki() -> f64 {
        40_000.0
    }
    /// Default `kd`.
    pub fn default_kd() -> f64 {
        6_000.0
    }
    /// Default `lambda_f`: front share equal to the front roll-stiffness share.
    pub fn default_lambda_f() -> f64 {
        0.54
    }
}

impl Default for Gains {
    fn default() -> Self {
        Gains {
            kp: Self::default_kp(),
            ki: Self::default_ki(),
            kd: Self::default_kd(),
            lambda_f: Self::default_lambda_f(),
            feed_forward: true,
            m_max: 20_000.0,
        }
    }
}

/// What the controller measures: lateral acceleration (accelerometer), roll angle and
/// roll rate (gyro).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Sensors {
    /// Lateral acceleration [m/s^2].
    pub a_y: f64,
    /// Roll angle \[rad\].
    pub phi: f64,
    /// Roll rate [rad/s].
    pub dphi: f64,
}

/// The ARC controller: a discrete PID with feed-forward, run every `dt`.
#[derive(Clone, Copy, Debug)]
pub struct ArcController {
    gains: Gains,
    m_s: f64,
    h_phi: f64,
    t_f: f64,
    t_r: f64,
    integral: f64,
    /// The last roll moment commanded [N m].
    pub moment: f64,
}

/// Where roll angle and rate are in the generated state vector.
pub const PHI: usize = vehicle::state::phi;
/// Roll rate index.
pub const DPHI: usize = vehicle::state::dphi;
/// Lateral acceleration index in the generated outputs.
pub const A_Y: usize = vehicle::output::a_y;

impl ArcController {
    /// A controller for the car with parameters `p` (mass and geometry are read from
    /// the generated `Params`, so a changed spec cannot drift from the controller).
    pub fn new(gains: Gains, p: &vehicle::Params) -> Self {
        ArcController {
            gains,
            m_s: p.m_s,
            h_phi: p.h - p.h_rc,
            t_f: p.t_f,
            t_r: p.t_r,
            integral: 0.0,
            moment: 0.0,
        }
    }

    /// The sensor values of the generated model at `(t, x, u)`: what a virtual sensor
    /// (or a test bench) gives the controller.
    pub fn sense(
        t: f64,
        x: &[f64; vehicle::N_STATES],
        u: &[f64; vehicle::N_INPUTS],
        p: &vehicle::Params,
    ) -> Sensors {
        let mut y = [0.0; vehicle::N_OUTPUTS];
        vehicle::outputs(t, x, u, p, &mut y);
        Sensors {
            a_y: y[A_Y],
            phi: x[PHI],
            dphi: x[DPHI],
        }
    }

    /// One control period of length `dt`: the actuator forces `[fl, fr, rl, rr]` \[N\]
    /// (upward on the body), to hold until the next call.
    pub fn update(&mut self, dt: f64, s: Sensors) -> [f64; 4] {
        let g = &self.gains;
        let ff = if g.feed_forward {
            -self.m_s * s.a_y * self.h_phi
        } else {
            0.0
        };
        let pid = g.kp * s.phi + g.ki * self.integral + g.kd * s.dphi;
        let raw = ff - pid;
        let m = raw.clamp(-g.m_max, g.m_max);
        // Anti-windup: integrate only while the actuator is not saturated.
        if m == raw {
            self.integral += s.phi * dt;
        }
        self.moment = m;
        let front = g.lambda_f * m / self.t_f;
        let rear = (1.0 - g.lambda_f) * m / self.t_r;
        [front, -front, rear, -rear]
    }

    /// Forgets the integral (a new manoeuvre).
    pub fn reset(&mut self) {
        self.integral = 0.0;
        self.moment = 0.0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn forces_make_the_commanded_roll_moment_and_no_heave_or_pitch() {
        let p = vehicle::Params::default();
        let mut c = ArcController::new(Gains::default(), &p);
        let f = c.update(
            0.005,
            Sensors {
                a_y: 5.0,
                phi: 0.01,
                dphi: 0.0,
            },
        );
        // Roll moment of the forces as in the roll equation: (t/2)(F_l - F_r) per axle.
        let m = 0.5 * p.t_f * (f[0] - f[1]) + 0.5 * p.t_r * (f[2] - f[3]);
        let want = -p.m_s * 5.0 * (p.h - p.h_rc) - 60_000.0 * 0.01;
        assert!((m - want).abs() < 1e-9 * want.abs(), "{m} vs {want}");
        assert!((f.iter().sum::<f64>()).abs() < 1e-9, "no heave force");
        assert!((p.a * (f[0] + f[1]) - p.b * (f[2] + f[3])).abs() < 1e-9);
    }

    #[test]
    fn saturates_and_stops_integrating() {
        let p = vehicle::Params::default();
        let mut c = ArcController::new(Gains::default(), &p);
        let s = Sensors {
            a_y: 50.0,
            phi: 0.1,
            dphi: 0.0,
        };
        c.update(0.01, s);
        assert_eq!(c.moment, -20_000.0);
        c.update(0.01, s);
        assert_eq!(c.integral, 0.0, "no wind-up while saturated");
    }

    #[test]
    fn senses_through_the_generated_outputs() {
        let p = vehicle::Params::default();
        // Every state distinct, so a wrong index cannot read the right value.
        let mut x = vehicle::X0;
        for (k, v) in x.iter_mut().enumerate() {
            *v += 0.001 * (k as f64 + 1.0);
        }
        x[vehicle::state::v_x] = 20.0;
        x[vehicle::state::phi] = 0.05;
        x[vehicle::state::dphi] = -0.2;
        let mut u = [0.0; vehicle::N_INPUTS];
        u[vehicle::input::delta_sw] = 0.5;
        let s = ArcController::sense(0.0, &x, &u, &p);
        assert_eq!(s.phi, 0.05);
        assert_eq!(s.dphi, -0.2);
        let mut y = [0.0; vehicle::N_OUTPUTS];
        vehicle::outputs(0.0, &x, &u, &p, &mut y);
        assert_eq!(s.a_y, y[vehicle::output::a_y]);
        assert!(s.a_y.abs() > 0.1, "cornering: {}", s.a_y);
    }
}
