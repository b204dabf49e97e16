//! The driver side of a scenario, plain Rust around the generated model: a PI cruise
//! control on drive torque, a pure-pursuit path follower with preview and a
//! steering-rate limit, and the ISO 3888-1 double-lane-change geometry with its gate
//! check.

use crate::scenario::{Cruise, Driver, LaneChange, Standard};

/// PI speed control: requested acceleration `kp e + ki ∫e`, as drive torque split
/// equally over the four wheels.
#[derive(Clone, Debug)]
pub struct CruiseControl {
    cfg: Cruise,
    /// Target speed [m/s].
    pub target: f64,
    integral: f64,
}

impl CruiseControl {
    /// Holds `target` [m/s].
    pub fn new(cfg: &Cruise, target: f64) -> Self {
        CruiseControl {
            cfg: cfg.clone(),
            target,
            integral: 0.0,
        }
    }

    /// Drive torque per wheel [N m] after one period `dt` at speed `v_x`, for a car of
    /// mass `m_t` and rolling radius `r_e`.
    pub fn update(&mut self, dt: f64, v_x: f64, m_t: f64, r_e: f64) -> f64 {
        if !self.cfg.enabled {
            return 0.0;
        }
        let e = self.target - v_x;
        // Anti-windup: the integral alone may ask for at most 0.3 g.
        let lim = 0.3 * 9.81 / self.cfg.ki.max(1e-9);
        self.integral = (self.integral + e * dt).clamp(-lim, lim);
        let accel = self.cfg.kp * e + self.cfg.ki * self.integral;
        // Traction and engine-braking limits of a sedan: +0.5 g / -0.2 g.
        let accel = accel.clamp(-0.2 * 9.81, 0.5 * 9.81);
        m_t * accel * r_e / 4.0
    }
}

/// One lane of the course: its extent along x and its cone lines.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Gate {
    /// Name in reports.
    pub name: &'static str,
    /// Start along x \[m\].
    pub x0: f64,
    /// End along x \[m\].
    pub x1: f64,
    /// Right cone line (smaller y) \[m\].
    pub y_right: f64,
    /// Left cone line \[m\].
    pub y_left: f64,
}

impl Gate {
    /// Lane centre.
    pub fn centre(&self) -> f64 {
        0.5 * (self.y_right + self.y_left)
    }
}

/// The ISO 3888-1 course: entry lane, side lane, exit lane; the reference path through
/// their centres with half-cosine transitions.
#[derive(Clone, Debug)]
pub struct Course {
    /// The three lanes, in order.
    pub gates: [Gate; 3],
    /// End of the run-out \[m\].
    pub end: f64,
}

impl Course {
    /// The course of `lc`. ISO 3888-1: lanes 1.1w + 0.25, 1.2w + 0.25 and 1.3w + 0.25 wide
    /// (w the vehicle width), sections 15, 30, 25, 25, 15 m, then 15 m of run-out.
    /// ISO 3888-2: lanes 1.1w + 0.25, w + 1 and 1.3w + 0.25 (at least 3 m), sections 12,
    /// 13.5, 11, 12.5, 12 m (61 m), then 15 m of run-out. In both the exit lane's right
    /// cone line continues the entry lane's.
    pub fn new(lc: &LaneChange) -> Course {
        let w = lc.vehicle_width;
        let x0 = lc.start;
        let w1 = 1.1 * w + 0.25;
        let (w2, w3, [l1, l2, l3, l4, l5]) = match lc.standard {
            Standard::Iso3888_1 => (
                1.2 * w + 0.25,
                1.3 * w + 0.25,
                [15.0, 30.0, 25.0, 25.0, 15.0],
            ),
            Standard::Iso3888_2 => (
                w + 1.0,
                (1.3 * w + 0.25).max(3.0),
                [12.0, 13.5, 11.0, 12.5, 12.0],
            ),
        };
        let entry = Gate {
            name: "entry lane",
            x0,
            x1: x0 + l1,
            y_right: -0.5 * w1,
            y_left: 0.5 * w1,
        };
        let side = Gate {
            name: "side lane",
            x0: x0 + l1 + l2,
            x1: x0 + l1 + l2 + l3,
            y_right: lc.offset(),
            y_left: lc.offset() + w2,
        };
        let x_exit = x0 + l1 + l2 + l3 + l4;
        let exit = Gate {
            name: "exit lane",
            x0: x_exit,
            x1: x_exit + l5,
            y_right: -0.5 * w1,
            y_left: -0.5 * w1 + w3,
        };
        Course {
            gates: [entry, side, exit],
            end: x_exit + l5 + 15.0,
        }
    }

    /// The cone lines `(right, left)` at `x`, inside a lane; `None` between lanes.
    pub fn corridor(&self, x: f64) -> Option<(f64, f64)> {
        self.gates
            .iter()
            .find(|g| (g.x0..=g.x1).contains(&x))
            .map(|g| (g.y_right, g.y_left))
    }

    /// The slope `dy/dx` of [`Self::path_y`] (central difference over 1 cm).
    pub fn path_slope(&self, x: f64) -> f64 {
        (self.path_y(x + 0.005) - self.path_y(x - 0.005)) / 0.01
    }

    /// The reference path y(x): lane centres joined by half-cosine transitions.
    pub fn path_y(&self, x: f64) -> f64 {
        let [a, b, c] = &self.gates;
        let blend = |x: f64, x0: f64, x1: f64, y0: f64, y1: f64| {
            let s = ((x - x0) / (x1 - x0)).clamp(0.0, 1.0);
            y0 + (y1 - y0) * 0.5 * (1.0 - (std::f64::consts::PI * s).cos())
        };
        if x < b.x0 {
            blend(x, a.x1, b.x0, a.centre(), b.centre())
        } else {
            blend(x, b.x1, c.x0, b.centre(), c.centre())
        }
    }

    /// Cone positions `(x, y)`: both lines of every lane, about every 2.5 m.
    pub fn cones(&self) -> Vec<(f64, f64)> {
        let mut v = Vec::new();
        for g in &self.gates {
            let n = ((g.x1 - g.x0) / 2.5).round().max(1.0) as usize;
            for k in 0..=n {
                let x = g.x0 + (g.x1 - g.x0) * k as f64 / n as f64;
                v.push((x, g.y_right));
                v.push((x, g.y_left));
            }
        }
        v
    }
}

/// The result of one lane for the wheels of the car.
#[derive(Clone, Debug, PartialEq)]
pub struct GateResult {
    /// The lane.
    pub gate: Gate,
    /// Whether no wheel centre left the lane.
    pub passed: bool,
    /// Largest distance a wheel centre was outside a cone line \[m\] (0 when passed).
    pub worst_violation: f64,
    /// Smallest distance of a wheel centre inside the cone lines \[m\] (negative when
    /// outside).
    pub min_margin: f64,
    /// Whether any wheel reached the lane at all (a run that ended early may not).
    pub reached: bool,
}

/// Tracks the wheels through the lanes.
#[derive(Clone, Debug)]
pub struct GateCheck {
    /// Per lane.
    pub results: Vec<GateResult>,
}

impl GateCheck {
    /// A check of `course`.
    pub fn new(course: &Course) -> GateCheck {
        GateCheck {
            results: course
                .gates
                .iter()
                .map(|g| GateResult {
                    gate: *g,
                    passed: true,
                    worst_violation: 0.0,
                    min_margin: f64::INFINITY,
                    reached: false,
                })
                .collect(),
        }
    }

    /// Adds the wheel-centre positions of one sample.
    pub fn add(&mut self, wheels: &[(f64, f64); 4]) {
        for r in &mut self.results {
            for &(x, y) in wheels {
                if x < r.gate.x0 || x > r.gate.x1 {
                    continue;
                }
                r.reached = true;
                let margin = (y - r.gate.y_right).min(r.gate.y_left - y);
                r.min_margin = r.min_margin.min(margin);
                if margin < 0.0 {
                    r.passed = false;
                    r.worst_violation = r.worst_violation.max(-margin);
                }
            }
        }
    }

    /// Whether every lane was reached and passed.
    pub fn passed(&self) -> bool {
        self.results.iter().all(|r| r.reached && r.passed)
    }
}

/// Pure pursuit with preview: steer toward the point of the path one look-ahead
/// distance ahead, plus the steady-state understeer correction, through a
/// steering-wheel rate limit.
#[derive(Clone, Debug)]
pub struct PathFollower {
    cfg: Driver,
    /// The current steering-wheel angle \[rad\].
    pub delta_sw: f64,
}

/// The pose and speed the driver sees.
#[derive(Clone, Copy, Debug)]
pub struct Pose {
    /// Position x \[m\].
    pub x: f64,
    /// Position y \[m\].
    pub y: f64,
    /// Heading \[rad\].
    pub psi: f64,
    /// Forward speed [m/s].
    pub v_x: f64,
}

impl PathFollower {
    /// A driver with settings `cfg`, wheel straight.
    pub fn new(cfg: &Driver) -> Self {
        PathFollower {
            cfg: cfg.clone(),
            delta_sw: 0.0,
        }
    }

    /// The steering-wheel angle after one period `dt`, for wheelbase `l` and steering
    /// ratio `i_s`, following `path_y`.
    pub fn update(
        &mut self,
        dt: f64,
        pose: Pose,
        l: f64,
        i_s: f64,
        path_y: impl Fn(f64) -> f64,
    ) -> f64 {
        let c = &self.cfg;
        let v = pose.v_x.max(0.0);
        let look = (c.preview_time * v).clamp(c.min_look_ahead, c.max_look_ahead);
        let xt = pose.x + look;
        let yt = path_y(xt + c.path_lead);
        let (s, co) = pose.psi.sin_cos();
        let dx = (xt - pose.x) * co + (yt - pose.y) * s;
        let dy = -(xt - pose.x) * s + (yt - pose.y) * co;
        let curvature = 2.0 * dy / (dx * dx + dy * dy).max(1e-6);
        let delta = (l * curvature).atan() + c.understeer_gradient * v * v * curvature;
        let cmd = i_s * delta;
        let max_step = c.max_rate_deg_s.to_radians() * dt;
        self.delta_sw += (cmd - self.delta_sw).clamp(-max_step, max_step);
        self.delta_sw
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lc() -> LaneChange {
        LaneChange {
            start: 20.0,
            vehicle_width: 1.75,
            offset: Some(3.5),
            standard: Standard::Iso3888_1,
        }
    }

    #[test]
    fn course_has_the_iso_widths_and_a_smooth_path_through_the_centres() {
        let c = Course::new(&lc());
        let [a, b, e] = &c.gates;
        assert!((a.y_left - a.y_right - (1.1 * 1.75 + 0.25)).abs() < 1e-12);
        assert!((b.y_left - b.y_right - (1.2 * 1.75 + 0.25)).abs() < 1e-12);
        assert!((e.y_left - e.y_right - (1.3 * 1.75 + 0.25)).abs() < 1e-12);
        assert_eq!(b.y_right, 3.5);
        assert_eq!(
            e.y_right, a.y_right,
            "exit right line in line with the entry's"
        );
        for g in &c.gates {
            for k in 0..=10 {
                let x = g.x0 + (g.x1 - g.x0) * k as f64 / 10.0;
                assert!((c.path_y(x) - g.centre()).abs() < 1e-12);
            }
        }
        // Continuous and monotone in the transitions.
        let mut prev = c.path_y(a.x1);
        for k in 1..=300 {
            let y = c.path_y(a.x1 + 0.1 * k as f64);
            assert!(y >= prev - 1e-12 && (y - prev).abs() < 0.05);
            prev = y;
        }
    }

    #[test]
    fn gate_check_measures_margins() {
        let c = Course::new(&lc());
        let mut g = GateCheck::new(&c);
        g.add(&[(25.0, 0.0), (25.0, 0.5), (25.0, -0.5), (25.0, 1.2)]);
        let r = &g.results[0];
        assert!(!r.passed);
        assert!((r.worst_violation - (1.2 - 0.5 * (1.1 * 1.75 + 0.25))).abs() < 1e-12);
        assert!(!g.passed());
    }

    #[test]
    fn driver_steers_toward_the_path_within_its_rate_limit() {
        let cfg = Driver::default();
        let mut d = PathFollower::new(&cfg);
        let pose = Pose {
            x: 0.0,
            y: 0.0,
            psi: 0.0,
            v_x: 20.0,
        };
        let a = d.update(0.01, pose, 2.54, 17.0, |_| 1.0);
        assert!(a > 0.0, "a path to the left steers left");
        assert!((a - cfg.max_rate_deg_s.to_radians() * 0.01).abs() < 1e-12);
        // On the path, heading along it: straight ahead in the end.
        let mut d = PathFollower::new(&cfg);
        let a = d.update(1.0, pose, 2.54, 17.0, |_| 0.0);
        assert_eq!(a, 0.0);
    }

    #[test]
    fn cruise_pushes_toward_the_target_and_is_off_when_disabled() {
        let mut c = CruiseControl::new(&Cruise::default(), 20.0);
        assert!(c.update(0.01, 19.0, 1720.0, 0.285) > 0.0);
        assert!(c.update(0.01, 21.0, 1720.0, 0.285) < 0.0);
        let off = Cruise {
            enabled: false,
            ..Cruise::default()
        };
        assert_eq!(
            CruiseControl::new(&off, 20.0).update(0.01, 0.0, 1720.0, 0.285),
            0.0
        );
    }
}
