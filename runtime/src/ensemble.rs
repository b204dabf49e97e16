//! Ensembles: `W` independent copies of a system integrated in lock-step, one state
//! per lane of `[f64; W]` (structure of arrays: `x[i][l]` is state `i` of lane `l`),
//! for the generated lane functions (`NAME::lanes`), which evaluate every lane in one
//! call with SIMD.
//!
//! Every lane shares the time and the step. Euler and RK4 take the fixed step, so each
//! lane's solution is bit for bit the one-lane [`Euler`](crate::Euler) or
//! [`Rk4`](crate::Rk4) run (and their error monitors agree too). Dopri5 and Rosenbrock
//! (ROS34PW2) choose one step for all lanes from the worst lane's error estimate, so a
//! lane takes steps no longer than it would alone and meets its tolerance.
//!
//! A lane that fails (a NaN, a state beyond its plausible limit, a singular iteration
//! matrix, a step it needs below the minimum) stops alone: its state is frozen at its
//! last good value, its failure is kept by lane ([`Ensemble::failure`]) and the others go
//! on. With every lane stopped, a step moves time to its stop time: nothing is left to
//! integrate.

#[cfg(not(feature = "std"))]
#[allow(unused_imports)]
use crate::float::Float as _;

use crate::any::{Method, MethodSpec, SpecError};
use crate::explicit::{clip, fixed_step};
use crate::explicit::{
    A21, A31, A32, A41, A42, A43, A51, A52, A53, A54, A61, A62, A63, A64, A65, A71, A73, A74, A75,
    A76, C2, C3, C4, C5, E1, E3, E4, E5, E6, E7,
};
use crate::implicit::{R_A, R_B, R_BH, R_C, R_G, R_GM};
use crate::linalg::{JacobianSource, Lu};
use crate::{LocalError, SimError, Stats, Tolerances};

/// A state of every lane: `x[i][l]` is state `i` of lane `l`.
pub type Lanes<const N: usize, const W: usize> = [[f64; W]; N];

/// `W` independent systems of `N` states evaluated at once (the lanes share the time).
pub trait LaneSystem<const N: usize, const W: usize> {
    /// `dx[i][l]` = time derivative of state `i` of lane `l` at `(t, x)`.
    fn rhs(&mut self, t: f64, x: &Lanes<N, W>, dx: &mut Lanes<N, W>);

    /// `jac[i][j][l]` = ∂dx_i/∂x_j of lane `l`; `false` when the system has none (the
    /// implicit method then differences the rhs, every lane in one call per column).
    fn jacobian(&mut self, t: f64, x: &Lanes<N, W>, jac: &mut [Lanes<N, W>; N]) -> bool {
        let _ = (t, x, jac);
        false
    }

    /// The name of state `i`, for errors.
    fn state_name(&self, i: usize) -> Option<&'static str> {
        let _ = i;
        None
    }

    /// The plausible magnitude of state `i` (a lane beyond it fails).
    fn state_limit(&self, i: usize) -> f64 {
        let _ = i;
        f64::INFINITY
    }
}

/// Lane `l` of `x` as one state vector.
pub fn lane<const N: usize, const W: usize>(x: &Lanes<N, W>, l: usize) -> [f64; N] {
    core::array::from_fn(|i| x[i][l])
}

/// Writes the state vector `v` into lane `l` of `x`.
pub fn set_lane<const N: usize, const W: usize>(x: &mut Lanes<N, W>, l: usize, v: &[f64; N]) {
    for (xi, vi) in x.iter_mut().zip(v) {
        xi[l] = *vi;
    }
}

/// `out = x + a k` in every lane.
fn axpy<const N: usize, const W: usize>(
    out: &mut Lanes<N, W>,
    x: &Lanes<N, W>,
    a: f64,
    k: &Lanes<N, W>,
) {
    for ((o, xi), ki) in out.iter_mut().zip(x).zip(k) {
        for l in 0..W {
            o[l] = xi[l] + a * ki[l];
        }
    }
}

/// The check of [`crate::check_finite`] for lane `l` at `t`.
fn check_lane<const N: usize, const W: usize, S: LaneSystem<N, W>>(
    sys: &S,
    t: f64,
    x: &Lanes<N, W>,
    l: usize,
) -> Result<(), SimError> {
    for (i, xi) in x.iter().enumerate() {
        let v = xi[l];
        if !v.is_finite() {
            return Err(SimError::NonFinite {
                state: i,
                name: sys.state_name(i),
                t,
            });
        }
        let limit = sys.state_limit(i);
        if v.abs() > limit {
            return Err(SimError::OutOfRange {
                state: i,
                name: sys.state_name(i),
                t,
                value: v,
                limit,
            });
        }
    }
    Ok(())
}

/// The RMS error norm of lane `l` (Hairer's), from the step's start `x`, end `y` and
/// error `e`.
fn lane_norm<const N: usize, const W: usize>(
    tol: &Tolerances<N>,
    x: &Lanes<N, W>,
    y: &Lanes<N, W>,
    e: &Lanes<N, W>,
    l: usize,
) -> f64 {
    if N == 0 {
        return 0.0;
    }
    let (xl, yl, el) = (lane(x, l), lane(y, l), lane(e, l));
    let mut sc = [0.0; N];
    tol.scale(&xl, &yl, &mut sc);
    crate::rms(&el, &sc)
}

/// The integrators an ensemble can run.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Kind {
    Euler,
    Rk4,
    Dopri5,
    Rosenbrock,
}

/// Lock-step integration of `W` lanes by Euler, RK4, Dopri5 or Rosenbrock (see the
/// module documentation).
pub struct Ensemble<const N: usize, const W: usize> {
    kind: Kind,
    method: Method,
    /// Fixed step, or the adaptive methods' current proposal (0: not chosen yet).
    h: f64,
    fixed: bool,
    tol: Tolerances<N>,
    source: JacobianSource,
    active: [bool; W],
    failures: [Option<SimError>; W],
    worst: [Option<LocalError>; W],
    /// The lane whose error chose the last adaptive step.
    limiting: Option<usize>,
    /// The derivative at the end of the last step (first same as last), valid while
    /// `fresh`: the fixed-step monitors and Dopri5's first stage.
    k_end: Lanes<N, W>,
    y_end: Lanes<N, W>,
    t_end: f64,
    fresh: bool,
    facold: f64,
    k: [Lanes<N, W>; 7],
    tmp: Lanes<N, W>,
    jac: [Lanes<N, W>; N],
    lu: [Lu<f64, N>; W],
    stats: Stats,
}

impl<const N: usize, const W: usize> Ensemble<N, W> {
    /// An ensemble integrator for `spec`: `euler` and `rk4` (the step `dt`), `dopri5`,
    /// and `rosenbrock` (adaptive, or fixed with `dt`); other methods are refused.
    pub fn new(spec: &MethodSpec) -> Result<Self, SpecError> {
        let kind = match spec.method {
            Method::Euler => Kind::Euler,
            Method::Rk4 => Kind::Rk4,
            Method::Dopri5 => Kind::Dopri5,
            Method::Rosenbrock => Kind::Rosenbrock,
            m => return Err(SpecError::NoEnsemble(m)),
        };
        if kind == Kind::Dopri5 && spec.dt.is_some() {
            return Err(SpecError::AdaptiveOnly(spec.method));
        }
        let fixed = matches!(kind, Kind::Euler | Kind::Rk4)
            || (kind == Kind::Rosenbrock && spec.dt.is_some());
        let h = match (fixed, spec.dt) {
            (true, Some(dt)) if dt.is_finite() && dt > 0.0 => dt,
            (true, Some(dt)) => return Err(SpecError::BadStep(dt)),
            (true, None) => return Err(SpecError::NeedsStep(spec.method)),
            (false, _) => 0.0,
        };
        let (rtol, atol) = (spec.rtol, spec.atol);
        if !(rtol.is_finite() && rtol > 0.0 && atol.is_finite() && atol > 0.0) {
            return Err(SpecError::BadTolerance { rtol, atol });
        }
        Ok(Ensemble {
            kind,
            method: spec.method,
            h,
            fixed,
            tol: Tolerances::uniform(rtol, atol),
            source: spec.jacobian,
            active: [true; W],
            failures: core::array::from_fn(|_| None),
            worst: [None; W],
            limiting: None,
            k_end: [[0.0; W]; N],
            y_end: [[0.0; W]; N],
            t_end: f64::NAN,
            fresh: false,
            facold: 1e-4,
            k: [[[0.0; W]; N]; 7],
            tmp: [[0.0; W]; N],
            jac: [[[0.0; W]; N]; N],
            lu: core::array::from_fn(|_| Lu::empty()),
            stats: Stats::default(),
        })
    }

    /// The method's name (as [`Method`] spells it).
    pub fn name(&self) -> &'static str {
        self.method.name()
    }

    /// Counters over all lanes (one step, or one rhs call, counts once for all).
    pub fn stats(&self) -> Stats {
        self.stats
    }

    /// Whether lane `l` is still integrating.
    pub fn is_active(&self, l: usize) -> bool {
        self.active.get(l).copied().unwrap_or(false)
    }

    /// Why lane `l` stopped, if it did.
    pub fn failure(&self, l: usize) -> Option<&SimError> {
        self.failures.get(l).and_then(|f| f.as_ref())
    }

    /// Stops lane `l` with `error` (a caller's limit, e.g. a step budget); its state is
    /// frozen from here on.
    pub fn fail(&mut self, l: usize, error: SimError) {
        if l < W && self.active[l] {
            self.active[l] = false;
            self.failures[l] = Some(error);
        }
    }

    /// The worst local error estimate of lane `l` relative to its tolerance (the
    /// fixed-step monitors of Euler and RK4, as the one-lane integrators report it).
    pub fn worst_local_error(&self, l: usize) -> Option<LocalError> {
        self.worst.get(l).copied().flatten()
    }

    /// The lane whose error estimate chose the last adaptive step.
    pub fn limiting_lane(&self) -> Option<usize> {
        self.limiting
    }

    /// The tolerances the adaptive methods and the monitors use.
    pub fn set_tolerances(&mut self, tol: Tolerances<N>) {
        self.tol = tol;
    }

    /// The inputs jumped at the current time: derivatives kept from before are stale.
    pub fn input_changed(&mut self) {
        self.fresh = false;
    }

    /// One step of every active lane from `t` towards `t_stop` (never past it).
    /// Errors are the caller's (a bad tolerance); a lane's own failure stops that lane.
    pub fn step<S: LaneSystem<N, W>>(
        &mut self,
        sys: &mut S,
        t: &mut f64,
        x: &mut Lanes<N, W>,
        t_stop: f64,
    ) -> Result<(), SimError> {
        if t_stop.is_nan() || t_stop <= *t {
            return Ok(());
        }
        self.tol.validate()?;
        if !self.active.iter().any(|&a| a) {
            *t = t_stop;
            return Ok(());
        }
        let x0 = *x;
        match self.kind {
            Kind::Euler | Kind::Rk4 => self.fixed_step(sys, t, x, t_stop)?,
            Kind::Dopri5 => self.dopri5(sys, t, x, t_stop)?,
            Kind::Rosenbrock => self.rosenbrock(sys, t, x, t_stop)?,
        }
        // A stopped lane keeps its last good state (and the end of the step is then that
        // state, so the next step still starts where this one ended).
        if self.active.iter().any(|a| !a) {
            for l in 0..W {
                if !self.active[l] {
                    set_lane(x, l, &lane(&x0, l));
                }
            }
            self.y_end = *x;
        }
        Ok(())
    }

    /// `k1 = f(t, x)`: the stored end derivative when `(t, x)` is where the last step
    /// ended.
    fn first_stage<S: LaneSystem<N, W>>(&mut self, sys: &mut S, t: f64, x: &Lanes<N, W>) {
        if self.fresh && t == self.t_end && *x == self.y_end {
            self.k[0] = self.k_end;
        } else {
            sys.rhs(t, x, &mut self.k[0]);
            self.stats.rhs_evals += 1;
        }
    }

    /// Checks each active lane at `t1`; a failing lane stops.
    fn check_lanes<S: LaneSystem<N, W>>(&mut self, sys: &S, t1: f64, y: &Lanes<N, W>) {
        // Nearly always every value is finite and within its limit: one pass says so.
        let fine = y.iter().enumerate().all(|(i, row)| {
            let limit = sys.state_limit(i);
            row.iter().all(|v| v.is_finite() && v.abs() <= limit)
        });
        if fine {
            return;
        }
        for l in 0..W {
            if self.active[l] {
                if let Err(e) = check_lane(sys, t1, y, l) {
                    self.fail(l, e);
                }
            }
        }
    }

    /// Euler or RK4, with the one-lane methods' error monitors.
    fn fixed_step<S: LaneSystem<N, W>>(
        &mut self,
        sys: &mut S,
        t: &mut f64,
        x: &mut Lanes<N, W>,
        t_stop: f64,
    ) -> Result<(), SimError> {
        let Some((h, t1)) = fixed_step(*t, self.h, t_stop)? else {
            return Ok(());
        };
        self.first_stage(sys, *t, x);
        let mut y = *x;
        if self.kind == Kind::Euler {
            for (yi, ki) in y.iter_mut().zip(&self.k[0]) {
                for l in 0..W {
                    yi[l] += h * ki[l];
                }
            }
        } else {
            let [k1, k2, k3, k4, ..] = &mut self.k;
            axpy(&mut self.tmp, x, 0.5 * h, k1);
            sys.rhs(*t + 0.5 * h, &self.tmp, k2);
            axpy(&mut self.tmp, x, 0.5 * h, k2);
            sys.rhs(*t + 0.5 * h, &self.tmp, k3);
            axpy(&mut self.tmp, x, h, k3);
            sys.rhs(*t + h, &self.tmp, k4);
            self.stats.rhs_evals += 3;
            for i in 0..N {
                for l in 0..W {
                    let (a, b, c, d) = (k1[i][l], k2[i][l], k3[i][l], k4[i][l]);
                    y[i][l] += h / 6.0 * (a + 2.0 * (b + c) + d);
                }
            }
        }
        self.check_lanes(sys, t1, &y);
        // The monitor: f at the end (the next step's first stage) and the error of
        // Heun (Euler) or of the embedded third-order method (RK4).
        sys.rhs(t1, &y, &mut self.k_end);
        self.stats.rhs_evals += 1;
        let mut e = [[0.0; W]; N];
        for i in 0..N {
            for l in 0..W {
                e[i][l] = match self.kind {
                    Kind::Euler => 0.5 * h * (self.k_end[i][l] - self.k[0][i][l]),
                    _ => h / 6.0 * (self.k[3][i][l] - self.k_end[i][l]),
                };
            }
        }
        // Per lane in place (the one-lane monitor's arithmetic: the same ratios and
        // the same first state at a tie).
        for i in 0..N {
            let (rtol, atol) = (self.tol.rtol[i], self.tol.atol[i]);
            for l in 0..W {
                if !self.active[l] {
                    continue;
                }
                let err = e[i][l].abs();
                let ratio = err / (atol + rtol * x[i][l].abs().max(y[i][l].abs()));
                if self.worst[l].is_none_or(|w| ratio > w.ratio) {
                    self.worst[l] = Some(LocalError {
                        ratio,
                        error: err,
                        state: i,
                        name: sys.state_name(i),
                        t: t1,
                    });
                }
            }
        }
        self.y_end = y;
        self.t_end = t1;
        self.fresh = true;
        self.stats.steps += 1;
        *x = y;
        *t = t1;
        Ok(())
    }

    /// The largest error norm over the active lanes, and its lane; a lane whose
    /// estimate is not finite counts as infinite.
    fn worst_norm(
        &self,
        x: &Lanes<N, W>,
        y: &Lanes<N, W>,
        e: &Lanes<N, W>,
    ) -> (f64, Option<usize>) {
        let mut worst = (0.0, None);
        for l in (0..W).filter(|&l| self.active[l]) {
            let n = lane_norm(&self.tol, x, y, e, l);
            let n = if n.is_finite() { n } else { f64::INFINITY };
            if worst.1.is_none() || n > worst.0 {
                worst = (n, Some(l));
            }
        }
        worst
    }

    /// A starting step: Hairer's heuristic per active lane, the smallest.
    fn initial_step<S: LaneSystem<N, W>>(
        &mut self,
        sys: &mut S,
        t: f64,
        x: &Lanes<N, W>,
        f0: &Lanes<N, W>,
        order: f64,
    ) -> f64 {
        let mut h0 = f64::INFINITY;
        let mut per = [0.0; W];
        for l in (0..W).filter(|&l| self.active[l]) {
            let (xl, fl) = (lane(x, l), lane(f0, l));
            let mut sc = [0.0; N];
            self.tol.scale(&xl, &xl, &mut sc);
            let (d0, d1) = (crate::rms(&xl, &sc), crate::rms(&fl, &sc));
            per[l] = if d0 < 1e-5 || d1 < 1e-5 {
                1e-6
            } else {
                0.01 * d0 / d1
            };
            h0 = h0.min(per[l]);
        }
        if !h0.is_finite() {
            return 1e-6;
        }
        axpy(&mut self.tmp, x, h0, f0);
        let mut f1 = [[0.0; W]; N];
        sys.rhs(t + h0, &self.tmp, &mut f1);
        self.stats.rhs_evals += 1;
        let mut h = f64::INFINITY;
        for l in (0..W).filter(|&l| self.active[l]) {
            let (xl, fl) = (lane(x, l), lane(f0, l));
            let mut sc = [0.0; N];
            self.tol.scale(&xl, &xl, &mut sc);
            let d1 = crate::rms(&fl, &sc);
            let diff: [f64; N] = core::array::from_fn(|i| f1[i][l] - f0[i][l]);
            let d2 = crate::rms(&diff, &sc) / h0;
            let h1 = if d1.max(d2) <= 1e-15 {
                (h0 * 1e-3).max(1e-6)
            } else {
                (0.01 / d1.max(d2)).powf(1.0 / (order + 1.0))
            };
            let hl = (100.0 * h0).min(h1);
            if hl.is_finite() {
                h = h.min(hl);
            }
        }
        if h.is_finite() {
            h
        } else {
            1e-6
        }
    }

    /// After a rejected step below the minimum step: the lane that asked for it stops.
    fn too_small(&mut self, t: f64, h: f64, worst: Option<usize>) {
        if let Some(l) = worst {
            self.fail(l, SimError::StepTooSmall { t, h });
        }
    }

    /// Dormand–Prince 5(4), one step for all lanes, PI control on the worst lane.
    fn dopri5<S: LaneSystem<N, W>>(
        &mut self,
        sys: &mut S,
        t: &mut f64,
        x: &mut Lanes<N, W>,
        t_stop: f64,
    ) -> Result<(), SimError> {
        self.first_stage(sys, *t, x);
        if self.h <= 0.0 {
            let f0 = self.k[0];
            self.h = self.initial_step(sys, *t, x, &f0, 4.0);
        }
        let mut reject = false;
        loop {
            let h = clip(*t, self.h, t_stop);
            let h_min = 1e-14 * t.abs().max(1.0);
            let [k1, k2, k3, k4, k5, k6, k7] = &mut self.k;
            let y = &*x;
            let yt = &mut self.tmp;
            let stage = |yt: &mut Lanes<N, W>, f: &dyn Fn(usize, usize) -> f64| {
                for i in 0..N {
                    for l in 0..W {
                        yt[i][l] = y[i][l] + h * f(i, l);
                    }
                }
            };
            stage(yt, &|i, l| A21 * k1[i][l]);
            sys.rhs(*t + C2 * h, yt, k2);
            stage(yt, &|i, l| A31 * k1[i][l] + A32 * k2[i][l]);
            sys.rhs(*t + C3 * h, yt, k3);
            stage(yt, &|i, l| A41 * k1[i][l] + A42 * k2[i][l] + A43 * k3[i][l]);
            sys.rhs(*t + C4 * h, yt, k4);
            stage(yt, &|i, l| {
                A51 * k1[i][l] + A52 * k2[i][l] + A53 * k3[i][l] + A54 * k4[i][l]
            });
            sys.rhs(*t + C5 * h, yt, k5);
            stage(yt, &|i, l| {
                A61 * k1[i][l] + A62 * k2[i][l] + A63 * k3[i][l] + A64 * k4[i][l] + A65 * k5[i][l]
            });
            sys.rhs(*t + h, yt, k6);
            let mut y1 = [[0.0; W]; N];
            stage(&mut y1, &|i, l| {
                A71 * k1[i][l] + A73 * k3[i][l] + A74 * k4[i][l] + A75 * k5[i][l] + A76 * k6[i][l]
            });
            sys.rhs(*t + h, &y1, k7);
            self.stats.rhs_evals += 6;
            let mut e = [[0.0; W]; N];
            for i in 0..N {
                for l in 0..W {
                    e[i][l] = h
                        * (E1 * k1[i][l]
                            + E3 * k3[i][l]
                            + E4 * k4[i][l]
                            + E5 * k5[i][l]
                            + E6 * k6[i][l]
                            + E7 * k7[i][l]);
                }
            }
            let (err, worst) = self.worst_norm(x, &y1, &e);
            self.limiting = worst;
            if !err.is_finite() {
                self.stats.rejected += 1;
                self.h = h * 0.1;
                reject = true;
                if self.h < h_min {
                    self.too_small(*t, self.h, worst);
                    return Ok(());
                }
                continue;
            }
            let beta = 0.04;
            let fac11 = err.powf(0.2 - 0.75 * beta);
            let fac = (fac11 / self.facold.powf(beta) / 0.9).clamp(0.1, 5.0);
            let hnew = h / fac;
            if err <= 1.0 {
                self.facold = err.max(1e-4);
                let t1 = if h == t_stop - *t { t_stop } else { *t + h };
                self.check_lanes(sys, t1, &y1);
                self.k_end = self.k[6];
                self.y_end = y1;
                self.t_end = t1;
                self.fresh = true;
                *x = y1;
                *t = t1;
                self.h = if reject { hnew.min(h) } else { hnew };
                self.stats.steps += 1;
                return Ok(());
            }
            self.stats.rejected += 1;
            reject = true;
            self.h = h / (fac11 / 0.9).min(5.0);
            if self.h < h_min {
                self.too_small(*t, self.h, worst);
                return Ok(());
            }
        }
    }

    /// `∂f/∂x` of every lane into `self.jac`: the system's own, or forward differences
    /// (one rhs call per column perturbs that state in every lane).
    fn jacobian<S: LaneSystem<N, W>>(&mut self, sys: &mut S, t: f64, x: &Lanes<N, W>) {
        self.stats.jac_evals += 1;
        if self.source == JacobianSource::Analytic && sys.jacobian(t, x, &mut self.jac) {
            return;
        }
        let f0 = self.k[0];
        let mut xp = *x;
        let mut fp = [[0.0; W]; N];
        for j in 0..N {
            let mut d = [0.0; W];
            for l in 0..W {
                d[l] = f64::EPSILON.sqrt() * x[j][l].abs().max(1e-5);
                xp[j][l] = x[j][l] + d[l];
            }
            sys.rhs(t, &xp, &mut fp);
            self.stats.rhs_evals += 1;
            for i in 0..N {
                for l in 0..W {
                    self.jac[i][j][l] = (fp[i][l] - f0[i][l]) / d[l];
                }
            }
            xp[j] = x[j];
        }
    }

    /// ROS34PW2 (the one-lane [`crate::Rosenbrock`]'s stages), one LU per lane and
    /// step, one step for all lanes from the worst lane's embedded error.
    fn rosenbrock<S: LaneSystem<N, W>>(
        &mut self,
        sys: &mut S,
        t: &mut f64,
        x: &mut Lanes<N, W>,
        t_stop: f64,
    ) -> Result<(), SimError> {
        sys.rhs(*t, x, &mut self.k[0]);
        self.stats.rhs_evals += 1;
        let f0 = self.k[0];
        self.jacobian(sys, *t, x);
        let dt = f64::EPSILON.sqrt() * t.abs().max(1.0);
        let mut ft = [[0.0; W]; N];
        sys.rhs(*t + dt, x, &mut ft);
        self.stats.rhs_evals += 1;
        for i in 0..N {
            for l in 0..W {
                ft[i][l] = (ft[i][l] - f0[i][l]) / dt;
            }
        }
        if self.h <= 0.0 {
            self.h = self.initial_step(sys, *t, x, &f0, 3.0);
        }
        loop {
            let h = clip(*t, self.h, t_stop);
            let h_min = 1e-14 * t.abs().max(1.0);
            let shift = 1.0 / (h * R_G);
            for l in 0..W {
                if !self.active[l] {
                    continue;
                }
                self.stats.lu_decomps += 1;
                let jac = &self.jac;
                let ok = self.lu[l].factor(|i, j| {
                    let d = if i == j { shift } else { 0.0 };
                    d - jac[i][j][l]
                });
                if !ok {
                    if self.fixed {
                        self.fail(l, SimError::NewtonFailed { t: *t, h });
                    } else {
                        self.lu[l].invalidate();
                    }
                }
            }
            // An adaptive lane with a singular matrix asks for a smaller step.
            let singular = (0..W).find(|&l| self.active[l] && self.lu[l].get().is_none());
            if let Some(l) = singular {
                self.stats.rejected += 1;
                self.h = h * 0.5;
                if self.h < h_min {
                    self.fail(l, SimError::NewtonFailed { t: *t, h });
                }
                if self.active.iter().any(|&a| a) {
                    continue;
                }
                return Ok(());
            }
            let gh = R_G * h;
            let mut k = [[[0.0; W]; N]; 4];
            let mut yt = [[0.0; W]; N];
            let mut fs = [[0.0; W]; N];
            for s in 0..4 {
                let mut gk = [[0.0; W]; N];
                for i in 0..N {
                    for l in 0..W {
                        yt[i][l] = x[i][l];
                        for j in 0..s {
                            yt[i][l] += R_A[s][j] * k[j][i][l];
                            gk[i][l] += R_GM[s][j] * k[j][i][l];
                        }
                    }
                }
                if s == 0 {
                    fs = f0;
                } else {
                    sys.rhs(*t + R_C[s] * h, &yt, &mut fs);
                    self.stats.rhs_evals += 1;
                }
                let gamma_s = R_G + R_GM[s].iter().sum::<f64>();
                for l in 0..W {
                    let mut r = [0.0; N];
                    for i in 0..N {
                        let jgk: f64 = (0..N).map(|j| self.jac[i][j][l] * gk[j][l]).sum();
                        r[i] = (h * fs[i][l] + h * jgk + h * h * gamma_s * ft[i][l]) / gh;
                    }
                    if let Some(lu) = self.lu[l].get() {
                        lu.solve(&mut r);
                    }
                    for i in 0..N {
                        k[s][i][l] = r[i];
                    }
                }
            }
            let mut y1 = *x;
            let mut e = [[0.0; W]; N];
            for i in 0..N {
                for l in 0..W {
                    for s in 0..4 {
                        y1[i][l] += R_B[s] * k[s][i][l];
                        e[i][l] += (R_B[s] - R_BH[s]) * k[s][i][l];
                    }
                }
            }
            let t1 = if h == t_stop - *t { t_stop } else { *t + h };
            if self.fixed {
                self.check_lanes(sys, t1, &y1);
                self.stats.steps += 1;
                *x = y1;
                *t = t1;
                return Ok(());
            }
            let (err, worst) = self.worst_norm(x, &y1, &e);
            self.limiting = worst;
            let free = 0.9 * err.max(1e-10).powf(-1.0 / 3.0);
            let fac = if err.is_finite() {
                free.clamp(0.2, 5.0)
            } else {
                0.2
            };
            if err <= 1.0 {
                self.check_lanes(sys, t1, &y1);
                self.stats.steps += 1;
                *x = y1;
                *t = t1;
                self.h = h * fac;
                return Ok(());
            }
            self.stats.rejected += 1;
            self.h = h * fac.min(1.0);
            if self.h < h_min {
                self.too_small(*t, self.h, worst);
                return Ok(());
            }
        }
    }
}

#[cfg(all(test, feature = "std"))]
mod tests {
    use super::*;
    use crate::{Dopri5, Euler, Integrator, Rk4, System};

    /// Van der Pol with its own `mu` per lane, as one system and as lanes.
    struct Vdp {
        mu: f64,
    }

    impl System<2> for Vdp {
        fn rhs(&mut self, _t: f64, x: &[f64; 2], dx: &mut [f64; 2]) {
            dx[0] = x[1];
            dx[1] = self.mu * (1.0 - x[0] * x[0]) * x[1] - x[0];
        }

        fn state_name(&self, i: usize) -> Option<&'static str> {
            ["x", "v"].get(i).copied()
        }
    }

    struct VdpLanes<const W: usize> {
        mu: [f64; W],
        /// A lane whose rhs turns to NaN after this time.
        poison: Option<(usize, f64)>,
    }

    impl<const W: usize> LaneSystem<2, W> for VdpLanes<W> {
        fn rhs(&mut self, t: f64, x: &Lanes<2, W>, dx: &mut Lanes<2, W>) {
            for l in 0..W {
                let mut d = [0.0; 2];
                Vdp { mu: self.mu[l] }.rhs(t, &lane(x, l), &mut d);
                if self.poison.is_some_and(|(p, after)| p == l && t > after) {
                    d[1] = f64::NAN;
                }
                dx[0][l] = d[0];
                dx[1][l] = d[1];
            }
        }

        fn jacobian(&mut self, _t: f64, x: &Lanes<2, W>, jac: &mut [Lanes<2, W>; 2]) -> bool {
            for l in 0..W {
                let (a, b, mu) = (x[0][l], x[1][l], self.mu[l]);
                jac[0][0][l] = 0.0;
                jac[0][1][l] = 1.0;
                jac[1][0][l] = -2.0 * mu * a * b - 1.0;
                jac[1][1][l] = mu * (1.0 - a * a);
            }
            true
        }

        fn state_name(&self, i: usize) -> Option<&'static str> {
            ["x", "v"].get(i).copied()
        }
    }

    const MU: [f64; 4] = [0.5, 1.0, 2.0, 3.0];

    fn spec(method: Method, dt: Option<f64>, tol: f64) -> MethodSpec {
        MethodSpec {
            method,
            dt,
            rtol: tol,
            atol: tol,
            jacobian: JacobianSource::Analytic,
        }
    }

    fn x0() -> Lanes<2, 4> {
        [[2.0, 1.0, 0.5, -1.0], [0.0, 0.3, -0.2, 1.0]]
    }

    /// Runs the ensemble to `t_end` in control periods of `period` (an input change at
    /// each, as the scenario loop has).
    fn run_lanes(
        e: &mut Ensemble<2, 4>,
        sys: &mut VdpLanes<4>,
        t_end: f64,
        period: f64,
    ) -> Lanes<2, 4> {
        let (mut t, mut x) = (0.0, x0());
        let mut k = 0;
        while t < t_end {
            k += 1;
            let t_next = (k as f64 * period).min(t_end);
            e.input_changed();
            while t < t_next {
                e.step(sys, &mut t, &mut x, t_next).unwrap();
            }
        }
        x
    }

    fn run_one<I: Integrator<2>>(mut integ: I, l: usize, t_end: f64, period: f64) -> ([f64; 2], I) {
        let (mut t, mut x) = (0.0, lane(&x0(), l));
        let mut sys = Vdp { mu: MU[l] };
        let mut k = 0;
        while t < t_end {
            k += 1;
            let t_next = (k as f64 * period).min(t_end);
            integ.input_changed();
            while t < t_next {
                integ.step(&mut sys, &mut t, &mut x, t_next).unwrap();
            }
        }
        (x, integ)
    }

    #[test]
    fn fixed_step_lanes_are_the_one_lane_runs_bit_for_bit() {
        for method in [Method::Euler, Method::Rk4] {
            let s = spec(method, Some(1e-3), 1e-6);
            let mut e = Ensemble::<2, 4>::new(&s).unwrap();
            let mut sys = VdpLanes {
                mu: MU,
                poison: None,
            };
            let x = run_lanes(&mut e, &mut sys, 3.0, 0.01);
            for l in 0..4 {
                let tol = Tolerances::uniform(1e-6, 1e-6);
                let (one, worst, stats) = match method {
                    Method::Euler => {
                        let (x, i) = run_one(Euler::new(1e-3).monitored(tol), l, 3.0, 0.01);
                        (x, i.worst_local_error(), i.stats())
                    }
                    _ => {
                        let (x, i) = run_one(Rk4::with_step(1e-3).monitored(tol), l, 3.0, 0.01);
                        (x, i.worst_local_error(), i.stats())
                    }
                };
                assert_eq!(e.stats(), stats, "{method}: the same evaluations");
                let got = lane(&x, l);
                assert_eq!(
                    got.map(f64::to_bits),
                    one.map(f64::to_bits),
                    "{method} lane {l}"
                );
                assert_eq!(e.worst_local_error(l), worst, "{method} lane {l}: monitor");
            }
        }
    }

    #[test]
    fn adaptive_lanes_meet_their_tolerance() {
        let t_end = 5.0;
        for method in [Method::Dopri5, Method::Rosenbrock] {
            let mut e = Ensemble::<2, 4>::new(&spec(method, None, 1e-8)).unwrap();
            let mut sys = VdpLanes {
                mu: MU,
                poison: None,
            };
            let x = run_lanes(&mut e, &mut sys, t_end, 0.5);
            assert!(
                e.stats().rejected < e.stats().steps,
                "{method}: {:?}",
                e.stats()
            );
            for l in 0..4 {
                let reference = Dopri5::new(Tolerances::uniform(1e-13, 1e-13));
                let (want, _) = run_one(reference, l, t_end, 0.5);
                let got = lane(&x, l);
                for i in 0..2 {
                    let err = (got[i] - want[i]).abs();
                    assert!(
                        err < 2e-5,
                        "{method} lane {l} state {i}: {got:?} vs {want:?}"
                    );
                }
                assert!(e.failure(l).is_none());
            }
        }
    }

    #[test]
    fn a_failing_lane_stops_alone_and_is_named() {
        for method in [Method::Rk4, Method::Dopri5, Method::Rosenbrock] {
            let dt = (method == Method::Rk4).then_some(1e-3);
            let mut e = Ensemble::<2, 4>::new(&spec(method, dt, 1e-8)).unwrap();
            let mut sys = VdpLanes {
                mu: MU,
                poison: Some((2, 1.0)),
            };
            let x = run_lanes(&mut e, &mut sys, 3.0, 0.5);
            let f = e
                .failure(2)
                .unwrap_or_else(|| panic!("{method}: lane 2 goes on"));
            match f {
                SimError::NonFinite { name, t, .. } => {
                    // The NaN reaches both states within the step; the first is named.
                    assert!(name.is_some(), "{method}");
                    assert!(*t > 1.0 && *t < 1.1, "{method}: {t}");
                }
                SimError::StepTooSmall { t, .. } => assert!(*t > 0.9 && *t < 1.1, "{method}: {t}"),
                other => panic!("{method}: {other}"),
            }
            assert!(!e.is_active(2));
            assert!(
                lane(&x, 2).iter().all(|v| v.is_finite()),
                "{method}: frozen lane"
            );
            let mut clean = Ensemble::<2, 4>::new(&spec(method, dt, 1e-8)).unwrap();
            let mut ok = VdpLanes {
                mu: MU,
                poison: None,
            };
            let want = run_lanes(&mut clean, &mut ok, 3.0, 0.5);
            for l in [0, 1, 3] {
                assert!(e.failure(l).is_none(), "{method} lane {l}");
                let (a, b) = (lane(&x, l), lane(&want, l));
                if method == Method::Rk4 {
                    assert_eq!(a, b, "{method} lane {l}");
                } else {
                    assert!(
                        (a[0] - b[0]).abs() < 1e-5,
                        "{method} lane {l}: {a:?} vs {b:?}"
                    );
                }
            }
        }
    }

    #[test]
    fn methods_without_an_ensemble_form_are_refused() {
        let e = Ensemble::<2, 4>::new(&spec(Method::Radau5, None, 1e-6));
        assert!(matches!(e, Err(SpecError::NoEnsemble(Method::Radau5))));
        let e = Ensemble::<2, 4>::new(&spec(Method::Rk4, None, 1e-6));
        assert!(matches!(e, Err(SpecError::NeedsStep(Method::Rk4))));
        let e = Ensemble::<2, 4>::new(&spec(Method::Dopri5, Some(0.1), 1e-6));
        assert!(matches!(e, Err(SpecError::AdaptiveOnly(Method::Dopri5))));
    }
}
