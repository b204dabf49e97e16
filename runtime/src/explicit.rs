//! Explicit methods: Euler and RK4 (fixed step), Dormand–Prince 5(4) (adaptive, with
//! dense output).

#[cfg(not(feature = "std"))]
#[allow(unused_imports)]
use crate::float::Float as _;
use crate::{check_finite, rms, Integrator, LocalError, SimError, Stats, System, Tolerances};

/// `out = x + a k`.
fn axpy<const N: usize>(out: &mut [f64; N], x: &[f64; N], a: f64, k: &[f64; N]) {
    for ((o, xi), ki) in out.iter_mut().zip(x).zip(k) {
        *o = xi + a * ki;
    }
}

/// The step `(h, t1)` of a fixed-step method from `t` towards `t_stop` with step `h0`:
/// `None` when there is no time to cover (a repeated stop time, one behind, NaN: a step
/// of length zero would divide by it), an error for a step that is not positive.
pub(crate) fn fixed_step(t: f64, h0: f64, t_stop: f64) -> Result<Option<(f64, f64)>, SimError> {
    if t_stop.is_nan() || t_stop <= t {
        return Ok(None);
    }
    if !(h0.is_finite() && h0 > 0.0) {
        return Err(SimError::BadStep { h: h0 });
    }
    let h = clip(t, h0, t_stop);
    Ok(Some((h, if h == t_stop - t { t_stop } else { t + h })))
}

/// Step towards `t_stop` with at most `h`, landing exactly on `t_stop`.
pub(crate) fn clip(t: f64, h: f64, t_stop: f64) -> f64 {
    if t + h * (1.0 + 1e-6) >= t_stop {
        t_stop - t
    } else {
        h
    }
}

/// The embedded error estimate shared by the fixed-step methods: the derivative at the
/// end of the last step (first same as last: it is the next step's first stage, so the
/// estimate costs one evaluation per reset, not per step), and the worst error so far.
#[derive(Clone, Debug)]
struct Monitor<const N: usize> {
    tol: Tolerances<N>,
    /// `f(t_end, y_end)`, valid while `fresh`.
    k_end: [f64; N],
    y_end: [f64; N],
    t_end: f64,
    fresh: bool,
    worst: Option<LocalError>,
}

impl<const N: usize> Monitor<N> {
    fn new() -> Self {
        let (rtol, atol) = crate::Method::Rk4.default_tolerances();
        Monitor {
            tol: Tolerances::uniform(rtol, atol),
            k_end: [0.0; N],
            y_end: [0.0; N],
            t_end: f64::NAN,
            fresh: false,
            worst: None,
        }
    }

    /// Writes `f(t, x)` into `k1`: the stored end derivative when `(t, x)` is where the
    /// last step ended (the system is a function of t and x between resets).
    fn first_stage<S: System<N>>(
        &self,
        sys: &mut S,
        t: f64,
        x: &[f64; N],
        k1: &mut [f64; N],
        stats: &mut Stats,
    ) {
        if self.fresh && t == self.t_end && *x == self.y_end {
            *k1 = self.k_end;
        } else {
            sys.rhs(t, x, k1);
            stats.rhs_evals += 1;
        }
    }

    /// After a step `x -> y` ending at `t1`: evaluates `f(t1, y)`, and records the
    /// error estimate `err(k_end)` (per state) relative to the tolerance.
    fn record<S: System<N>>(
        &mut self,
        sys: &mut S,
        t1: f64,
        x: &[f64; N],
        y: &[f64; N],
        stats: &mut Stats,
        err: impl Fn(usize, &[f64; N]) -> f64,
    ) {
        sys.rhs(t1, y, &mut self.k_end);
        stats.rhs_evals += 1;
        let mut scale = [0.0; N];
        self.tol.scale(x, y, &mut scale);
        for i in 0..N {
            let e = err(i, &self.k_end).abs();
            let ratio = e / scale[i];
            if self.worst.is_none_or(|w| ratio > w.ratio) {
                self.worst = Some(LocalError {
                    ratio,
                    error: e,
                    state: i,
                    name: sys.state_name(i),
                    t: t1,
                });
            }
        }
        self.y_end = *y;
        self.t_end = t1;
        self.fresh = true;
    }
}

/// Explicit Euler with a fixed step. As an [`Integrator`] it estimates each step's local
/// error by the difference to Heun's method, `h/2 (f(t+h, y) - f(t, x))`.
#[derive(Clone, Debug)]
pub struct Euler<const N: usize> {
    h: f64,
    k: [f64; N],
    monitor: Monitor<N>,
    stats: Stats,
}

impl<const N: usize> Euler<N> {
    /// Euler with step `h`; the error monitor's tolerance is [`crate::Method::default_tolerances`].
    pub fn new(h: f64) -> Self {
        Euler {
            h,
            k: [0.0; N],
            monitor: Monitor::new(),
            stats: Stats::default(),
        }
    }

    /// The tolerance the error monitor compares its estimates with.
    pub fn monitored(mut self, tol: Tolerances<N>) -> Self {
        self.monitor.tol = tol;
        self
    }
}

impl<const N: usize> Euler<N> {
    /// Advances `x` from `t` to `t + h` (no checks: the raw map, for real-time loops).
    pub fn advance<S: System<N>>(&mut self, sys: &mut S, t: f64, x: &mut [f64; N], h: f64) {
        sys.rhs(t, x, &mut self.k);
        self.stats.rhs_evals += 1;
        self.update(x, h);
    }

    fn update(&self, x: &mut [f64; N], h: f64) {
        for (xi, ki) in x.iter_mut().zip(&self.k) {
            *xi += h * ki;
        }
    }

    /// One monitored step of size `h` from `(t, x)` into `y`.
    fn monitored_step<S: System<N>>(
        &mut self,
        sys: &mut S,
        t: f64,
        x: &[f64; N],
        y: &mut [f64; N],
        h: f64,
        t1: f64,
    ) -> Result<(), SimError> {
        self.monitor
            .first_stage(sys, t, x, &mut self.k, &mut self.stats);
        *y = *x;
        self.update(y, h);
        check_finite(sys, t1, y)?;
        let k = self.k;
        self.monitor
            .record(sys, t1, x, y, &mut self.stats, |i, k_end| {
                0.5 * h * (k_end[i] - k[i])
            });
        Ok(())
    }

    /// The method's order of accuracy.
    pub const ORDER: u32 = 1;
}

/// The classical fourth-order Runge–Kutta method, with its workspace. As an
/// [`Integrator`] it estimates each step's local error with the embedded third-order
/// method of the same stages plus `k5 = f(t+h, y)` (weights 1/6, 1/3, 1/3, 0, 1/6; it
/// meets the four order-3 conditions): `y - ŷ = h/6 (k4 - k5)`. `k5` is the next step's
/// `k1`, so monitoring costs one evaluation per reset, and the solution is unchanged.
#[derive(Clone, Debug)]
pub struct Rk4<const N: usize> {
    h: f64,
    k1: [f64; N],
    k2: [f64; N],
    k3: [f64; N],
    k4: [f64; N],
    tmp: [f64; N],
    monitor: Monitor<N>,
    stats: Stats,
}

impl<const N: usize> Default for Rk4<N> {
    fn default() -> Self {
        Self::new()
    }
}

impl<const N: usize> Rk4<N> {
    /// A new integrator (step 1 ms when used as an [`Integrator`]).
    pub fn new() -> Self {
        Self::with_step(1e-3)
    }

    /// A new integrator with step `h`; the error monitor's tolerance is
    /// [`crate::Method::default_tolerances`].
    pub fn with_step(h: f64) -> Self {
        Rk4 {
            h,
            k1: [0.0; N],
            k2: [0.0; N],
            k3: [0.0; N],
            k4: [0.0; N],
            tmp: [0.0; N],
            monitor: Monitor::new(),
            stats: Stats::default(),
        }
    }

    /// The tolerance the error monitor compares its estimates with.
    pub fn monitored(mut self, tol: Tolerances<N>) -> Self {
        self.monitor.tol = tol;
        self
    }
}

impl<const N: usize> Rk4<N> {
    /// Advances `x` from `t` to `t + h` (no checks: the raw map, for real-time loops).
    pub fn advance<S: System<N>>(&mut self, sys: &mut S, t: f64, x: &mut [f64; N], h: f64) {
        sys.rhs(t, x, &mut self.k1);
        self.stats.rhs_evals += 1;
        self.stages(sys, t, x, h);
    }

    /// Stages 2 to 4 (with `k1` already set) and the update of `x`.
    fn stages<S: System<N>>(&mut self, sys: &mut S, t: f64, x: &mut [f64; N], h: f64) {
        axpy(&mut self.tmp, x, 0.5 * h, &self.k1);
        sys.rhs(t + 0.5 * h, &self.tmp, &mut self.k2);
        axpy(&mut self.tmp, x, 0.5 * h, &self.k2);
        sys.rhs(t + 0.5 * h, &self.tmp, &mut self.k3);
        axpy(&mut self.tmp, x, h, &self.k3);
        sys.rhs(t + h, &self.tmp, &mut self.k4);
        self.stats.rhs_evals += 3;
        for (((xi, a), (b, c)), d) in x
            .iter_mut()
            .zip(&self.k1)
            .zip(self.k2.iter().zip(&self.k3))
            .zip(&self.k4)
        {
            *xi += h / 6.0 * (a + 2.0 * (b + c) + d);
        }
    }

    /// One monitored step of size `h` from `(t, x)` into `y`.
    fn monitored_step<S: System<N>>(
        &mut self,
        sys: &mut S,
        t: f64,
        x: &[f64; N],
        y: &mut [f64; N],
        h: f64,
        t1: f64,
    ) -> Result<(), SimError> {
        self.monitor
            .first_stage(sys, t, x, &mut self.k1, &mut self.stats);
        *y = *x;
        self.stages(sys, t, y, h);
        check_finite(sys, t1, y)?;
        let k4 = self.k4;
        self.monitor
            .record(sys, t1, x, y, &mut self.stats, |i, k5| {
                h / 6.0 * (k4[i] - k5[i])
            });
        Ok(())
    }

    /// The method's order of accuracy.
    pub const ORDER: u32 = 4;
}

/// A fixed-step method as an [`Integrator`]: one step of its `h` (shortened to land on
/// the stop time), checked for finite, plausible states, with its error estimated.
macro_rules! fixed_integrator {
    ($t:ident, $name:expr) => {
        impl<const N: usize> Integrator<N> for $t<N> {
            fn name(&self) -> &'static str {
                $name
            }

            fn step<S: System<N>>(
                &mut self,
                sys: &mut S,
                t: &mut f64,
                x: &mut [f64; N],
                t_stop: f64,
            ) -> Result<(), SimError> {
                if t_stop.is_nan() || t_stop <= *t {
                    return Ok(());
                }
                self.monitor.tol.validate()?;
                let Some((h, t1)) = fixed_step(*t, self.h, t_stop)? else {
                    return Ok(());
                };
                let mut y = [0.0; N];
                self.monitored_step(sys, *t, x, &mut y, h, t1)?;
                self.stats.steps += 1;
                *x = y;
                *t = t1;
                Ok(())
            }

            fn reset(&mut self) {
                self.monitor.fresh = false;
            }

            fn stats(&self) -> Stats {
                self.stats
            }

            fn worst_local_error(&self) -> Option<LocalError> {
                self.monitor.worst
            }
        }
    };
}

fixed_integrator!(Euler, "euler");
fixed_integrator!(Rk4, "rk4");

// Dormand–Prince 5(4) coefficients (Hairer, Nørsett & Wanner, DOPRI5).
pub(crate) const C2: f64 = 0.2;
pub(crate) const C3: f64 = 0.3;
pub(crate) const C4: f64 = 0.8;
pub(crate) const C5: f64 = 8.0 / 9.0;
pub(crate) const A21: f64 = 0.2;
pub(crate) const A31: f64 = 3.0 / 40.0;
pub(crate) const A32: f64 = 9.0 / 40.0;
pub(crate) const A41: f64 = 44.0 / 45.0;
pub(crate) const A42: f64 = -56.0 / 15.0;
pub(crate) const A43: f64 = 32.0 / 9.0;
pub(crate) const A51: f64 = 19372.0 / 6561.0;
pub(crate) const A52: f64 = -25360.0 / 2187.0;
pub(crate) const A53: f64 = 64448.0 / 6561.0;
pub(crate) const A54: f64 = -212.0 / 729.0;
pub(crate) const A61: f64 = 9017.0 / 3168.0;
pub(crate) const A62: f64 = -355.0 / 33.0;
pub(crate) const A63: f64 = 46732.0 / 5247.0;
pub(crate) const A64: f64 = 49.0 / 176.0;
pub(crate) const A65: f64 = -5103.0 / 18656.0;
pub(crate) const A71: f64 = 35.0 / 384.0;
pub(crate) const A73: f64 = 500.0 / 1113.0;
pub(crate) const A74: f64 = 125.0 / 192.0;
pub(crate) const A75: f64 = -2187.0 / 6784.0;
pub(crate) const A76: f64 = 11.0 / 84.0;
pub(crate) const E1: f64 = 71.0 / 57600.0;
pub(crate) const E3: f64 = -71.0 / 16695.0;
pub(crate) const E4: f64 = 71.0 / 1920.0;
pub(crate) const E5: f64 = -17253.0 / 339200.0;
pub(crate) const E6: f64 = 22.0 / 525.0;
pub(crate) const E7: f64 = -1.0 / 40.0;
const D1: f64 = -12715105075.0 / 11282082432.0;
const D3: f64 = 87487479700.0 / 32700410799.0;
const D4: f64 = -10690763975.0 / 1880347072.0;
const D5: f64 = 701980252875.0 / 199316789632.0;
const D6: f64 = -1453857185.0 / 822651844.0;
const D7: f64 = 69997945.0 / 29380423.0;

/// Dormand–Prince 5(4): adaptive, PI step-size control, per-state tolerances, dense
/// output of order 4 ([`Dopri5::dense`]) over the last step.
#[derive(Clone, Debug)]
pub struct Dopri5<const N: usize> {
    tol: Tolerances<N>,
    /// Current step-size proposal.
    h: f64,
    /// Largest step allowed.
    pub h_max: f64,
    /// Smallest step allowed before giving up, relative to `max(1, |t|)` (so that a long
    /// run that cannot move `t` ends in `StepTooSmall`, not `MaxSteps`).
    pub h_min: f64,
    facold: f64,
    k: [[f64; N]; 7],
    have_k1: bool,
    y1: [f64; N],
    ytmp: [f64; N],
    cont: [[f64; N]; 5],
    t_old: f64,
    h_old: f64,
    stats: Stats,
}

impl<const N: usize> Dopri5<N> {
    /// A new integrator with tolerances `tol`.
    pub fn new(tol: Tolerances<N>) -> Self {
        Dopri5 {
            tol,
            h: 0.0,
            h_max: f64::INFINITY,
            h_min: 1e-14,
            facold: 1e-4,
            k: [[0.0; N]; 7],
            have_k1: false,
            y1: [0.0; N],
            ytmp: [0.0; N],
            cont: [[0.0; N]; 5],
            t_old: 0.0,
            h_old: 0.0,
            stats: Stats::default(),
        }
    }

    /// The state at `t` within the last accepted step, from the continuous extension.
    pub fn dense(&self, t: f64, out: &mut [f64; N]) {
        let theta = if self.h_old == 0.0 {
            1.0
        } else {
            (t - self.t_old) / self.h_old
        };
        let theta1 = 1.0 - theta;
        let c = &self.cont;
        for i in 0..N {
            out[i] = c[0][i]
                + theta * (c[1][i] + theta1 * (c[2][i] + theta * (c[3][i] + theta1 * c[4][i])));
        }
    }

    /// Start of the last accepted step, and its length.
    pub fn last_step(&self) -> (f64, f64) {
        (self.t_old, self.h_old)
    }

    fn initial_step<S: System<N>>(&mut self, sys: &mut S, t: f64, x: &[f64; N]) -> f64 {
        // Hairer's starting-step heuristic.
        let mut sc = [0.0; N];
        self.tol.scale(x, x, &mut sc);
        let d0 = rms(x, &sc);
        let d1 = rms(&self.k[0], &sc);
        let h0 = if d0 < 1e-5 || d1 < 1e-5 {
            1e-6
        } else {
            0.01 * d0 / d1
        };
        let h0 = h0.min(self.h_max);
        let mut x1 = [0.0; N];
        axpy(&mut x1, x, h0, &self.k[0]);
        let mut f1 = [0.0; N];
        sys.rhs(t + h0, &x1, &mut f1);
        self.stats.rhs_evals += 1;
        let mut diff = [0.0; N];
        for i in 0..N {
            diff[i] = f1[i] - self.k[0][i];
        }
        let d2 = rms(&diff, &sc) / h0;
        let h1 = if d1.max(d2) <= 1e-15 {
            (h0 * 1e-3).max(1e-6)
        } else {
            (0.01 / d1.max(d2)).powf(0.2)
        };
        (100.0 * h0).min(h1).min(self.h_max)
    }
}

impl<const N: usize> Integrator<N> for Dopri5<N> {
    fn name(&self) -> &'static str {
        "dopri5"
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
        if !self.have_k1 {
            sys.rhs(*t, x, &mut self.k[0]);
            self.stats.rhs_evals += 1;
            self.have_k1 = true;
        }
        if self.h <= 0.0 {
            self.h = self.initial_step(sys, *t, x);
        }
        let mut reject = false;
        loop {
            let natural = self.h.min(self.h_max);
            let h = clip(*t, natural, t_stop);
            // Relative to the time: near t = 1e6 a step of 1e-14 would not move t at all.
            let h_min = self.h_min * t.abs().max(1.0);
            if h < h_min && h < t_stop - *t {
                return Err(SimError::StepTooSmall { t: *t, h });
            }
            let [k1, k2, k3, k4, k5, k6, k7] = &mut self.k;
            let y = &*x;
            let yt = &mut self.ytmp;
            for i in 0..N {
                yt[i] = y[i] + h * A21 * k1[i];
            }
            sys.rhs(*t + C2 * h, yt, k2);
            for i in 0..N {
                yt[i] = y[i] + h * (A31 * k1[i] + A32 * k2[i]);
            }
            sys.rhs(*t + C3 * h, yt, k3);
            for i in 0..N {
                yt[i] = y[i] + h * (A41 * k1[i] + A42 * k2[i] + A43 * k3[i]);
            }
            sys.rhs(*t + C4 * h, yt, k4);
            for i in 0..N {
                yt[i] = y[i] + h * (A51 * k1[i] + A52 * k2[i] + A53 * k3[i] + A54 * k4[i]);
            }
            sys.rhs(*t + C5 * h, yt, k5);
            for i in 0..N {
                yt[i] = y[i]
                    + h * (A61 * k1[i] + A62 * k2[i] + A63 * k3[i] + A64 * k4[i] + A65 * k5[i]);
            }
            sys.rhs(*t + h, yt, k6);
            let y1 = &mut self.y1;
            for i in 0..N {
                y1[i] = y[i]
                    + h * (A71 * k1[i] + A73 * k3[i] + A74 * k4[i] + A75 * k5[i] + A76 * k6[i]);
            }
            sys.rhs(*t + h, y1, k7);
            self.stats.rhs_evals += 6;
            let mut e = [0.0; N];
            for i in 0..N {
                e[i] = h
                    * (E1 * k1[i] + E3 * k3[i] + E4 * k4[i] + E5 * k5[i] + E6 * k6[i] + E7 * k7[i]);
            }
            let mut sc = [0.0; N];
            self.tol.scale(y, y1, &mut sc);
            let err = rms(&e, &sc);
            if !err.is_finite() {
                // Treat a blow-up inside the step as a large error.
                self.stats.rejected += 1;
                self.h = h * 0.1;
                reject = true;
                if self.h < h_min {
                    check_finite(sys, *t + h, y1)?;
                    return Err(SimError::StepTooSmall { t: *t, h: self.h });
                }
                continue;
            }
            // PI control (beta = 0.04), bounded growth 10, shrink 5.
            let beta = 0.04;
            let fac11 = err.powf(0.2 - 0.75 * beta);
            let fac = (fac11 / self.facold.powf(beta) / 0.9).clamp(0.1, 5.0);
            let hnew = h / fac;
            if err <= 1.0 {
                self.facold = err.max(1e-4);
                // Dense output coefficients.
                for i in 0..N {
                    let ydiff = y1[i] - y[i];
                    let bspl = h * k1[i] - ydiff;
                    self.cont[0][i] = y[i];
                    self.cont[1][i] = ydiff;
                    self.cont[2][i] = bspl;
                    self.cont[3][i] = ydiff - h * k7[i] - bspl;
                    self.cont[4][i] = h
                        * (D1 * k1[i]
                            + D3 * k3[i]
                            + D4 * k4[i]
                            + D5 * k5[i]
                            + D6 * k6[i]
                            + D7 * k7[i]);
                }
                *k1 = *k7;
                self.t_old = *t;
                self.h_old = h;
                let t1 = if h == t_stop - *t { t_stop } else { *t + h };
                check_finite(sys, t1, y1)?;
                *x = *y1;
                *t = t1;
                self.h = if reject { hnew.min(h) } else { hnew };
                // A step cut short to land on t_stop says little about the stride: keep
                // the step chosen before the cut when this one's error allows it.
                if h < natural && !reject && h * 0.9 / fac11.max(1e-10) >= natural {
                    self.h = self.h.max(natural);
                }
                self.stats.steps += 1;
                return Ok(());
            }
            self.stats.rejected += 1;
            reject = true;
            self.h = h / (fac11 / 0.9).min(5.0);
        }
    }

    fn reset(&mut self) {
        self.have_k1 = false;
        self.facold = 1e-4;
    }

    fn input_changed(&mut self) {
        self.have_k1 = false;
    }

    fn stats(&self) -> Stats {
        self.stats
    }
}
