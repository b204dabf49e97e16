//! Runs a [`Scenario`] on the 14-DOF car: the controllers (driver, cruise, ARC) sample
//! the state every `control_dt` and hold their outputs; in between the integrator of
//! the runtime advances the generated model, with the road heights computed from the
//! wheel positions at every evaluation.

use std::time::Instant;

use symdyn_runtime::ensemble::{self, Ensemble, LaneSystem};
use symdyn_runtime::{
    AnyIntegrator, Integrator, JacobianSource, LocalError, MethodSpec, SimError, Stats, System,
};

use crate::control::{Course, CruiseControl, GateCheck, PathFollower, Pose};
use crate::error::{KeyError, RunError, ScenarioError};
use crate::measured::{Channel, Data, Window};
use crate::scenario::{EstimatorCfg, MeasuredInputs, Scenario, Steer};
use crate::vehicle::{Bound, BoundLanes, Ix, Lanes, Vehicle, LANES, N_INPUTS, N_OUTPUTS, N_STATES};

/// The recorded history, one row per control period.
#[derive(Clone, Debug, Default)]
pub struct Trace {
    /// Time \[s\].
    pub t: Vec<f64>,
    /// States.
    pub x: Vec<[f64; N_STATES]>,
    /// Inputs.
    pub u: Vec<[f64; N_INPUTS]>,
    /// Outputs.
    pub y: Vec<[f64; N_OUTPUTS]>,
    /// The estimator's sideslip \[rad\], when it runs.
    pub beta_est: Vec<f64>,
}

impl Trace {
    /// An empty trace with room for `rows` rows, so that recording never moves it
    /// (growing by doubling copied ~1 MB per lane change and faulted its pages twice).
    pub fn with_capacity(rows: usize, estimator: bool) -> Trace {
        Trace {
            t: Vec::with_capacity(rows),
            x: Vec::with_capacity(rows),
            u: Vec::with_capacity(rows),
            y: Vec::with_capacity(rows),
            beta_est: Vec::with_capacity(if estimator { rows } else { 0 }),
        }
    }
}

/// A finished run.
#[derive(Clone, Debug)]
pub struct Outcome {
    /// The scenario as run.
    pub scenario: Scenario,
    /// The vehicle's name.
    pub model: &'static str,
    /// Parameters as run (the variant's: `Vehicle::p0`'s length).
    pub params: Vec<f64>,
    /// History.
    pub trace: Trace,
    /// Integrator counts.
    pub stats: Stats,
    /// The largest estimated local error of a fixed-step explicit method (none for the
    /// others).
    pub local_error: Option<LocalError>,
    /// Integrator name.
    pub method: &'static str,
    /// Wall time of the integration loop (controllers included) \[s\].
    pub wall: f64,
    /// The course and its gates, for a lane change.
    pub course: Option<Course>,
    /// Gate results, for a lane change.
    pub gates: Option<GateCheck>,
    /// Indices of the names used.
    pub ix: Ix,
    /// What the NMPC driver recorded, when it drove.
    pub nmpc: Option<NmpcRecord>,
    /// What the readers of the scenario's files (its `[tyres]` .tir files) warned
    /// about, each led by its key and file: printed in the summary and the report.
    pub warnings: Vec<String>,
}

/// The NMPC driver's record of a run.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct NmpcRecord {
    /// Wall time of each sample's real-time iteration (preparation + feedback) \[ms\].
    pub solve_ms: Vec<f64>,
    /// Interior-point iterations of each sample's QP.
    pub qp_iterations: Vec<usize>,
    /// The largest soft slack of any sample.
    pub slack_max: f64,
    /// Samples whose QP failed.
    pub failures: usize,
    /// The QPs `steer.record_qps` asked to keep.
    pub qps: Vec<symdyn_nmpc::OcpQp<{ crate::nmpc::NX }, { crate::nmpc::NU }, { crate::nmpc::NG }>>,
}

/// The car as a [`System`]: held controller inputs plus the road under each wheel.
struct Car<'a> {
    veh: &'a Vehicle,
    fns: Bound,
    ix: Ix,
    p: Vec<f64>,
    held: [f64; N_INPUTS],
    /// The road under the wheels.
    road: Option<crate::road::Surface>,
    /// Plausible magnitudes of the states.
    limits: [f64; N_STATES],
}

impl Car<'_> {
    /// Wheel-centre positions `(x, y)` in the ground frame, fl fr rl rr.
    fn wheels(&self, x: &[f64; N_STATES]) -> [(f64, f64); 4] {
        let ix = &self.ix;
        let (a, b) = (self.p[ix.p_a], self.p[ix.p_b]);
        let (tf, tr) = (0.5 * self.p[ix.p_t_f], 0.5 * self.p[ix.p_t_r]);
        let (s, c) = x[ix.psi].sin_cos();
        let at = |lx: f64, ly: f64| (x[ix.x] + lx * c - ly * s, x[ix.y] + lx * s + ly * c);
        [at(a, tf), at(a, -tf), at(-b, tr), at(-b, -tr)]
    }

    /// The held inputs with the road heights under the wheels at `x`.
    fn inputs(&self, x: &[f64; N_STATES]) -> [f64; N_INPUTS] {
        let mut u = self.held;
        if let Some(road) = &self.road {
            let h = road.heights(self.wheels(x).map(|w| w.0));
            for k in 0..4 {
                u[self.ix.z_r[k]] = h[k];
            }
        }
        u
    }
}

impl System<N_STATES> for Car<'_> {
    fn rhs(&mut self, t: f64, x: &[f64; N_STATES], dx: &mut [f64; N_STATES]) {
        let u = self.inputs(x);
        (self.fns.rhs)(t, x, &u, dx);
    }

    fn jacobian(
        &mut self,
        t: f64,
        x: &[f64; N_STATES],
        jac: &mut [[f64; N_STATES]; N_STATES],
    ) -> bool {
        let u = self.inputs(x);
        (self.fns.jacobian)(t, x, &u, jac);
        true
    }

    fn state_name(&self, i: usize) -> Option<&'static str> {
        self.veh.info.state_names.get(i).copied()
    }

    fn state_limit(&self, i: usize) -> f64 {
        self.limits[i]
    }
}

/// The controllers of a scenario, sampled every control period: steering (open loop or
/// the path follower), cruise control or brake, and active roll control.
struct Controllers<'a> {
    sc: &'a Scenario,
    measured: Option<&'a Measured>,
    /// The speed profile's integral of error.
    profile_integral: f64,
    ix: Ix,
    dt: f64,
    cruise: CruiseControl,
    driver: PathFollower,
    /// The NMPC driver of `steer.kind = "nmpc"`, and the control periods per sample.
    nmpc: Option<(crate::nmpc::NmpcDriver, usize)>,
    /// Control periods so far.
    periods: usize,
    course: Option<&'a Course>,
    arc: Option<symdyn_arc::ArcController>,
    /// The ESC, when on.
    esc: Option<symdyn_esc::Esc>,
    /// A closed-loop steer (fishhook, circle), when the scenario has one.
    law: Option<crate::steer::SteerLaw>,
    /// The random steer's sines, when it has one.
    random: Option<crate::steer::RandomLaw>,
    m_t: f64,
    wheelbase: f64,
    i_s: f64,
    r_e: f64,
}

impl<'a> Controllers<'a> {
    fn new(
        sc: &'a Scenario,
        measured: Option<&'a Measured>,
        veh: &Vehicle,
        p: &[f64],
        dt: f64,
        course: Option<&'a Course>,
    ) -> Self {
        let ix = veh.ix;
        Controllers {
            sc,
            measured,
            profile_integral: 0.0,
            ix,
            dt,
            cruise: CruiseControl::new(&sc.cruise, sc.speed_kmh / 3.6),
            driver: PathFollower::new(&sc.driver),
            nmpc: match (&sc.steer, course) {
                (Steer::Nmpc(cfg), Some(c)) => {
                    let car = crate::nmpc::CarFigures {
                        m: p[ix.p_m_s] + 4.0 * p[ix.p_m_u],
                        i_z: p[ix.p_i_zz],
                        l_f: p[ix.p_a],
                        l_r: p[ix.p_b],
                        track: p[ix.p_t_f].max(p[ix.p_t_r]),
                        mu: p[ix.p_mu],
                        g: p[ix.p_g],
                    };
                    let d = crate::nmpc::NmpcDriver::new(cfg, c, car, sc.speed_kmh / 3.6);
                    let every = (d.period() / dt).round().max(1.0) as usize;
                    Some((d, every))
                }
                _ => None,
            },
            periods: 0,
            course,
            arc: sc.arc.enabled.then(|| {
                // The controller's model has the body's parameters (the first ones of
                // every variant), not a .tir variant's tyre records.
                let n = symdyn_arc::vehicle::N_PARAMS;
                let body: &[f64; symdyn_arc::vehicle::N_PARAMS] = p[..n]
                    .try_into()
                    .expect("every variant starts with the body's parameters");
                let ap = symdyn_arc::vehicle::Params::from_array(body);
                symdyn_arc::ArcController::new(sc.arc.gains(), &ap)
            }),
            esc: sc.esc.enabled.then(|| esc(sc, veh, p)),
            law: match &sc.steer {
                Steer::Fishhook(c) => Some(crate::steer::SteerLaw::fishhook(c)),
                Steer::Circle(c) => Some(crate::steer::SteerLaw::circle(c)),
                Steer::Ramp(c) => Some(crate::steer::SteerLaw::ramp(c)),
                _ => None,
            },
            random: match &sc.steer {
                Steer::Random(c) => Some(crate::steer::RandomLaw::new(c)),
                _ => None,
            },
            m_t: p[ix.p_m_s] + 4.0 * p[ix.p_m_u],
            wheelbase: p[ix.p_a] + p[ix.p_b],
            i_s: p[ix.p_i_s],
            r_e: p[ix.p_r_e],
        }
    }

    /// Whether [`Self::sample`] reads its outputs `y` (only the ARC's and the ramp
    /// steer's lateral acceleration do).
    fn reads_outputs(&self) -> bool {
        self.arc.is_some() || matches!(self.sc.steer, Steer::Ramp(_))
    }

    /// The inputs to hold from `t` on, from the state `x` and the sensed outputs `y`.
    fn sample(
        &mut self,
        t: f64,
        x: &[f64; N_STATES],
        y: &[f64; N_OUTPUTS],
        held: &mut [f64; N_INPUTS],
    ) {
        let ix = &self.ix;
        let period = self.periods;
        self.periods += 1;
        if let Some((d, every)) = self.nmpc.as_mut() {
            if period.is_multiple_of(*every) {
                d.sample(&crate::nmpc::Measured {
                    x: x[ix.x],
                    y: x[ix.y],
                    psi: x[ix.psi],
                    v_x: x[ix.v_x],
                    v_y: x[ix.v_y],
                    r: x[ix.r],
                });
            }
            // Apply the commands reached, then move them on by the planned rates.
            let (delta, f_x) = d.command();
            d.hold(self.dt);
            held[ix.delta_sw] = self.i_s * delta;
            for k in 0..4 {
                held[ix.t_d[k]] = f_x * self.r_e / 4.0;
                held[ix.t_b[k]] = 0.0;
            }
            self.roll_control(x, y, held);
            return;
        }
        let mut steer = self.measured.and_then(|m| m.steer(t, self.i_s));
        if let Some(law) = self.law.as_mut() {
            let sensed = crate::steer::Sensed {
                roll_rate: x[ix.dphi],
                yaw_rate: x[ix.r],
                speed: x[ix.v_x].hypot(x[ix.v_y]),
                a_y: y[ix.a_y],
            };
            steer = Some(law.sample(t, self.dt, sensed, self.wheelbase, self.i_s));
        }
        if let Some(r) = &self.random {
            steer = Some(r.angle(t));
        }
        held[ix.delta_sw] = match (steer.or_else(|| self.sc.steer.open_loop(t)), self.course) {
            (Some(angle), _) => angle,
            (None, Some(c)) => {
                let pose = Pose {
                    x: x[ix.x],
                    y: x[ix.y],
                    psi: x[ix.psi],
                    v_x: x[ix.v_x],
                };
                self.driver
                    .update(self.dt, pose, self.wheelbase, self.i_s, |xx| c.path_y(xx))
            }
            // Validation requires a course for the driver.
            (None, None) => 0.0,
        };
        let mut brake = self.sc.brake.as_ref().and_then(|b| b.torques(t));
        let drive = match (brake, self.measured.and_then(|m| m.speed(t, self.dt))) {
            (Some(_), _) => 0.0,
            (None, Some((target, slope))) => {
                // The profile's slope forward, PI on its error; the brakes below it.
                let c = &self.sc.cruise;
                let e = target - x[ix.v_x];
                let lim = 0.3 * 9.81 / c.ki.max(1e-9);
                self.profile_integral = (self.profile_integral + e * self.dt).clamp(-lim, lim);
                let accel = (slope + c.kp * e + c.ki * self.profile_integral)
                    .clamp(-1.5 * 9.81, 1.5 * 9.81);
                let torque = self.m_t * accel * self.r_e;
                if torque < 0.0 {
                    let b = -torque;
                    brake = Some([0.3 * b, 0.3 * b, 0.2 * b, 0.2 * b]);
                    0.0
                } else {
                    torque / 4.0
                }
            }
            (None, None) => match self.sc.cruise.coast_from {
                Some(t0) if t >= t0 => 0.0,
                _ => self.cruise.update(self.dt, x[ix.v_x], self.m_t, self.r_e),
            },
        };
        let extra = match self.esc.as_mut() {
            Some(e) => e.update(
                self.dt,
                symdyn_esc::Sensors {
                    delta: held[ix.delta_sw] / self.i_s,
                    v_x: x[ix.v_x],
                    v_y: x[ix.v_y],
                    r: x[ix.r],
                    omega: ix.omega.map(|k| x[k]),
                },
            ),
            None => [0.0; 4],
        };
        for k in 0..4 {
            held[ix.t_d[k]] = drive;
            held[ix.t_b[k]] = brake.map_or(0.0, |b| b[k]) + extra[k];
        }
        self.roll_control(x, y, held);
    }
}

impl Controllers<'_> {
    /// The active roll control's forces from the sensed roll and lateral acceleration.
    fn roll_control(
        &mut self,
        x: &[f64; N_STATES],
        y: &[f64; N_OUTPUTS],
        held: &mut [f64; N_INPUTS],
    ) {
        let ix = &self.ix;
        if let Some(c) = self.arc.as_mut() {
            let sensors = symdyn_arc::Sensors {
                a_y: y[ix.a_y],
                phi: x[ix.phi],
                dphi: x[ix.dphi],
            };
            let f = c.update(self.dt, sensors);
            for k in 0..4 {
                held[ix.f_a[k]] = f[k];
            }
        }
    }
}

/// The ESC of `sc` for the car `veh` with parameters `p`: the reference's axle cornering
/// stiffnesses are `esc.c_f`/`esc.c_r`, else the car's own at its static load (the
/// lateral force of the model's outputs at a 0.5° slip angle of that axle, 20 m/s).
fn esc(sc: &Scenario, veh: &Vehicle, p: &[f64]) -> symdyn_esc::Esc {
    let ix = veh.ix;
    let (c_f, c_r) = match (sc.esc.c_f, sc.esc.c_r) {
        (Some(f), Some(r)) => (f, r),
        (f, r) => {
            let (mf, mr) = axle_stiffness(veh, p);
            (f.unwrap_or(mf), r.unwrap_or(mr))
        }
    };
    let reference = symdyn_esc::reference::Params {
        m: p[ix.p_m_s] + 4.0 * p[ix.p_m_u],
        I_z: p[ix.p_i_zz],
        l_f: p[ix.p_a],
        l_r: p[ix.p_b],
        C_f: c_f,
        C_r: c_r,
    };
    symdyn_esc::Esc::new(
        sc.esc.tuning(),
        symdyn_esc::Car {
            reference,
            track: [p[ix.p_t_f], p[ix.p_t_r]],
            r_e: p[ix.p_r_e],
            mu: p[ix.p_mu],
            g: p[ix.p_g],
        },
    )
}

/// The front and rear axles' cornering stiffness [N/rad] of the car `veh` with
/// parameters `p` at its static load: the lateral forces of its outputs at a 0.5° slip
/// angle (the front by steer, the rear by a lateral velocity), rolling at 20 m/s.
pub fn axle_stiffness(veh: &Vehicle, p: &[f64]) -> (f64, f64) {
    let ix = veh.ix;
    let fns = veh.bound(p);
    let v = 20.0;
    let alpha = 0.5_f64.to_radians();
    let mut x = veh.x0;
    x[ix.v_x] = v;
    for k in 0..4 {
        x[ix.omega[k]] = v / p[ix.p_r_e];
    }
    let axle = |x: &[f64; N_STATES], u: &[f64; N_INPUTS], w: [usize; 2]| {
        let mut y = [0.0; N_OUTPUTS];
        (fns.outputs)(0.0, x, u, &mut y);
        (y[ix.f_y[w[0]]] + y[ix.f_y[w[1]]]) / y[ix.alpha[w[0]]]
    };
    let mut u = [0.0; N_INPUTS];
    u[ix.delta_sw] = alpha * p[ix.p_i_s];
    let c_f = axle(&x, &u, [0, 1]);
    let mut xr = x;
    xr[ix.v_y] = -v * alpha.tan();
    let c_r = axle(&xr, &[0.0; N_INPUTS], [2, 3]);
    (c_f, c_r)
}

/// The sensors of estimation.md read off the car, with seeded Gaussian noise.
struct Sensors {
    rng: rand::rngs::StdRng,
    noise: symdyn_estimator::Noise,
}

impl Sensors {
    fn new(cfg: &EstimatorCfg) -> Self {
        use rand::SeedableRng;
        Sensors {
            rng: rand::rngs::StdRng::seed_from_u64(cfg.seed),
            noise: symdyn_estimator::Noise::default().scaled(cfg.noise_scale),
        }
    }

    fn gauss(&mut self, sigma: f64) -> f64 {
        use rand_distr::Distribution;
        let z: f64 = rand_distr::StandardNormal.sample(&mut self.rng);
        sigma * z
    }

    /// The sample at `x, u, y`: the accelerometer reads the gravity component of roll.
    fn read(
        &mut self,
        ix: &Ix,
        p: &[f64],
        x: &[f64; N_STATES],
        u: &[f64; N_INPUTS],
        y: &[f64; N_OUTPUTS],
    ) -> symdyn_estimator::Measurement {
        let n = self.noise;
        let mut omega = [0.0; 4];
        for (k, w) in omega.iter_mut().enumerate() {
            *w = x[ix.omega[k]] + self.gauss(n.omega);
        }
        symdyn_estimator::Measurement {
            a_y: y[ix.a_y] + p[ix.p_g] * x[ix.phi].sin() + self.gauss(n.a_y),
            a_x: y[ix.a_x] + self.gauss(n.a_x),
            r: x[ix.r] + self.gauss(n.r),
            omega,
            delta_sw: u[ix.delta_sw] + self.gauss(n.delta_sw),
        }
    }
}

/// The estimator's model parameters from the car's (its cornering stiffnesses off by
/// `stiffness_error`).
fn estimator_params(ix: &Ix, p: &[f64], cfg: &EstimatorCfg) -> symdyn_estimator::planar3::Params {
    let k = 1.0 + cfg.stiffness_error;
    symdyn_estimator::planar3::Params {
        m_t: p[ix.p_m_s] + 4.0 * p[ix.p_m_u],
        I_zz: p[ix.p_i_zz],
        a: p[ix.p_a],
        b: p[ix.p_b],
        t_f: p[ix.p_t_f],
        t_r: p[ix.p_t_r],
        R_e: p[ix.p_r_e],
        C_alpha_f: p[ix.p_c_alpha_f] * k,
        C_alpha_r: p[ix.p_c_alpha_r] * k,
        C_kappa: p[ix.p_c_kappa],
        mu: p[ix.p_mu],
        i_s: p[ix.p_i_s],
        g: p[ix.p_g],
        ..symdyn_estimator::planar3::Params::DEFAULT
    }
}

/// The parameters of `sc`: the variant's defaults with the scenario's overrides; and
/// the warnings of its .tir files.
fn params(sc: &Scenario, veh: &Vehicle) -> Result<(Vec<f64>, Vec<String>), RunError> {
    let mut p = veh.p0.to_vec();
    let warnings = sc
        .apply_tyres(veh.info.param_names, &mut p)
        .map_err(|error| ScenarioError::Key {
            origin: format!("scenario `{}`", sc.name),
            error,
        })?;
    for (k, v) in &sc.params {
        let i = veh
            .info
            .param_names
            .iter()
            .position(|n| n == k)
            .ok_or_else(|| RunError::Model(format!("unknown parameter `{k}`")))?;
        p[i] = *v;
    }
    Ok((p, warnings))
}

/// A scenario's `[inputs]`: its data, read once, and the channels checked over the run.
pub struct Measured {
    data: Data,
    start: f64,
    steer: Option<(Channel, bool)>,
    speed: Option<Channel>,
    initial: Vec<(usize, Channel)>,
}

impl Measured {
    /// Reads `m`'s file and checks that the run of `duration` seconds from its start lies
    /// inside the data and that every sample a channel reads is finite: those of the run,
    /// the ones the interpolation takes just before its start and after its end, and the
    /// speed's look-ahead of `lookahead` seconds past the end. Errors name the key and
    /// the `file:line: column`.
    pub fn load(
        m: &MeasuredInputs,
        duration: f64,
        lookahead: f64,
        veh: &Vehicle,
    ) -> Result<Measured, KeyError> {
        let data = Data::read(std::path::Path::new(&m.file), &m.time)
            .map_err(|e| KeyError::new("inputs.file", e.to_string()))?;
        let start = m.start.unwrap_or(data.span().0);
        let w = Window {
            start,
            end: start + duration,
        };
        data.rows(w).map_err(|e| {
            KeyError::new(
                "inputs.start",
                format!("the run of {duration} s from {start} s: {e}"),
            )
        })?;
        let rows = data.support(Window {
            start,
            end: w.end + lookahead,
        });
        let ch = |key: &str, c: &crate::fit::ChannelCfg| {
            data.channel(&c.column, c.scale, c.offset, rows)
                .map_err(|e| KeyError::new(key, e.to_string()))
        };
        let steer = match (&m.steer, &m.road_wheel_steer) {
            (Some(c), _) => Some((ch("inputs.steer", c)?, false)),
            (None, Some(c)) => Some((ch("inputs.road_wheel_steer", c)?, true)),
            (None, None) => None,
        };
        let speed = m
            .speed
            .as_ref()
            .map(|c| ch("inputs.speed", c))
            .transpose()?;
        let mut initial = Vec::new();
        for (k, c) in &m.initial {
            let i = veh
                .info
                .state_names
                .iter()
                .position(|n| n == k)
                .ok_or_else(|| KeyError::new(format!("inputs.initial.{k}"), "not a state"))?;
            initial.push((i, ch(&format!("inputs.initial.{k}"), c)?));
        }
        Ok(Measured {
            data,
            start,
            steer,
            speed,
            initial,
        })
    }

    /// The steering-wheel angle at run time `t`.
    fn steer(&self, t: f64, i_s: f64) -> Option<f64> {
        let (c, road_wheel) = self.steer.as_ref()?;
        let v = self.data.at(c, self.start + t, &mut 0);
        Some(if *road_wheel { v * i_s } else { v })
    }

    /// The speed profile at `t` and its slope over the next period `dt`.
    fn speed(&self, t: f64, dt: f64) -> Option<(f64, f64)> {
        let c = self.speed.as_ref()?;
        let v0 = self.data.at(c, self.start + t, &mut 0);
        let v1 = self.data.at(c, self.start + t + dt, &mut 0);
        Some((v0, (v1 - v0) / dt))
    }
}

/// The initial state: X0 rolling at the scenario's speed, then its `initial` overrides,
/// then the measured states at the data's start (a measured `v_x` also sets the wheel
/// spins rolling at it).
fn initial_state(
    sc: &Scenario,
    veh: &Vehicle,
    ix: &Ix,
    p: &[f64],
    measured: Option<&Measured>,
) -> Result<[f64; N_STATES], RunError> {
    let v0 = sc.speed_kmh / 3.6;
    let mut x = veh.x0;
    x[ix.v_x] = v0;
    for &w in &ix.omega {
        x[w] = v0 / p[ix.p_r_e];
    }
    for (k, v) in &sc.initial {
        let i = veh
            .info
            .state_names
            .iter()
            .position(|n| n == k)
            .ok_or_else(|| RunError::Model(format!("unknown state `{k}`")))?;
        x[i] = *v;
    }
    if let Some(m) = measured {
        for (i, c) in &m.initial {
            x[*i] = m.data.at(c, m.start, &mut 0);
            if *i == ix.v_x {
                for &w in &ix.omega {
                    x[w] = x[*i] / p[ix.p_r_e];
                }
            }
        }
    }
    Ok(x)
}

/// What a run needs before its loop, owned: the car, its parameters, the measured
/// data, the initial state, the course, and the integrator's settings checked.
struct Setup<'a> {
    sc: &'a Scenario,
    veh: Vehicle,
    p: Vec<f64>,
    measured: Option<Measured>,
    x0: [f64; N_STATES],
    course: Option<Course>,
    spec: MethodSpec,
    /// The controller period: at least one fixed step.
    ctrl_dt: f64,
    n_periods: usize,
    /// What the readers of the scenario's files warned about.
    warnings: Vec<String>,
}

impl<'a> Setup<'a> {
    /// Validates `sc` and prepares its run; errors name the scenario and the key.
    fn new(sc: &'a Scenario) -> Result<Setup<'a>, RunError> {
        sc.validate().map_err(|error| ScenarioError::Key {
            origin: format!("scenario `{}`", sc.name),
            error,
        })?;
        let veh = Vehicle::of(sc);
        let (p, warnings) = params(sc, &veh)?;
        let measured = sc
            .inputs
            .as_ref()
            .map(|m| {
                let ctrl_dt = sc.control_dt.max(sc.integrator.dt.unwrap_or(0.0));
                Measured::load(m, sc.duration, ctrl_dt, &veh)
            })
            .transpose()
            .map_err(|error| ScenarioError::Key {
                origin: format!("scenario `{}`", sc.name),
                error,
            })?;
        let x0 = initial_state(sc, &veh, &veh.ix, &p, measured.as_ref())?;
        let ic = &sc.integrator;
        let (rtol, atol) = ic.tolerances();
        let spec = MethodSpec {
            method: ic.method,
            dt: ic.dt,
            rtol,
            atol,
            jacobian: JacobianSource::Analytic,
        };
        let ctrl_dt = sc.control_dt.max(ic.dt.unwrap_or(0.0));
        Ok(Setup {
            sc,
            veh,
            p,
            measured,
            x0,
            course: sc.lane_change.as_ref().map(Course::new),
            spec,
            ctrl_dt,
            n_periods: (sc.duration / ctrl_dt).ceil() as usize,
            warnings,
        })
    }

    /// The error of an integrator `spec` this scenario cannot build.
    fn spec_error(&self, e: impl std::fmt::Display) -> RunError {
        ScenarioError::Key {
            origin: format!("scenario `{}`", self.sc.name),
            error: KeyError::new("integrator", e.to_string()),
        }
        .into()
    }
}

/// One car's loop state: the car as a system, its controllers, estimator and record.
struct Lane<'a> {
    sc: &'a Scenario,
    car: Car<'a>,
    controllers: Controllers<'a>,
    estimator: Option<(symdyn_estimator::SideslipEkf, Sensors)>,
    trace: Trace,
    gates: Option<GateCheck>,
    x: [f64; N_STATES],
    y: [f64; N_OUTPUTS],
    ctrl_dt: f64,
}

impl<'a> Lane<'a> {
    fn new(s: &'a Setup<'a>) -> Result<Lane<'a>, RunError> {
        let (sc, ix, p) = (s.sc, s.veh.ix, &s.p);
        let x = s.x0;
        let est_cfg = &sc.estimator;
        let estimator = match est_cfg.enabled {
            true => Some((
                symdyn_estimator::SideslipEkf::new(
                    estimator_params(&ix, p, est_cfg),
                    s.ctrl_dt,
                    x[ix.v_x],
                    symdyn_estimator::Noise::default().scaled(est_cfg.noise_scale),
                    symdyn_estimator::Tuning::default(),
                    est_cfg.updates,
                )
                .map_err(|e| ScenarioError::Key {
                    origin: format!("scenario `{}`", sc.name),
                    error: KeyError::new("estimator", e.to_string()),
                })?,
                Sensors::new(est_cfg),
            )),
            false => None,
        };
        Ok(Lane {
            sc,
            car: Car {
                veh: &s.veh,
                fns: s.veh.bound(p),
                ix,
                p: p.clone(),
                held: [0.0; N_INPUTS],
                road: sc.road.as_ref().map(|r| r.surface(p[ix.p_a])),
                limits: crate::vehicle::state_limits(s.veh.info),
            },
            controllers: Controllers::new(
                sc,
                s.measured.as_ref(),
                &s.veh,
                p,
                s.ctrl_dt,
                s.course.as_ref(),
            ),
            estimator,
            // `validate` bounds the rows (`MAX_ROWS`), so this reservation is bounded too.
            trace: Trace::with_capacity(s.n_periods + 1, sc.estimator.enabled),
            gates: s.course.as_ref().map(GateCheck::new),
            x,
            y: [0.0; N_OUTPUTS],
            ctrl_dt: s.ctrl_dt,
        })
    }

    /// The time of control period `k`.
    fn time(&self, k: usize) -> f64 {
        (k as f64 * self.ctrl_dt).min(self.sc.duration)
    }

    /// Control period `k`: the controllers sample, the new inputs are held, the row is
    /// recorded.
    fn period(&mut self, k: usize) {
        let (ix, tk, x) = (self.car.ix, self.time(k), self.x);
        // Sensors see the state with the inputs held so far. Only the ARC reads them:
        // without it the call is skipped (3 % of a lane change), and `y` is unread.
        if self.controllers.reads_outputs() {
            (self.car.fns.outputs)(tk, &x, &self.car.inputs(&x), &mut self.y);
        }
        let mut held = self.car.held;
        self.controllers.sample(tk, &x, &self.y, &mut held);
        self.car.held = held;
        let u = self.car.inputs(&x);
        (self.car.fns.outputs)(tk, &x, &u, &mut self.y);
        if let Some((ekf, sensors)) = self.estimator.as_mut() {
            let z = sensors.read(&ix, &self.car.p, &x, &u, &self.y);
            // A failed step keeps the previous estimate; the error shows as its β error.
            let _ = ekf.step(&z);
            self.trace.beta_est.push(ekf.beta());
        }
        let trace = &mut self.trace;
        trace.t.push(tk);
        trace.x.push(x);
        trace.u.push(u);
        trace.y.push(self.y);
        if let Some(g) = self.gates.as_mut() {
            g.add(&self.car.wheels(&x));
        }
    }

    /// The finished run.
    fn finish(
        self,
        s: &Setup<'_>,
        stats: Stats,
        local_error: Option<LocalError>,
        method: &'static str,
        wall: f64,
    ) -> Outcome {
        let Lane {
            mut controllers,
            trace,
            gates,
            car,
            ..
        } = self;
        let nmpc = controllers.nmpc.take().map(|(d, _)| NmpcRecord {
            solve_ms: d.solve_ms,
            qp_iterations: d.qp_iterations,
            slack_max: d.slack_max,
            failures: d.failures,
            qps: d.qps,
        });
        Outcome {
            scenario: s.sc.clone(),
            model: s.veh.info.name,
            params: car.p,
            trace,
            stats,
            local_error,
            method,
            wall,
            course: s.course.clone(),
            gates,
            ix: s.veh.ix,
            nmpc,
            warnings: s.warnings.clone(),
        }
    }
}

/// Runs `sc`. An integration failure is an error naming the scenario, the method and
/// (from the runtime) the state and time.
pub fn run(sc: &Scenario) -> Result<Outcome, RunError> {
    let s = Setup::new(sc)?;
    let mut integ = AnyIntegrator::<N_STATES>::new(&s.spec).map_err(|e| s.spec_error(e))?;
    let mut lane = Lane::new(&s)?;
    let start = Instant::now();
    let mut t = 0.0;
    for k in 0..=s.n_periods {
        lane.period(k);
        if k == s.n_periods {
            break;
        }
        let t_next = lane.time(k + 1);
        // The held inputs jump here: stages computed from f at this time are stale, but
        // the step size, error history and Jacobian carry over.
        integ.input_changed();
        while t < t_next {
            integ
                .step(&mut lane.car, &mut t, &mut lane.x, t_next)
                .map_err(|source| RunError::Integration {
                    scenario: sc.name.clone(),
                    method: s.spec.method,
                    source,
                })?;
            if integ.stats().steps > sc.max_steps {
                return Err(RunError::StepLimit {
                    scenario: sc.name.clone(),
                    method: s.spec.method,
                    max_steps: sc.max_steps,
                    t,
                });
            }
        }
    }
    let wall = start.elapsed().as_secs_f64();
    Ok(lane.finish(
        &s,
        integ.stats(),
        integ.worst_local_error(),
        integ.name(),
        wall,
    ))
}

/// Whether two scenarios can run as lanes of one ensemble: the same car and time grid
/// (variant, integrator, control period, duration). Everything else may differ.
fn same_grid(a: &Setup<'_>, b: &Setup<'_>) -> bool {
    a.veh.variant == b.veh.variant
        && a.spec == b.spec
        && a.ctrl_dt == b.ctrl_dt
        && a.n_periods == b.n_periods
        && a.sc.duration == b.sc.duration
}

/// Every lane's car as one [`LaneSystem`]: each lane's held inputs and road under its
/// wheels, the variant's lane functions with each lane's parameters.
struct CarLanes<'l, 'a> {
    cars: [&'l Car<'a>; LANES],
    fns: &'l BoundLanes,
}

impl CarLanes<'_, '_> {
    fn inputs(&self, x: &Lanes<N_STATES>) -> Lanes<N_INPUTS> {
        let mut u = [[0.0; LANES]; N_INPUTS];
        for (l, car) in self.cars.iter().enumerate() {
            // Only a road reads the state (the heights under the wheels).
            let ul = match car.road {
                Some(_) => car.inputs(&ensemble::lane(x, l)),
                None => car.held,
            };
            ensemble::set_lane(&mut u, l, &ul);
        }
        u
    }
}

impl LaneSystem<N_STATES, LANES> for CarLanes<'_, '_> {
    fn rhs(&mut self, t: f64, x: &Lanes<N_STATES>, dx: &mut Lanes<N_STATES>) {
        let u = self.inputs(x);
        (self.fns.rhs)(t, x, &u, dx);
    }

    fn jacobian(
        &mut self,
        t: f64,
        x: &Lanes<N_STATES>,
        jac: &mut [Lanes<N_STATES>; N_STATES],
    ) -> bool {
        let u = self.inputs(x);
        let mut dx = [[0.0; LANES]; N_STATES];
        (self.fns.jacobian)(t, x, &u, &mut dx, jac);
        true
    }

    fn state_name(&self, i: usize) -> Option<&'static str> {
        self.cars[0].state_name(i)
    }

    fn state_limit(&self, i: usize) -> f64 {
        self.cars[0].limits[i]
    }
}

/// Whether `sc` can run in an ensemble at all: a variant with lane functions and a
/// method with an ensemble form.
pub fn has_lanes(sc: &Scenario) -> bool {
    use symdyn_runtime::Method;
    let veh = Vehicle::of(sc);
    let one = vec![veh.p0; LANES];
    matches!(
        sc.integrator.method,
        Method::Euler | Method::Rk4 | Method::Dopri5 | Method::Rosenbrock
    ) && (veh.bind_lanes)(&one).is_some()
}

/// Runs `scs` as lanes of ensembles, [`LANES`] cars per call of the generated lane
/// functions; each result is what [`run`] gives for that scenario (fixed-step methods
/// bit for bit, `wall` apart: a lane's share of its ensemble's). Scenarios that cannot
/// share an ensemble with their neighbours (another car or time grid, a method without
/// an ensemble form, a .tir car) run alone; a lane that fails stops alone.
pub fn run_lanes(scs: &[Scenario]) -> Vec<Result<Outcome, RunError>> {
    let mut out = Vec::with_capacity(scs.len());
    for chunk in scs.chunks(LANES) {
        match run_chunk(chunk) {
            Some(rs) => out.extend(rs),
            None => out.extend(chunk.iter().map(run)),
        }
    }
    out
}

/// One ensemble of up to [`LANES`] scenarios (padded with copies of the first, whose
/// results are dropped); `None` when they cannot share one.
fn run_chunk(scs: &[Scenario]) -> Option<Vec<Result<Outcome, RunError>>> {
    if scs.len() < 2 || !has_lanes(&scs[0]) {
        return None;
    }
    let setups: Vec<Setup<'_>> = scs.iter().map(Setup::new).collect::<Result<_, _>>().ok()?;
    if !setups.iter().all(|s| same_grid(s, &setups[0])) {
        return None;
    }
    let mut ens = Ensemble::<N_STATES, LANES>::new(&setups[0].spec).ok()?;
    let s0 = &setups[0];
    let mut lanes: Vec<Lane<'_>> = Vec::with_capacity(LANES);
    for l in 0..LANES {
        lanes.push(Lane::new(setups.get(l).unwrap_or(s0)).ok()?);
    }
    let ps: Vec<&[f64]> = lanes.iter().map(|l| &l.car.p[..]).collect();
    let fns = (s0.veh.bind_lanes)(&ps)?;
    let mut result: Vec<Option<RunError>> = (0..LANES).map(|_| None).collect();
    let method = s0.spec.method;
    let start = Instant::now();
    let mut xs: Lanes<N_STATES> = [[0.0; LANES]; N_STATES];
    for (l, lane) in lanes.iter().enumerate() {
        ensemble::set_lane(&mut xs, l, &lane.x);
    }
    let mut t = 0.0;
    for k in 0..=s0.n_periods {
        for (l, lane) in lanes.iter_mut().enumerate() {
            if ens.is_active(l) {
                lane.x = ensemble::lane(&xs, l);
                lane.period(k);
                ensemble::set_lane(&mut xs, l, &lane.x);
            }
        }
        if k == s0.n_periods {
            break;
        }
        let t_next = lanes[0].time(k + 1);
        ens.input_changed();
        while t < t_next && (0..LANES).any(|l| ens.is_active(l)) {
            let mut sys = CarLanes {
                cars: std::array::from_fn(|l| &lanes[l].car),
                fns: &fns,
            };
            if let Err(e) = ens.step(&mut sys, &mut t, &mut xs, t_next) {
                // Not a lane's own failure (the tolerances): every lane has it.
                for (l, r) in result.iter_mut().enumerate() {
                    if ens.is_active(l) {
                        *r = Some(RunError::Integration {
                            scenario: lanes[l].sc.name.clone(),
                            method,
                            source: e.clone(),
                        });
                    }
                }
                return Some(collect(lanes, &setups, result, &ens, start, scs.len()));
            }
            for (l, r) in result.iter_mut().enumerate() {
                let sc = lanes[l].sc;
                if let (None, Some(e)) = (&r, ens.failure(l)) {
                    *r = Some(RunError::Integration {
                        scenario: sc.name.clone(),
                        method,
                        source: e.clone(),
                    });
                } else if r.is_none() && ens.stats().steps > sc.max_steps {
                    *r = Some(RunError::StepLimit {
                        scenario: sc.name.clone(),
                        method,
                        max_steps: sc.max_steps,
                        t,
                    });
                    ens.fail(
                        l,
                        SimError::MaxSteps {
                            t,
                            steps: ens.stats().steps,
                        },
                    );
                }
            }
        }
    }
    Some(collect(lanes, &setups, result, &ens, start, scs.len()))
}

/// The results of the first `n` lanes.
fn collect(
    lanes: Vec<Lane<'_>>,
    setups: &[Setup<'_>],
    result: Vec<Option<RunError>>,
    ens: &Ensemble<N_STATES, LANES>,
    start: Instant,
    n: usize,
) -> Vec<Result<Outcome, RunError>> {
    let wall = start.elapsed().as_secs_f64() / n as f64;
    lanes
        .into_iter()
        .zip(result)
        .enumerate()
        .take(n)
        .map(|(l, (lane, r))| match r {
            Some(e) => Err(e),
            None => Ok(lane.finish(
                &setups[l],
                ens.stats(),
                ens.worst_local_error(l),
                ens.name(),
                wall,
            )),
        })
        .collect()
}

/// One named figure of a run's summary.
#[derive(Clone, Debug, PartialEq)]
pub struct Metric {
    /// Name (also the sweep CSV column).
    pub name: &'static str,
    /// Value.
    pub value: f64,
    /// Unit.
    pub unit: &'static str,
}

impl Outcome {
    /// Peaks, final values, gate result, steps and timing.
    pub fn metrics(&self) -> Vec<Metric> {
        let ix = &self.ix;
        let tr = &self.trace;
        let peak =
            |f: &dyn Fn(usize) -> f64| (0..tr.t.len()).map(f).fold(0.0_f64, |m, v| m.max(v.abs()));
        let last = tr.t.len() - 1;
        let deg = 180.0 / std::f64::consts::PI;
        let mut v = vec![
            Metric {
                name: "peak_steer",
                value: peak(&|i| tr.u[i][ix.delta_sw]) * deg,
                unit: "deg",
            },
            Metric {
                name: "peak_yaw_rate",
                value: peak(&|i| tr.x[i][ix.r]) * deg,
                unit: "deg/s",
            },
            Metric {
                name: "peak_a_y",
                value: peak(&|i| tr.y[i][ix.a_y]),
                unit: "m/s^2",
            },
            Metric {
                name: "peak_roll",
                value: peak(&|i| tr.x[i][ix.phi]) * deg,
                unit: "deg",
            },
            Metric {
                name: "peak_roll_rate",
                value: peak(&|i| tr.x[i][ix.dphi]) * deg,
                unit: "deg/s",
            },
            Metric {
                name: "peak_pitch",
                value: peak(&|i| tr.x[i][ix.theta]) * deg,
                unit: "deg",
            },
            Metric {
                name: "peak_sideslip",
                value: peak(&|i| tr.y[i][ix.beta]) * deg,
                unit: "deg",
            },
            Metric {
                name: "peak_slip_angle",
                value: peak(&|i| {
                    ix.alpha
                        .iter()
                        .fold(0.0_f64, |m, &k| m.max(tr.y[i][k].abs()))
                }) * deg,
                unit: "deg",
            },
            Metric {
                name: "min_F_z",
                value: (0..tr.t.len())
                    .flat_map(|i| ix.f_z.iter().map(move |&k| tr.y[i][k]))
                    .fold(f64::INFINITY, f64::min),
                unit: "N",
            },
            Metric {
                name: "final_speed",
                value: tr.x[last][ix.v_x] * 3.6,
                unit: "km/h",
            },
            Metric {
                name: "final_yaw_rate",
                value: tr.x[last][ix.r] * deg,
                unit: "deg/s",
            },
            Metric {
                name: "final_x",
                value: tr.x[last][ix.x],
                unit: "m",
            },
            Metric {
                name: "final_y",
                value: tr.x[last][ix.y],
                unit: "m",
            },
        ];
        if let Some(g) = &self.gates {
            v.push(Metric {
                name: "gates_passed",
                value: if g.passed() { 1.0 } else { 0.0 },
                unit: "1",
            });
            v.push(Metric {
                name: "min_gate_margin",
                value: g
                    .results
                    .iter()
                    .map(|r| r.min_margin)
                    .fold(f64::INFINITY, f64::min),
                unit: "m",
            });
        }
        if let Some(n) = &self.nmpc {
            let count = n.solve_ms.len().max(1) as f64;
            v.push(Metric {
                name: "nmpc_solve_ms_mean",
                value: n.solve_ms.iter().sum::<f64>() / count,
                unit: "ms",
            });
            v.push(Metric {
                name: "nmpc_solve_ms_max",
                value: n.solve_ms.iter().fold(0.0, |m: f64, &v| m.max(v)),
                unit: "ms",
            });
            v.push(Metric {
                name: "nmpc_qp_iterations_mean",
                value: n.qp_iterations.iter().sum::<usize>() as f64 / count,
                unit: "1",
            });
            v.push(Metric {
                name: "nmpc_failures",
                value: n.failures as f64,
                unit: "1",
            });
            v.push(Metric {
                name: "slack_max",
                value: n.slack_max,
                unit: "1",
            });
        }
        if !tr.beta_est.is_empty() {
            let err = |i: usize| tr.beta_est[i] - tr.y[i][ix.beta];
            let n = tr.beta_est.len();
            let ms = (0..n).map(|i| err(i).powi(2)).sum::<f64>() / n as f64;
            v.push(Metric {
                name: "beta_rms_error",
                value: ms.sqrt() * deg,
                unit: "deg",
            });
            v.push(Metric {
                name: "beta_peak_error",
                value: (0..n).map(|i| err(i).abs()).fold(0.0, f64::max) * deg,
                unit: "deg",
            });
        }
        if let Some(e) = &self.local_error {
            v.push(Metric {
                name: "local_error",
                value: e.ratio,
                unit: "of tolerance",
            });
        }
        v.push(Metric {
            name: "steps",
            value: self.stats.steps as f64,
            unit: "1",
        });
        v.push(Metric {
            name: "wall",
            value: self.wall,
            unit: "s",
        });
        v.push(Metric {
            name: "real_time_factor",
            value: self.scenario.duration / self.wall.max(1e-12),
            unit: "1",
        });
        v
    }

    /// The value of metric `name`.
    pub fn metric(&self, name: &str) -> Option<f64> {
        self.metrics()
            .into_iter()
            .find(|m| m.name == name)
            .map(|m| m.value)
    }

    /// The printed summary.
    pub fn summary(&self) -> String {
        let sc = &self.scenario;
        let mut s = format!(
            "{}: {} ({}, {:.0} km/h, {} s, {}{}{})\n",
            sc.name,
            if sc.description.is_empty() {
                "-"
            } else {
                &sc.description
            },
            self.model,
            sc.speed_kmh,
            sc.duration,
            self.method,
            sc.integrator
                .dt
                .map(|d| format!(" dt = {d} s"))
                .unwrap_or_default(),
            match (sc.arc.enabled, sc.estimator.enabled, sc.estimator.updates) {
                (true, true, true) => ", ARC on, estimator on",
                (true, true, false) => ", ARC on, estimator open loop",
                (true, false, _) => ", ARC on",
                (false, true, true) => ", estimator on",
                (false, true, false) => ", estimator open loop",
                (false, false, _) => "",
            },
        );
        for m in self.metrics() {
            let shown = match m.name {
                "wall" => format!("{:.1} ms", m.value * 1e3),
                "steps" => format!("{:.0}", m.value),
                "gates_passed" => (if m.value == 1.0 { "yes" } else { "NO" }).to_string(),
                "real_time_factor" => format!("{:.1}x", m.value),
                "local_error" => match &self.local_error {
                    Some(e) => format!(
                        "{:.2e} of tolerance ({} at {:.3} s)",
                        e.ratio,
                        e.name.unwrap_or("?"),
                        e.t
                    ),
                    None => String::new(),
                },
                _ => format!("{:.4} {}", m.value, m.unit),
            };
            s.push_str(&format!("  {:<18} {shown}\n", m.name));
        }
        if let Some(g) = &self.gates {
            for r in &g.results {
                s.push_str(&format!(
                    "  gate {:<12} {} (closest wheel {:+.3} m inside the cones{})\n",
                    r.gate.name,
                    if !r.reached {
                        "not reached"
                    } else if r.passed {
                        "pass"
                    } else {
                        "FAIL"
                    },
                    r.min_margin,
                    if r.passed {
                        String::new()
                    } else {
                        format!(", {:.3} m outside at worst", r.worst_violation)
                    }
                ));
            }
        }
        if let Some(w) = self.accuracy_warning() {
            s.push_str(&format!("  WARNING: {w}\n"));
        }
        for w in &self.warnings {
            s.push_str(&format!("  warning: {w}\n"));
        }
        s.push_str(&format!(
            "  {} steps ({} rejected), {} rhs, {} Jacobians, {} LU\n",
            self.stats.steps,
            self.stats.rejected,
            self.stats.rhs_evals,
            self.stats.jac_evals,
            self.stats.lu_decomps
        ));
        s
    }

    /// When a fixed step was too large for the tolerance: what, where, when, and what to
    /// do about it.
    pub fn accuracy_warning(&self) -> Option<String> {
        let e = self.local_error.filter(|e| e.ratio > 1.0)?;
        let (rtol, atol) = self.scenario.integrator.tolerances();
        Some(format!(
            "{e} (rtol {rtol:e}, atol {atol:e}): the step {} s is too large for this \
             manoeuvre; the results may be wrong. Use a smaller `integrator.dt` or an \
             implicit method (`integrator.method = \"rosenbrock\"`)",
            self.scenario.integrator.dt.unwrap_or(f64::NAN)
        ))
    }

    /// CSV column headers: time, every state, input and output, with units.
    pub fn columns(&self) -> Vec<String> {
        let mut cols = crate::output::columns(Vehicle::of(&self.scenario).info);
        if !self.trace.beta_est.is_empty() {
            cols.push(crate::output::header("beta_est", "rad"));
            cols.push(crate::output::header("beta_true", "rad"));
        }
        cols
    }

    /// The rows of the CSV, in the order of [`Outcome::columns`]: one per output time.
    pub fn rows(&self) -> Vec<Vec<f64>> {
        (0..self.trace.t.len())
            .map(|i| {
                let mut row = Vec::with_capacity(3 + N_STATES + N_INPUTS + N_OUTPUTS);
                row.push(self.trace.t[i]);
                row.extend_from_slice(&self.trace.x[i]);
                row.extend_from_slice(&self.trace.u[i]);
                row.extend_from_slice(&self.trace.y[i]);
                if let Some(b) = self.trace.beta_est.get(i) {
                    row.push(*b);
                    row.push(self.trace.y[i][self.ix.beta]);
                }
                row
            })
            .collect()
    }

    /// Writes `DIR/<name>.csv`; returns its path.
    pub fn write_csv(&self, dir: &std::path::Path) -> Result<std::path::PathBuf, RunError> {
        let path = dir.join(format!("{}.csv", self.scenario.name));
        let err = |source: std::io::Error| RunError::Io {
            path: path.clone(),
            source,
        };
        let mut w = crate::output::SeriesWriter::create(&path, &self.columns()).map_err(err)?;
        for row in self.rows() {
            w.row(&row).map_err(err)?;
        }
        w.finish().map_err(err)?;
        Ok(path)
    }
}
