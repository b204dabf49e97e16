//! Electronic stability control (ESC) for the 14-DOF car, written the way an ECU embeds
//! symdyn's output: `#![no_std]`, no allocation, and the generated reference model
//! ([`mod@reference`], from `model-spec/controllers/esc_reference.model`, the linear single
//! track) made at build time by `symdyn_codegen::Builder` in `build.rs`.
//!
//! The law, sampled every control period `dt`:
//! - the reference: the linear single track integrated one period (RK4 on the generated
//!   rhs) at the measured speed and road-wheel angle; its yaw rate limited by what the
//!   road can give, `|r_ref| ≤ mu g / v`;
//! - the yaw-moment request `M = -k_yaw dz(r - r_ref) + k_beta sign(beta)
//!   max(|beta| - beta_max, 0)`, `dz` a deadband (a positive sideslip, the velocity left
//!   of the heading, needs the nose turned left: a positive moment);
//! - one wheel braked: the side whose braking force turns the car the way `M` asks
//!   (right wheels turn it clockwise), the front wheel when `M` opposes the yaw rate
//!   (oversteer), the rear when it adds to it (understeer); the torque
//!   `|M| R_e / (t/2)`, limited to `torque_max` and released as the wheel's slip passes
//!   `slip_max / 2` (none at `slip_max`: the wheel-speed sensors do what ABS does, so a
//!   braked wheel keeps its lateral force).
//!
//! Below `v_min` the ESC is off and its reference follows the car.

#![no_std]

// The generated reference model, `no_std` flavour: `pub mod reference`.
include!(concat!(env!("OUT_DIR"), "/reference.rs"));

/// The controller's gains and limits.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tuning {
    /// Yaw moment per yaw-rate error outside the deadband [N m s/rad].
    pub k_yaw: f64,
    /// Deadband of the yaw-rate error [rad/s].
    pub deadband: f64,
    /// Yaw moment per sideslip beyond `beta_max` [N m/rad].
    pub k_beta: f64,
    /// The sideslip bound \[rad\].
    pub beta_max: f64,
    /// The largest brake torque on one wheel [N m].
    pub torque_max: f64,
    /// Below this speed the ESC is off [m/s].
    pub v_min: f64,
    /// The braked wheel's longitudinal slip at which its torque is fully released.
    pub slip_max: f64,
}

impl Default for Tuning {
    fn default() -> Self {
        Tuning {
            k_yaw: 20_000.0,
            deadband: 0.035,
            k_beta: 60_000.0,
            beta_max: 0.07,
            torque_max: 2_500.0,
            v_min: 15.0 / 3.6,
            slip_max: 0.2,
        }
    }
}

/// The car as the ESC knows it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Car {
    /// The reference model's parameters (mass, yaw inertia, axle positions and
    /// cornering stiffnesses).
    pub reference: reference::Params,
    /// Track widths (front, rear) \[m\].
    pub track: [f64; 2],
    /// Rolling radius \[m\].
    pub r_e: f64,
    /// Friction coefficient the reference is limited by.
    pub mu: f64,
    /// Gravity [m/s^2].
    pub g: f64,
}

/// What the ESC measures.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Sensors {
    /// Road-wheel angle \[rad\] (the steering-wheel sensor over the ratio).
    pub delta: f64,
    /// Speed [m/s].
    pub v_x: f64,
    /// Lateral velocity [m/s] (an estimate on a real car).
    pub v_y: f64,
    /// Yaw rate [rad/s].
    pub r: f64,
    /// Wheel spin rates fl, fr, rl, rr [rad/s].
    pub omega: [f64; 4],
}

/// The ESC: the reference's state and the last command.
#[derive(Clone, Copy, Debug)]
pub struct Esc {
    tuning: Tuning,
    car: Car,
    x: [f64; reference::N_STATES],
    /// The last yaw-rate reference [rad/s].
    pub r_ref: f64,
    /// The last yaw moment requested [N m].
    pub moment: f64,
}

impl Esc {
    /// An ESC for `car`.
    pub fn new(tuning: Tuning, car: Car) -> Self {
        Esc {
            tuning,
            car,
            x: [0.0; reference::N_STATES],
            r_ref: 0.0,
            moment: 0.0,
        }
    }

    /// One RK4 step of the reference over `dt` with the inputs held.
    fn advance(&mut self, dt: f64, u: &[f64; reference::N_INPUTS]) {
        let p = &self.car.reference;
        let f = |x: &[f64; 2]| {
            let mut d = [0.0; 2];
            reference::rhs(0.0, x, u, p, &mut d);
            d
        };
        let x = self.x;
        let k1 = f(&x);
        let k2 = f(&[x[0] + 0.5 * dt * k1[0], x[1] + 0.5 * dt * k1[1]]);
        let k3 = f(&[x[0] + 0.5 * dt * k2[0], x[1] + 0.5 * dt * k2[1]]);
        let k4 = f(&[x[0] + dt * k3[0], x[1] + dt * k3[1]]);
        for i in 0..2 {
            self.x[i] = x[i] + dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
    }

    /// One control period: the brake torques `[fl, fr, rl, rr]` [N m] to add to the
    /// driver's until the next call.
    pub fn update(&mut self, dt: f64, s: Sensors) -> [f64; 4] {
        let t = self.tuning;
        if s.v_x < t.v_min {
            // Off: the reference follows the car, so that it starts where the car is.
            self.x = [s.v_y, s.r];
            self.r_ref = s.r;
            self.moment = 0.0;
            return [0.0; 4];
        }
        self.advance(dt, &[s.delta, s.v_x]);
        let limit = self.car.mu * self.car.g / s.v_x;
        self.r_ref = self.x[reference::state::r].clamp(-limit, limit);
        let e = s.r - self.r_ref;
        let dz = if e.abs() > t.deadband {
            e - t.deadband * e.signum()
        } else {
            0.0
        };
        let beta = libm::atan2(s.v_y, s.v_x);
        let over = libm::fabs(beta) - t.beta_max;
        let m_beta = if over > 0.0 {
            t.k_beta * over * beta.signum()
        } else {
            0.0
        };
        let m = -t.k_yaw * dz + m_beta;
        self.moment = m;
        if m == 0.0 {
            return [0.0; 4];
        }
        // Front when the moment opposes the yaw (oversteer), rear when it adds to it.
        let front = m * s.r < 0.0;
        let half_track = 0.5 * self.car.track[if front { 0 } else { 1 }];
        let mut torque = (libm::fabs(m) * self.car.r_e / half_track).min(t.torque_max);
        // A braking force on the right (y < 0) turns the car clockwise (M < 0).
        let wheel = match (front, m < 0.0) {
            (true, false) => 0,
            (true, true) => 1,
            (false, false) => 2,
            (false, true) => 3,
        };
        let slip = libm::fabs(s.omega[wheel] * self.car.r_e - s.v_x) / s.v_x;
        let margin = ((t.slip_max - slip) / (0.5 * t.slip_max)).clamp(0.0, 1.0);
        torque *= margin;
        let mut out = [0.0; 4];
        out[wheel] = torque;
        out
    }

    /// Forgets the reference state (a new manoeuvre).
    pub fn reset(&mut self) {
        self.x = [0.0; reference::N_STATES];
        self.r_ref = 0.0;
        self.moment = 0.0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn car() -> Car {
        Car {
            reference: reference::Params::default(),
            track: [1.5, 1.5],
            r_e: 0.3,
            mu: 0.9,
            g: 9.81,
        }
    }

    #[test]
    fn reference_settles_to_the_steady_state_of_its_outputs() {
        let mut esc = Esc::new(Tuning::default(), car());
        let s = Sensors {
            delta: 0.01,
            v_x: 20.0,
            v_y: 0.0,
            r: 0.0,
            omega: [20.0 / 0.3; 4],
        };
        for _ in 0..2000 {
            esc.update(0.005, s);
        }
        let mut y = [0.0; reference::N_OUTPUTS];
        reference::outputs(0.0, &esc.x, &[0.01, 20.0], &car().reference, &mut y);
        let r_ss = y[reference::output::r_ss];
        assert!(
            (esc.r_ref - r_ss).abs() < 1e-9 * r_ss.abs(),
            "{} vs {r_ss}",
            esc.r_ref
        );
        // The closed form v δ / (L + K v²).
        let p = car().reference;
        let l = p.l_f + p.l_r;
        let k = p.m / l * (p.l_r / p.C_f - p.l_f / p.C_r);
        assert!((r_ss - 20.0 * 0.01 / (l + k * 400.0)).abs() < 1e-12);
    }

    #[test]
    fn oversteer_brakes_the_outer_front_wheel_understeer_the_inner_rear() {
        let mut esc = Esc::new(Tuning::default(), car());
        // Turning left (r > 0) far faster than a straight-ahead reference: oversteer.
        let b = esc.update(
            0.005,
            Sensors {
                delta: 0.0,
                v_x: 20.0,
                v_y: 0.0,
                r: 0.4,
                omega: [20.0 / 0.3; 4],
            },
        );
        assert!(
            b[1] > 0.0 && b[0] == 0.0 && b[2] == 0.0 && b[3] == 0.0,
            "{b:?}"
        );
        assert!(esc.moment < 0.0);
        // Steering left hard with no yaw: understeer, the inner (left) rear wheel.
        let mut esc = Esc::new(Tuning::default(), car());
        let mut b = [0.0; 4];
        for _ in 0..200 {
            b = esc.update(
                0.005,
                Sensors {
                    delta: 0.1,
                    v_x: 20.0,
                    v_y: 0.0,
                    r: 0.01,
                    omega: [20.0 / 0.3; 4],
                },
            );
        }
        assert!(
            b[2] > 0.0 && b[0] == 0.0 && b[1] == 0.0 && b[3] == 0.0,
            "{b:?}"
        );
        // The reference is limited by the road: mu g / v.
        assert!((esc.r_ref - 0.9 * 9.81 / 20.0).abs() < 1e-12);
    }

    #[test]
    fn a_locking_wheel_is_released_and_sideslip_turns_the_nose_back() {
        let mut esc = Esc::new(Tuning::default(), car());
        let s = Sensors {
            delta: 0.0,
            v_x: 20.0,
            v_y: 0.0,
            r: 0.4,
            omega: [20.0 / 0.3; 4],
        };
        let full = esc.update(0.005, s)[1];
        let mut esc = Esc::new(Tuning::default(), car());
        let mut locking = s;
        locking.omega[1] = 0.85 * 20.0 / 0.3;
        let half = esc.update(0.005, locking)[1];
        assert!((half / full - 0.5).abs() < 1e-9, "{half} of {full}");
        // Velocity 20 deg left of the heading, no yaw error: a positive moment.
        let mut esc = Esc::new(Tuning::default(), car());
        esc.update(
            0.005,
            Sensors {
                delta: 0.0,
                v_x: 20.0,
                v_y: 20.0 * 0.364,
                r: 0.0,
                omega: [20.0 / 0.3; 4],
            },
        );
        assert!(esc.moment > 0.0, "{}", esc.moment);
    }

    #[test]
    fn off_below_its_speed() {
        let mut esc = Esc::new(Tuning::default(), car());
        let b = esc.update(
            0.005,
            Sensors {
                delta: 0.3,
                v_x: 2.0,
                v_y: 0.5,
                r: 1.0,
                omega: [2.0 / 0.3; 4],
            },
        );
        assert_eq!(b, [0.0; 4]);
    }
}
