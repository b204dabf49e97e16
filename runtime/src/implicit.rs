//! Implicit methods on the system's Jacobian: backward Euler (fixed step, simplified
//! Newton, optional fixed iteration count), SDIRK2 (L-stable, adaptive) and the
//! Rosenbrock method ROS34PW2 (one LU per step, no Newton loop; fixed or adaptive).

#[cfg(not(feature = "std"))]
#[allow(unused_imports)]
use crate::float::Float as _;
use crate::linalg::{jacobian, lu_real, solve, JacobianSource, Mat};
use crate::{check_finite, rms, Integrator, SimError, Stats, System, Tolerances};

type Lu<const N: usize> = crate::linalg::Lu<f64, N>;

/// Jacobian and factorisation kept across steps (simplified Newton).
#[derive(Clone, Debug)]
struct NewtonState<const N: usize> {
    source: JacobianSource,
    jac: Mat<f64, N>,
    jac_ok: bool,
    lu: Lu<N>,
    lu_shift: f64,
}

impl<const N: usize> NewtonState<N> {
    fn new(source: JacobianSource) -> Self {
        NewtonState {
            source,
            jac: Mat::filled(0.0),
            jac_ok: false,
            lu: Lu::empty(),
            lu_shift: f64::NAN,
        }
    }

    /// Makes `lu` the factorisation of `shift I - J`, refreshing `J` at `(t, x)` if stale.
    fn prepare<S: System<N>>(
        &mut self,
        sys: &mut S,
        t: f64,
        x: &[f64; N],
        shift: f64,
        stats: &mut Stats,
    ) -> bool {
        if !self.jac_ok {
            let mut f0 = [0.0; N];
            sys.rhs(t, x, &mut f0);
            stats.rhs_evals += 1;
            jacobian(sys, self.source, t, x, &f0, &mut self.jac, stats);
            self.jac_ok = true;
            self.lu.invalidate();
        }
        if self.lu.get().is_none() || self.lu_shift != shift {
            lu_real(&self.jac, shift, stats, &mut self.lu);
            self.lu_shift = shift;
        }
        self.lu.get().is_some()
    }

    /// Solves `y - gh f(t, y) = base` by simplified Newton from the guess in `y`;
    /// `Some(iterations)` on convergence. `fixed` runs exactly that many iterations.
    #[allow(clippy::too_many_arguments)]
    fn solve_stage<S: System<N>>(
        &mut self,
        sys: &mut S,
        t: f64,
        base: &[f64; N],
        gh: f64,
        y: &mut [f64; N],
        scale: &[f64; N],
        fixed: Option<u32>,
        stats: &mut Stats,
    ) -> Option<u32> {
        let lu = self.lu.get()?;
        let mut f = [0.0; N];
        let mut d = [0.0; N];
        let mut prev = f64::INFINITY;
        let max_iter = fixed.unwrap_or(8);
        let tol = 0.03;
        for k in 1..=max_iter {
            sys.rhs(t, y, &mut f);
            stats.rhs_evals += 1;
            stats.newton_iters += 1;
            // G(y) = (y - base)/gh - f(y); G' = I/gh - J; y -= G'^{-1} G.
            for i in 0..N {
                d[i] = f[i] - (y[i] - base[i]) / gh;
            }
            solve(lu, &mut d);
            for i in 0..N {
                y[i] += d[i];
            }
            let norm = rms(&d, scale);
            if !norm.is_finite() {
                return None;
            }
            if fixed.is_some() {
                continue;
            }
            let theta = norm / prev;
            if k > 1 && theta >= 0.99 {
                return None;
            }
            let conv = if k == 1 {
                norm
            } else {
                norm * theta / (1.0 - theta)
            };
            if conv <= tol || norm <= 1e-12 {
                return Some(k);
            }
            prev = norm;
        }
        fixed.map(|_| max_iter)
    }
}

/// Backward Euler with a fixed step: simplified Newton, the factorisation reused across
/// steps while convergence is good; `fixed_iterations` gives a fixed cost per step for
/// hard real time. A step whose Newton iteration fails is retried with a fresh Jacobian,
/// then covered by halved sub-steps.
#[derive(Clone, Debug)]
pub struct BackwardEuler<const N: usize> {
    h: f64,
    /// Newton iterations per step when set (no convergence test).
    pub fixed_iterations: Option<u32>,
    /// Tolerances of the Newton convergence test.
    pub tol: Tolerances<N>,
    newton: NewtonState<N>,
    stats: Stats,
}

impl<const N: usize> BackwardEuler<N> {
    /// Backward Euler with step `h`.
    pub fn new(h: f64, source: JacobianSource) -> Self {
        BackwardEuler {
            h,
            fixed_iterations: None,
            tol: Tolerances::uniform(1e-6, 1e-9),
            newton: NewtonState::new(source),
            stats: Stats::default(),
        }
    }

    fn try_step<S: System<N>>(&mut self, sys: &mut S, t: f64, x: &mut [f64; N], h: f64) -> bool {
        if !self.newton.prepare(sys, t, x, 1.0 / h, &mut self.stats) {
            return false;
        }
        let mut y = *x;
        let mut sc = [0.0; N];
        self.tol.scale(x, x, &mut sc);
        match self.newton.solve_stage(
            sys,
            t + h,
            x,
            h,
            &mut y,
            &sc,
            self.fixed_iterations,
            &mut self.stats,
        ) {
            Some(k) => {
                if k > 3 {
                    self.newton.jac_ok = false;
                }
                *x = y;
                true
            }
            None => false,
        }
    }

    fn step_rec<S: System<N>>(
        &mut self,
        sys: &mut S,
        t: f64,
        x: &mut [f64; N],
        h: f64,
        depth: u32,
    ) -> Result<(), SimError> {
        let mut y = *x;
        if self.try_step(sys, t, &mut y, h) {
            *x = y;
            return Ok(());
        }
        self.stats.rejected += 1;
        if self.newton.jac_ok {
            self.newton.jac_ok = false;
            let mut y = *x;
            if self.try_step(sys, t, &mut y, h) {
                *x = y;
                return Ok(());
            }
        }
        if depth >= 12 {
            return Err(SimError::NewtonFailed { t, h });
        }
        self.step_rec(sys, t, x, 0.5 * h, depth + 1)?;
        self.step_rec(sys, t + 0.5 * h, x, 0.5 * h, depth + 1)
    }
}

impl<const N: usize> Integrator<N> for BackwardEuler<N> {
    fn name(&self) -> &'static str {
        "backward-euler"
    }

    fn step<S: System<N>>(
        &mut self,
        sys: &mut S,
        t: &mut f64,
        x: &mut [f64; N],
        t_stop: f64,
    ) -> Result<(), SimError> {
        // No time to cover (a repeated stop time, or one behind): a step of length
        // zero would divide by it.
        if t_stop.is_nan() || t_stop <= *t {
            return Ok(());
        }
        self.tol.validate()?;
        if !(self.h.is_finite() && self.h > 0.0) {
            return Err(SimError::BadStep { h: self.h });
        }
        let land = *t + self.h * (1.0 + 1e-6) >= t_stop;
        let h = if land { t_stop - *t } else { self.h };
        let mut y = *x;
        self.step_rec(sys, *t, &mut y, h, 0)?;
        let t1 = if land { t_stop } else { *t + h };
        check_finite(sys, t1, &y)?;
        *x = y;
        *t = t1;
        self.stats.steps += 1;
        Ok(())
    }

    fn reset(&mut self) {
        self.newton.jac_ok = false;
    }

    fn input_changed(&mut self) {}

    fn stats(&self) -> Stats {
        self.stats
    }
}

/// Shared step-size state of the adaptive implicit methods.
#[derive(Clone, Debug)]
struct Adapt {
    h: f64,
    /// The step chosen before the last one was cut to land on `t_stop`.
    natural: f64,
    /// Smallest step, relative to `max(1, |t|)`: an absolute one cannot move a large `t`.
    h_min: f64,
    h_max: f64,
    fixed: bool,
}

impl Adapt {
    fn adaptive() -> Self {
        Adapt {
            h: 0.0,
            natural: 0.0,
            h_min: 1e-14,
            h_max: f64::INFINITY,
            fixed: false,
        }
    }

    fn fixed(h: f64) -> Self {
        Adapt {
            h,
            fixed: true,
            ..Self::adaptive()
        }
    }

    /// Picks the first step of an adaptive run; a fixed step must be positive.
    fn ensure_h<const N: usize, S: System<N>>(
        &mut self,
        sys: &mut S,
        tol: &Tolerances<N>,
        t: f64,
        x: &[f64; N],
        stats: &mut Stats,
    ) -> Result<(), SimError> {
        if self.h <= 0.0 {
            if self.fixed {
                return Err(SimError::BadStep { h: self.h });
            }
            self.h = initial_h(sys, tol, t, x, stats);
        }
        Ok(())
    }

    /// Takes the accepted step to `y1` and sets the next step size `h * fac`; `free` is the
    /// factor the error asks for before clamping. A step cut short to land on `t_stop`
    /// says little about the stride: the step chosen before the cut is kept when the
    /// error allows it.
    #[allow(clippy::too_many_arguments)]
    fn accept<const N: usize, S: System<N>>(
        &mut self,
        sys: &S,
        t: &mut f64,
        x: &mut [f64; N],
        y1: &[f64; N],
        h: f64,
        land: bool,
        t_stop: f64,
        (fac, free): (f64, f64),
        stats: &mut Stats,
    ) -> Result<(), SimError> {
        check_finite(sys, *t + h, y1)?;
        *x = *y1;
        *t = if land { t_stop } else { *t + h };
        if !self.fixed {
            self.h = h * fac;
            if land && h < self.natural && h * free >= self.natural {
                self.h = self.h.max(self.natural);
            }
        }
        stats.steps += 1;
        Ok(())
    }

    fn next(&mut self, t: f64, t_stop: f64) -> (f64, bool) {
        let h = self.h.min(self.h_max);
        self.natural = h;
        if t + h * (1.0 + 1e-6) >= t_stop {
            (t_stop - t, true)
        } else {
            (h, false)
        }
    }
}

fn initial_h<const N: usize, S: System<N>>(
    sys: &mut S,
    tol: &Tolerances<N>,
    t: f64,
    x: &[f64; N],
    stats: &mut Stats,
) -> f64 {
    let mut f0 = [0.0; N];
    sys.rhs(t, x, &mut f0);
    stats.rhs_evals += 1;
    let mut sc = [0.0; N];
    tol.scale(x, x, &mut sc);
    let d0 = rms(x, &sc);
    let d1 = rms(&f0, &sc);
    let h = if d0 < 1e-5 || d1 < 1e-5 {
        1e-6
    } else {
        0.01 * d0 / d1
    };
    h.max(1e-10)
}

/// The L-stable, stiffly accurate two-stage SDIRK of order 2 (Alexander, γ = 1 − 1/√2),
/// adaptive through the embedded first-order solution; the error estimate is filtered
/// by `(I − hγJ)⁻¹` so it stays meaningful on stiff components.
#[derive(Clone, Debug)]
pub struct Sdirk2<const N: usize> {
    tol: Tolerances<N>,
    adapt: Adapt,
    newton: NewtonState<N>,
    stats: Stats,
}

const SDIRK_G: f64 = 1.0 - core::f64::consts::FRAC_1_SQRT_2;

impl<const N: usize> Sdirk2<N> {
    /// Adaptive SDIRK2 with tolerances `tol`.
    pub fn new(tol: Tolerances<N>, source: JacobianSource) -> Self {
        Sdirk2 {
            tol,
            adapt: Adapt::adaptive(),
            newton: NewtonState::new(source),
            stats: Stats::default(),
        }
    }

    /// SDIRK2 with a fixed step `h` (no error control).
    pub fn fixed(h: f64, source: JacobianSource) -> Self {
        let mut s = Self::new(Tolerances::uniform(1e-6, 1e-9), source);
        s.adapt = Adapt::fixed(h);
        s
    }
}

impl<const N: usize> Integrator<N> for Sdirk2<N> {
    fn name(&self) -> &'static str {
        "sdirk2"
    }

    fn step<S: System<N>>(
        &mut self,
        sys: &mut S,
        t: &mut f64,
        x: &mut [f64; N],
        t_stop: f64,
    ) -> Result<(), SimError> {
        // No time to cover (a repeated stop time, or one behind): a step of length
        // zero would divide by it.
        if t_stop.is_nan() || t_stop <= *t {
            return Ok(());
        }
        self.tol.validate()?;
        self.adapt
            .ensure_h(sys, &self.tol, *t, x, &mut self.stats)?;
        let g = SDIRK_G;
        let mut retried = false;
        loop {
            let (h, land) = self.adapt.next(*t, t_stop);
            if h < self.adapt.h_min * t.abs().max(1.0) && !land {
                return Err(SimError::StepTooSmall { t: *t, h });
            }
            let gh = g * h;
            let mut sc = [0.0; N];
            self.tol.scale(x, x, &mut sc);
            let ok = self.newton.prepare(sys, *t, x, 1.0 / gh, &mut self.stats);
            let mut y1 = *x;
            let k1 = ok
                .then(|| {
                    self.newton.solve_stage(
                        sys,
                        *t + gh,
                        x,
                        gh,
                        &mut y1,
                        &sc,
                        None,
                        &mut self.stats,
                    )
                })
                .flatten();
            let mut result = None;
            if let Some(it1) = k1 {
                let mut k1v = [0.0; N];
                let mut base = [0.0; N];
                for i in 0..N {
                    k1v[i] = (y1[i] - x[i]) / gh;
                    base[i] = x[i] + h * (1.0 - g) * k1v[i];
                }
                let mut y2 = [0.0; N];
                for i in 0..N {
                    y2[i] = base[i] + gh * k1v[i];
                }
                if let Some(it2) = self.newton.solve_stage(
                    sys,
                    *t + h,
                    &base,
                    gh,
                    &mut y2,
                    &sc,
                    None,
                    &mut self.stats,
                ) {
                    result = Some((y2, k1v, base, it1.max(it2)));
                }
            }
            let Some((y2, k1v, base, iters)) = result else {
                // Newton failed: once with a fresh Jacobian, then a smaller step. (A
                // flag, not `jac_ok`: `prepare` sets that again, which looped forever.)
                self.stats.rejected += 1;
                if !retried {
                    retried = true;
                    self.newton.jac_ok = false;
                    continue;
                }
                if self.adapt.fixed {
                    return Err(SimError::NewtonFailed { t: *t, h });
                }
                self.adapt.h = h * 0.25;
                continue;
            };
            if iters > 3 {
                self.newton.jac_ok = false;
            }
            if self.adapt.fixed {
                return self.adapt.accept(
                    sys,
                    t,
                    x,
                    &y2,
                    h,
                    land,
                    t_stop,
                    (1.0, 1.0),
                    &mut self.stats,
                );
            }
            // y - ŷ = hγ (k2 - k1), filtered by (I - hγJ)^{-1} = M^{-1} / (hγ).
            let mut e = [0.0; N];
            for i in 0..N {
                let k2 = (y2[i] - base[i]) / gh;
                e[i] = h * g * (k2 - k1v[i]) / gh;
            }
            if let Some(lu) = self.newton.lu.get() {
                solve(lu, &mut e);
            }
            let mut sc2 = [0.0; N];
            self.tol.scale(x, &y2, &mut sc2);
            // The estimate is that of the first-order solution while the second-order one
            // is kept; over long stiff runs the global error still builds up, so the
            // local error is held at a fifth of the tolerance (checked against the
            // IVP test set in tests/integrators.rs).
            let err = 5.0 * rms(&e, &sc2);
            let free = 0.9 * err.max(1e-10).powf(-0.5);
            let fac = if err.is_finite() {
                free.clamp(0.2, 5.0)
            } else {
                0.2
            };
            if err <= 1.0 {
                return self.adapt.accept(
                    sys,
                    t,
                    x,
                    &y2,
                    h,
                    land,
                    t_stop,
                    (fac, free),
                    &mut self.stats,
                );
            }
            self.stats.rejected += 1;
            self.adapt.h = h * fac.min(1.0);
        }
    }

    fn reset(&mut self) {
        self.newton.jac_ok = false;
    }

    fn input_changed(&mut self) {}

    fn stats(&self) -> Stats {
        self.stats
    }
}

// ROS34PW2 (Rang & Angermann 2005): 4 stages, order 3, embedded order 2, L-stable
// (and a W-method: order 3 survives an inexact Jacobian). Classical form:
// (I - γhJ) k_i = h f(t + c_i h, y + Σ a_ij k_j) + hJ Σ g_ij k_j + h² γ_i f_t.
pub(crate) const R_G: f64 = 4.358_665_215_084_59e-1;
pub(crate) const R_A: [[f64; 4]; 4] = [
    [0.0; 4],
    [8.717_330_430_169_18e-1, 0.0, 0.0, 0.0],
    [
        8.445_706_001_536_942e-1,
        -1.129_906_423_648_418_5e-1,
        0.0,
        0.0,
    ],
    [0.0, 0.0, 1.0, 0.0],
];
pub(crate) const R_GM: [[f64; 4]; 4] = [
    [0.0; 4],
    [-8.717_330_430_169_18e-1, 0.0, 0.0, 0.0],
    [
        -9.033_805_701_304_408e-1,
        5.418_067_238_809_533e-2,
        0.0,
        0.0,
    ],
    [
        2.421_238_070_609_534_6e-1,
        -1.223_250_583_904_514_7,
        5.452_602_553_351_021e-1,
        0.0,
    ],
];
pub(crate) const R_C: [f64; 4] = [0.0, 8.717_330_430_169_18e-1, 7.315_799_577_888_524e-1, 1.0];
pub(crate) const R_B: [f64; 4] = [
    2.421_238_070_609_534_6e-1,
    -1.223_250_583_904_514_7,
    1.545_260_255_335_102,
    4.358_665_215_084_59e-1,
];
pub(crate) const R_BH: [f64; 4] = [
    3.781_090_314_581_937e-1,
    -9.604_229_221_242_318e-2,
    0.5,
    2.179_332_607_542_295e-1,
];

/// The Rosenbrock method ROS34PW2: one Jacobian and one LU per step and no Newton loop,
/// so the cost of a step is fixed (for real time: [`Rosenbrock::fixed`]); adaptive
/// through its embedded second-order solution.
#[derive(Clone, Debug)]
pub struct Rosenbrock<const N: usize> {
    tol: Tolerances<N>,
    adapt: Adapt,
    source: JacobianSource,
    jac: Mat<f64, N>,
    lu: Lu<N>,
    stats: Stats,
}

impl<const N: usize> Rosenbrock<N> {
    /// Adaptive ROS34PW2 with tolerances `tol`.
    pub fn new(tol: Tolerances<N>, source: JacobianSource) -> Self {
        Rosenbrock {
            tol,
            adapt: Adapt::adaptive(),
            source,
            jac: Mat::filled(0.0),
            lu: Lu::empty(),
            stats: Stats::default(),
        }
    }

    /// ROS34PW2 with a fixed step `h`.
    pub fn fixed(h: f64, source: JacobianSource) -> Self {
        let mut s = Self::new(Tolerances::uniform(1e-6, 1e-9), source);
        s.adapt = Adapt::fixed(h);
        s
    }
}

impl<const N: usize> Integrator<N> for Rosenbrock<N> {
    fn name(&self) -> &'static str {
        "rosenbrock"
    }

    fn step<S: System<N>>(
        &mut self,
        sys: &mut S,
        t: &mut f64,
        x: &mut [f64; N],
        t_stop: f64,
    ) -> Result<(), SimError> {
        // No time to cover (a repeated stop time, or one behind): a step of length
        // zero would divide by it.
        if t_stop.is_nan() || t_stop <= *t {
            return Ok(());
        }
        self.tol.validate()?;
        self.adapt
            .ensure_h(sys, &self.tol, *t, x, &mut self.stats)?;
        let mut f0 = [0.0; N];
        sys.rhs(*t, x, &mut f0);
        self.stats.rhs_evals += 1;
        jacobian(sys, self.source, *t, x, &f0, &mut self.jac, &mut self.stats);
        // ∂f/∂t by a forward difference (the models are non-autonomous through inputs).
        let dt = f64::EPSILON.sqrt() * t.abs().max(1.0);
        let mut ft = [0.0; N];
        sys.rhs(*t + dt, x, &mut ft);
        self.stats.rhs_evals += 1;
        for i in 0..N {
            ft[i] = (ft[i] - f0[i]) / dt;
        }
        loop {
            let (h, land) = self.adapt.next(*t, t_stop);
            if h < self.adapt.h_min * t.abs().max(1.0) && !land {
                return Err(SimError::StepTooSmall { t: *t, h });
            }
            let Some(lu) = lu_real(&self.jac, 1.0 / (h * R_G), &mut self.stats, &mut self.lu)
                .then_some(&self.lu)
            else {
                self.stats.rejected += 1;
                if self.adapt.fixed {
                    // The Jacobian is this step's own: a smaller step is the only cure,
                    // and a fixed step is the caller's to choose, not ours to halve for good.
                    return Err(SimError::NewtonFailed { t: *t, h });
                }
                self.adapt.h = h * 0.5;
                continue;
            };
            let gh = R_G * h;
            let mut k = [[0.0; N]; 4];
            let mut yt = [0.0; N];
            let mut fs = [0.0; N];
            for s in 0..4 {
                let mut gk = [0.0; N];
                for i in 0..N {
                    yt[i] = x[i];
                    for j in 0..s {
                        yt[i] += R_A[s][j] * k[j][i];
                        gk[i] += R_GM[s][j] * k[j][i];
                    }
                }
                if s == 0 {
                    fs = f0;
                } else {
                    sys.rhs(*t + R_C[s] * h, &yt, &mut fs);
                    self.stats.rhs_evals += 1;
                }
                let gamma_s = R_G + R_GM[s].iter().sum::<f64>();
                let mut r = [0.0; N];
                for i in 0..N {
                    let jgk: f64 = (0..N).map(|j| self.jac[i][j] * gk[j]).sum();
                    r[i] = (h * fs[i] + h * jgk + h * h * gamma_s * ft[i]) / gh;
                }
                solve(lu, &mut r);
                k[s] = r;
            }
            let mut y1 = [0.0; N];
            let mut e = [0.0; N];
            for i in 0..N {
                y1[i] = x[i];
                for s in 0..4 {
                    y1[i] += R_B[s] * k[s][i];
                    e[i] += (R_B[s] - R_BH[s]) * k[s][i];
                }
            }
            if self.adapt.fixed {
                return self.adapt.accept(
                    sys,
                    t,
                    x,
                    &y1,
                    h,
                    land,
                    t_stop,
                    (1.0, 1.0),
                    &mut self.stats,
                );
            }
            let mut sc = [0.0; N];
            self.tol.scale(x, &y1, &mut sc);
            let err = rms(&e, &sc);
            let free = 0.9 * err.max(1e-10).powf(-1.0 / 3.0);
            let fac = if err.is_finite() {
                free.clamp(0.2, 5.0)
            } else {
                0.2
            };
            if err <= 1.0 {
                return self.adapt.accept(
                    sys,
                    t,
                    x,
                    &y1,
                    h,
                    land,
                    t_stop,
                    (fac, free),
                    &mut self.stats,
                );
            }
            self.stats.rejected += 1;
            self.adapt.h = h * fac.min(1.0);
        }
    }

    fn reset(&mut self) {}

    fn input_changed(&mut self) {}

    fn stats(&self) -> Stats {
        self.stats
    }
}
