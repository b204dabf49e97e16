//! The NMPC driver of `[steer] kind = "nmpc"`: symdyn-nmpc's real-time iteration on the
//! generated `path_single_track` model (the controller's model, not the plant), through
//! a lane-change [`Course`] whose cone lines are soft bounds on the axle centres'
//! lateral positions, with the friction ellipse of each axle as a soft bound too.
//!
//! The reference line of the path coordinates is the entry lane's centreline (the x
//! axis), so the curvature is zero, `s` is the car's x and `e_y` its y. Each sample: the
//! plan is shifted one sample on, the stage bounds and references are read off the course
//! at the predicted positions, the preparation phase linearises, the feedback phase
//! solves the QP from the measured state. Between samples the steer angle and drive force
//! follow the planned rates, as the controller's model assumes.

use symdyn_models::path_single_track as ctl;
use symdyn_nmpc::{IpmSettings, Nmpc, OcpQp, Soft, StageModel};
use symdyn_runtime::discrete::{Discrete, DiscreteError, DiscreteMethod, GeneratedModel};

use crate::control::Course;
use crate::scenario::NmpcCfg;

/// States of the controller's model.
pub const NX: usize = ctl::N_STATES;
/// Inputs of the controller's model.
pub const NU: usize = ctl::N_INPUTS;
/// Constraint rows: front and rear axle lateral positions, front and rear grip.
pub const NG: usize = 4;

const ROWS: [usize; NG] = [
    ctl::output::y_front,
    ctl::output::y_rear,
    ctl::output::grip_f,
    ctl::output::grip_r,
];

type Map = Discrete<GeneratedModel<ctl::Params, NX, NU>, NX, NU>;

/// The stages: the RK4 map of the controller's model over one stage, the four constraint
/// rows from its outputs and their exact Jacobians.
pub struct PathStages {
    /// The discrete map (its model's parameters are the controller's).
    pub map: Map,
}

impl StageModel<NX, NU, NG> for PathStages {
    fn dynamics(
        &mut self,
        _k: usize,
        x: &[f64; NX],
        u: &[f64; NU],
        xn: &mut [f64; NX],
        a: &mut [[f64; NX]; NX],
        b: &mut [[f64; NU]; NX],
    ) -> Result<(), DiscreteError> {
        self.map.step_with_sensitivities(0.0, x, u, xn, a, b)
    }

    fn constraints(
        &mut self,
        _k: usize,
        x: &[f64; NX],
        u: &[f64; NU],
        g: &mut [f64; NG],
        gx: &mut [[f64; NX]; NG],
        gu: &mut [[f64; NU]; NG],
    ) {
        let p = &self.map.model.params;
        let mut y = [0.0; ctl::N_OUTPUTS];
        let mut c = [[0.0; NX]; ctl::N_OUTPUTS];
        let mut d = [[0.0; NU]; ctl::N_OUTPUTS];
        ctl::outputs(0.0, x, u, p, &mut y);
        ctl::output_jacobian(0.0, x, u, p, &mut c);
        ctl::output_input_jacobian(0.0, x, u, p, &mut d);
        for (r, &o) in ROWS.iter().enumerate() {
            g[r] = y[o];
            gx[r] = c[o];
            gu[r] = d[o];
        }
    }
}

/// What the plant tells the driver each sample.
#[derive(Clone, Copy, Debug)]
pub struct Measured {
    /// Position x \[m\].
    pub x: f64,
    /// Position y \[m\].
    pub y: f64,
    /// Heading \[rad\].
    pub psi: f64,
    /// Body velocities [m/s] and yaw rate [rad/s].
    pub v_x: f64,
    /// Lateral velocity [m/s].
    pub v_y: f64,
    /// Yaw rate [rad/s].
    pub r: f64,
}

/// The plant's figures the controller's model takes.
#[derive(Clone, Copy, Debug)]
pub struct CarFigures {
    /// Total mass \[kg\].
    pub m: f64,
    /// Yaw inertia [kg m²].
    pub i_z: f64,
    /// CG to front axle \[m\].
    pub l_f: f64,
    /// CG to rear axle \[m\].
    pub l_r: f64,
    /// Larger of the two tracks \[m\].
    pub track: f64,
    /// Friction coefficient.
    pub mu: f64,
    /// Gravity [m/s²].
    pub g: f64,
}

/// The NMPC of `cfg` for the car of `car` tracking `v_ref` [m/s]: the controller's model
/// with the car's figures, RK4 over the stages, the weights and limits of `cfg`. The
/// course's bounds and references come per sample from [`set_stages`].
pub fn controller(cfg: &NmpcCfg, car: CarFigures, v_ref: f64) -> Nmpc<PathStages, NX, NU, NG> {
    let params = ctl::Params {
        m: car.m,
        I_z: car.i_z,
        l_f: car.l_f,
        l_r: car.l_r,
        mu: car.mu,
        g: car.g,
        ..ctl::Params::default()
    };
    let h = cfg.horizon / cfg.stages as f64;
    let map = Discrete::new(
        symdyn_runtime::generated_model!(ctl, params),
        DiscreteMethod::Rk4,
        h,
    )
    .expect("a validated horizon gives a positive step");
    let settings = IpmSettings {
        max_iter: cfg.max_qp_iter,
        ..IpmSettings::default()
    };
    let mut mpc = Nmpc::new(PathStages { map }, cfg.stages, settings);
    let steer = cfg.max_steer_deg.to_radians();
    let steer_rate = cfg.max_steer_rate_deg_s.to_radians();
    for (k, (c, b)) in mpc.cost.iter_mut().zip(mpc.bounds.iter_mut()).enumerate() {
        c.wx[VX] = cfg.w_speed;
        c.x_ref[VX] = v_ref;
        c.wx[R] = cfg.w_yaw_rate;
        c.wu = [cfg.w_steer_rate, cfg.w_jerk];
        b.lbu = [-steer_rate, -cfg.max_jerk];
        b.ubu = [steer_rate, cfg.max_jerk];
        b.lbx[DELTA] = -steer;
        b.ubx[DELTA] = steer;
        // The cruise control's limits: +0.5 g drive, -0.2 g engine braking.
        b.lbx[AD] = -0.2 * car.g;
        b.ubx[AD] = 0.5 * car.g;
        let grip = Soft {
            l2: cfg.grip_l2,
            l1: cfg.grip_l1,
        };
        b.ug[2] = cfg.grip_max;
        b.ug[3] = cfg.grip_max;
        b.soft_g[2] = Some(grip);
        b.soft_g[3] = Some(grip);
        let cones = Soft {
            l2: cfg.cone_l2,
            l1: cfg.cone_l1,
        };
        b.soft_g[0] = Some(cones);
        b.soft_g[1] = Some(cones);
        // The terminal stage weighs what the horizon leaves for later more.
        if k == cfg.stages {
            c.wx[VX] *= 2.0;
        }
    }
    mpc
}

/// The stage bounds (the cone lines at each axle's predicted position, less half the
/// track and the margin) and references (the lane-change path and its direction) along
/// `mpc`'s predicted states.
pub fn set_stages(
    mpc: &mut Nmpc<PathStages, NX, NU, NG>,
    cfg: &NmpcCfg,
    course: &Course,
    car: &CarFigures,
) {
    let half = 0.5 * car.track + cfg.cone_margin;
    for k in 0..=mpc.horizon() {
        let s = mpc.states()[k][S];
        let (c, b) = (&mut mpc.cost[k], &mut mpc.bounds[k]);
        c.wx[EY] = cfg.w_path;
        c.x_ref[EY] = course.path_y(s);
        c.wx[EPSI] = cfg.w_heading;
        c.x_ref[EPSI] = course.path_slope(s).atan();
        for (row, x) in [(0, s + car.l_f), (1, s - car.l_r)] {
            let (lo, hi) = match course.corridor(x) {
                Some((right, left)) => (right + half, left - half),
                None => (f64::NEG_INFINITY, f64::INFINITY),
            };
            b.lg[row] = lo;
            b.ug[row] = hi;
        }
    }
}

impl Default for CarFigures {
    /// The body's defaults (`vehicle14.body`) at μ = 0.9.
    fn default() -> Self {
        CarFigures {
            m: 1720.0,
            i_z: 2420.0,
            l_f: 1.14,
            l_r: 1.40,
            track: 1.5,
            mu: 0.9,
            g: 9.81,
        }
    }
}

/// The NMPC driver and what it recorded.
pub struct NmpcDriver {
    mpc: Nmpc<PathStages, NX, NU, NG>,
    cfg: NmpcCfg,
    course: Course,
    car: CarFigures,
    started: bool,
    /// The commanded road-wheel angle \[rad\] and drive force \[N\] (the controller's own
    /// states), and the planned rates.
    delta: f64,
    f_x: f64,
    rate: [f64; NU],
    /// Wall time of each sample's preparation + feedback \[ms\].
    pub solve_ms: Vec<f64>,
    /// Interior-point iterations of each sample's QP.
    pub qp_iterations: Vec<usize>,
    /// The largest soft slack of any sample's QP (cones in metres, grip in shares).
    pub slack_max: f64,
    /// Samples whose QP failed (the shifted plan was kept).
    pub failures: usize,
    /// The first `record_qps` samples' QPs.
    pub qps: Vec<OcpQp<NX, NU, NG>>,
}

const S: usize = ctl::state::s;
const EY: usize = ctl::state::e_y;
const EPSI: usize = ctl::state::e_psi;
const VX: usize = ctl::state::v_x;
const VY: usize = ctl::state::v_y;
const R: usize = ctl::state::r;
const DELTA: usize = ctl::state::delta;
const AD: usize = ctl::state::a_d;

impl NmpcDriver {
    /// A driver for `course` with settings `cfg`, tracking `v_ref` [m/s], for the car of
    /// `car`. `cfg` has been validated.
    pub fn new(cfg: &NmpcCfg, course: &Course, car: CarFigures, v_ref: f64) -> Self {
        let mpc = controller(cfg, car, v_ref);
        NmpcDriver {
            mpc,
            cfg: cfg.clone(),
            course: course.clone(),
            car,
            started: false,
            delta: 0.0,
            f_x: 0.0,
            rate: [0.0; NU],
            solve_ms: Vec::new(),
            qp_iterations: Vec::new(),
            slack_max: 0.0,
            failures: 0,
            qps: Vec::new(),
        }
    }

    /// The sample period \[s\].
    pub fn period(&self) -> f64 {
        1.0 / self.cfg.sample_hz
    }

    /// The controller's state from the plant's.
    fn state(&self, m: &Measured) -> [f64; NX] {
        let mut x = [0.0; NX];
        x[S] = m.x;
        x[EY] = m.y;
        x[EPSI] = m.psi;
        x[VX] = m.v_x;
        x[VY] = m.v_y;
        x[R] = m.r;
        x[DELTA] = self.delta;
        x[AD] = self.f_x / self.car.m;
        x
    }

    fn set_stages(&mut self) {
        set_stages(&mut self.mpc, &self.cfg, &self.course, &self.car);
    }

    /// One sample at the plant state `m`: the real-time iteration; the road-wheel angle
    /// \[rad\] and drive force \[N\] to apply now.
    pub fn sample(&mut self, m: &Measured) -> (f64, f64) {
        let start = std::time::Instant::now();
        let x0 = self.state(m);
        if !self.started {
            // The first plan: the state held straight at its speed, then a few full SQP
            // iterations so that the run starts from a converged plan.
            let _ = self.mpc.initialize(&x0, &[0.0; NU]);
            self.started = true;
            for _ in 0..5 {
                self.set_stages();
                if self.mpc.prepare().is_err() || self.mpc.feedback(&x0).is_err() {
                    break;
                }
            }
        } else {
            // The plan from the last sample, one sample period on (the stages may be
            // longer than the period).
            let h = self.cfg.horizon / self.cfg.stages as f64;
            self.mpc.advance(self.period() / h);
        }
        self.set_stages();
        let result = self.mpc.prepare().and_then(|()| {
            if self.qps.len() < self.cfg.record_qps {
                // The QP as feedback completes it: x̄_0 relative to the plan's first state.
                let mut qp = self.mpc.qp().clone();
                let first = self.mpc.states()[0];
                qp.x0 = core::array::from_fn(|i| x0[i] - first[i]);
                self.qps.push(qp);
            }
            self.mpc.feedback(&x0)
        });
        match result {
            Ok(u) => {
                self.rate = u;
                let qp = self.mpc.qp_stats();
                self.qp_iterations.push(qp.iterations);
                self.slack_max = self.slack_max.max(self.mpc.qp_solver().slack_max());
            }
            Err(_) => {
                // The last plan's rates stay (zero before the first plan).
                self.failures += 1;
                self.qp_iterations.push(self.cfg.max_qp_iter);
            }
        }
        self.solve_ms.push(start.elapsed().as_secs_f64() * 1e3);
        (self.delta, self.f_x)
    }

    /// The commanded road-wheel angle \[rad\] and drive force \[N\] now.
    pub fn command(&self) -> (f64, f64) {
        (self.delta, self.f_x)
    }

    /// Advances the commanded angle and force by the planned rates over `dt` \[s\]
    /// (between samples), within their limits.
    pub fn hold(&mut self, dt: f64) {
        let steer = self.cfg.max_steer_deg.to_radians();
        let weight = self.car.m * self.car.g;
        self.delta = (self.delta + self.rate[0] * dt).clamp(-steer, steer);
        self.f_x = (self.f_x + self.car.m * self.rate[1] * dt).clamp(-0.2 * weight, 0.5 * weight);
    }
}
