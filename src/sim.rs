//! Runs a [`Scenario`] on the 14-DOF car: the controllers (driver, cruise, ARC) sample
//! the state every `control_dt` and hold their outputs; in between the integrator of
//! the runtime advances the generated model, with the road heights computed from the
//! wheel positions at every evaluation.

use std::time::Instant;

use symdyn_runtime::{AnyIntegrator, Integrator, JacobianSource, MethodSpec, Stats, System};

use crate::control::{Course, CruiseControl, GateCheck, PathFollower, Pose};
use crate::scenario::{Road, Scenario, Steer};
use crate::vehicle::{Ix, Vehicle, M, N, NY, P};

/// The recorded history, one row per control period.
#[derive(Clone, Debug, Default)]
pub struct Trace {
    /// Time [s].
    pub t: Vec<f64>,
    /// States.
    pub x: Vec<[f64; N]>,
    /// Inputs.
    pub u: Vec<[f64; M]>,
    /// Outputs.
    pub y: Vec<[f64; NY]>,
}

/// A finished run.
#[derive(Clone, Debug)]
pub struct Outcome {
    /// The scenario as run.
    pub scenario: Scenario,
    /// The vehicle's name.
    pub model: &'static str,
    /// Parameters as run.
    pub params: [f64; P],
    /// History.
    pub trace: Trace,
    /// Integrator counts.
    pub stats: Stats,
    /// Integrator name.
    pub method: &'static str,
    /// Wall time of the integration loop (controllers included) [s].
    pub wall: f64,
    /// The course and its gates, for a lane change.
    pub course: Option<Course>,
    /// Gate results, for a lane change.
    pub gates: Option<GateCheck>,
    /// Indices of the names used.
    pub ix: Ix,
}

/// The car as a [`System`]: held controller inputs plus the road under each wheel.
struct Car<'a> {
    veh: &'a Vehicle,
    ix: Ix,
    p: [f64; P],
    held: [f64; M],
    /// Bump: absolute start x, length, height.
    bump: Option<(f64, f64, f64)>,
    /// Plausible magnitudes of the states.
    limits: [f64; N],
}

impl Car<'_> {
    /// Wheel-centre positions `(x, y)` in the ground frame, fl fr rl rr.
    fn wheels(&self, x: &[f64; N]) -> [(f64, f64); 4] {
        let ix = &self.ix;
        let (a, b) = (self.p[ix.p_a], self.p[ix.p_b]);
        let (tf, tr) = (0.5 * self.p[ix.p_t_f], 0.5 * self.p[ix.p_t_r]);
        let (s, c) = x[ix.psi].sin_cos();
        let at = |lx: f64, ly: f64| (x[ix.x] + lx * c - ly * s, x[ix.y] + lx * s + ly * c);
        [at(a, tf), at(a, -tf), at(-b, tr), at(-b, -tr)]
    }

    fn inputs(&self, x: &[f64; N]) -> [f64; M] {
        let mut u = self.held;
        if let Some((x0, len, h)) = self.bump {
            for (k, (xw, _)) in self.wheels(x).iter().enumerate() {
                let s = (xw - x0) / len;
                u[self.ix.z_r[k]] = if (0.0..=1.0).contains(&s) {
                    0.5 * h * (1.0 - (2.0 * std::f64::consts::PI * s).cos())
                } else {
                    0.0
                };
            }
        }
        u
    }
}

impl System<N> for Car<'_> {
    fn rhs(&mut self, t: f64, x: &[f64; N], dx: &mut [f64; N]) {
        let u = self.inputs(x);
        (self.veh.rhs)(t, x, &u, &self.p, dx);
    }

    fn jacobian(&mut self, t: f64, x: &[f64; N], jac: &mut [[f64; N]; N]) -> bool {
        let u = self.inputs(x);
        (self.veh.jacobian)(t, x, &u, &self.p, jac);
        true
    }


    fn state_name(&self, i: usize) -> Option<&str> {
        self.veh.info.state_names.get(i).copied()
    }

    fn state_limit(&self, i: usize) -> f64 {
        self.limits[i]
    }
}

/// Runs `sc`. An integration failure is an error naming the scenario, the method and
/// (from the runtime) the state and time.
pub fn run(sc: &Scenario) -> Result<Outcome, String> {
    sc.validate()?;
    let veh = Vehicle::new(sc.variant);
    let ix = Ix::new(veh.info)?;
    let mut p = veh.p0;
    for (k, v) in &sc.params {
        let i = veh
            .info
            .param_names
            .iter()
            .position(|n| n == k)
            .ok_or_else(|| format!("unknown parameter `{k}`"))?;
        p[i] = *v;
    }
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
            .ok_or_else(|| format!("unknown state `{k}`"))?;
        x[i] = *v;
    }
    let ic = &sc.integrator;
    let mut integ = AnyIntegrator::<N>::new(&MethodSpec {
        method: ic.method,
        dt: ic.dt,
        rtol: ic.rtol,
        atol: ic.atol,
        jacobian: JacobianSource::Analytic,
    })
    .map_err(|e| e.to_string())?;
    let bump = sc.road.as_ref().map(|r| match r {
        Road::Bump {
            height,
            length,
            start,
        } => (p[ix.p_a] + start, *length, *height),
    });
    let mut car = Car {
        veh: &veh,
        ix,
        p,
        held: [0.0; M],
        bump,
        limits: crate::vehicle::state_limits(veh.info),
    };
    // The controller period: at least one fixed step.
    let ctrl_dt = sc.control_dt.max(ic.dt.unwrap_or(0.0));
    let n_periods = (sc.duration / ctrl_dt).ceil() as usize;
    let m_t = p[ix.p_m_s] + 4.0 * p[ix.p_m_u];
    let wheelbase = p[ix.p_a] + p[ix.p_b];
    let mut cruise = CruiseControl::new(&sc.cruise, v0);
    let mut driver = PathFollower::new(&sc.driver);
    let course = sc.lane_change.as_ref().map(Course::new);
    let mut gates = course.as_ref().map(GateCheck::new);
    let mut arc = sc.arc.enabled.then(|| {
        let ap = symdyn_arc::vehicle::Params::from_array(&p);
        symdyn_arc::ArcController::new(sc.arc.gains(), &ap)
    });
    let mut trace = Trace::default();
    let mut y = [0.0; NY];
    let fail = |e: String| format!("scenario `{}`: {e}", sc.name);
    let start = Instant::now();
    let mut t = 0.0;
    for k in 0..=n_periods {
        let tk = (k as f64 * ctrl_dt).min(sc.duration);
        // Sensors see the state with the inputs held so far.
        (veh.outputs)(tk, &x, &car.inputs(&x), &p, &mut y);
        let mut held = car.held;
        held[ix.delta_sw] = match &sc.steer {
            Steer::None => 0.0,
            Steer::Step {
                angle_deg,
                t_start,
                ramp,
            } => angle_deg.to_radians() * ((tk - t_start) / ramp).clamp(0.0, 1.0),
            Steer::Sine {
                amplitude_deg,
                frequency_hz,
                t_start,
                cycles,
            } => {
                let s = (tk - t_start) * frequency_hz;
                if (0.0..=*cycles).contains(&s) {
                    amplitude_deg.to_radians() * (2.0 * std::f64::consts::PI * s).sin()
                } else {
                    0.0
                }
            }
            Steer::Driver => {
                let c = course.as_ref().expect("validated: a driver has a course");
                let pose = Pose {
                    x: x[ix.x],
                    y: x[ix.y],
                    psi: x[ix.psi],
                    v_x: x[ix.v_x],
                };
                driver.update(ctrl_dt, pose, wheelbase, p[ix.p_i_s], |xx| c.path_y(xx))
            }
        };
        let braking = sc.brake.as_ref().filter(|b| tk >= b.t_start);
        let drive = if braking.is_some() {
            0.0
        } else {
            cruise.update(ctrl_dt, x[ix.v_x], m_t, p[ix.p_r_e])
        };
        for k in 0..4 {
            held[ix.t_d[k]] = drive;
            held[ix.t_b[k]] = braking.map_or(0.0, |b| {
                let s = ((tk - b.t_start) / b.ramp).clamp(0.0, 1.0);
                s * if k < 2 { b.torque_front } else { b.torque_rear }
            });
        }
        if let Some(c) = arc.as_mut() {
            let f = c.update(
                ctrl_dt,
                symdyn_arc::Sensors {
                    a_y: y[ix.a_y],
                    phi: x[ix.phi],
                    dphi: x[ix.dphi],
                },
            );
            for k in 0..4 {
                held[ix.f_a[k]] = f[k];
            }
        }
        car.held = held;
        let u = car.inputs(&x);
        (veh.outputs)(tk, &x, &u, &p, &mut y);
        trace.t.push(tk);
        trace.x.push(x);
        trace.u.push(u);
        trace.y.push(y);
        if let Some(g) = gates.as_mut() {
            g.add(&car.wheels(&x));
        }
        if k == n_periods {
            break;
        }
        let t_next = ((k + 1) as f64 * ctrl_dt).min(sc.duration);
        // The held inputs jump here: no history across it.
        integ.reset();
        while t < t_next {
            integ
                .step(&mut car, &mut t, &mut x, t_next)
                .map_err(|e| fail(format!("{}: {e}", integ.name())))?;
            if integ.stats().steps > sc.max_steps {
                return Err(fail(format!(
                    "{}: more than {} steps (key `max_steps`) by t = {t:.4} s",
                    integ.name(),
                    sc.max_steps
                )));
            }
        }
    }
    let wall = start.elapsed().as_secs_f64();
    Ok(Outcome {
        scenario: sc.clone(),
        model: veh.info.name,
        params: p,
        trace,
        stats: integ.stats(),
        method: integ.name(),
        wall,
        course,
        gates,
        ix,
    })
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
            if sc.arc.enabled { ", ARC on" } else { "" },
        );
        for m in self.metrics() {
            let shown = match m.name {
                "wall" => format!("{:.1} ms", m.value * 1e3),
                "steps" => format!("{:.0}", m.value),
                "gates_passed" => (if m.value == 1.0 { "yes" } else { "NO" }).to_string(),
                "real_time_factor" => format!("{:.1}x", m.value),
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

    /// CSV column headers: time, every state, input and output, with units.
    pub fn columns(&self) -> Vec<String> {
        crate::output::columns(Vehicle::new(self.scenario.variant).info)
    }

    /// Writes `DIR/<name>.csv`; returns its path.
    pub fn write_csv(&self, dir: &std::path::Path) -> Result<std::path::PathBuf, String> {
        let path = dir.join(format!("{}.csv", self.scenario.name));
        let err = |e: std::io::Error| format!("cannot write {}: {e}", path.display());
        let mut w = crate::output::SeriesWriter::create(&path, &self.columns()).map_err(err)?;
        let mut row = Vec::with_capacity(1 + N + M + NY);
        for i in 0..self.trace.t.len() {
            row.clear();
            row.push(self.trace.t[i]);
            row.extend_from_slice(&self.trace.x[i]);
            row.extend_from_slice(&self.trace.u[i]);
            row.extend_from_slice(&self.trace.y[i]);
            w.row(&row).map_err(err)?;
        }
        w.finish().map_err(err)?;
        Ok(path)
    }
}
