//! symdyn-runtime: the [`System`] trait and fixed-size, allocation-free integrators.
//!
//! The runtime knows nothing of vehicles: a system is `N` states, a right-hand side and
//! (optionally) a Jacobian. Generated models become systems through [`ModelSystem`]
//! (or the one-line [`generated_system!`]), which binds the generated `rhs`/`jacobian`
//! to parameters and an input law `u = input(t, x)`.
//!
//! Integrators ([`Integrator`], the one stepping trait): explicit [`Euler`], [`Rk4`],
//! [`Dopri5`]; implicit [`BackwardEuler`], [`Sdirk2`], [`Rosenbrock`] (ROS34PW2) and
//! [`Radau5`]. [`Method`] names them and [`AnyIntegrator`] holds any of them; [`simulate`]
//! is the one driver.
//!
//! Invariants: every workspace is fixed-size and made with its integrator (the N×N ones
//! on the heap with `std`, so a 400-state system fits the stack; by value without), so
//! a step allocates nothing; a failure is a value ([`SimError`]), never a panic; messages say
//! what went wrong in the runtime's terms (no CLI flags: callers add those).
//!
//! A stiff linear system (eigenvalues -1 and -1000) by Radau5 with its analytic Jacobian,
//! against the closed form:
//!
//! ```
//! use symdyn_runtime::{simulate, JacobianSource, Output, Radau5, System, Tolerances};
//!
//! /// `x0' = -x0`, `x1' = -1000 (x1 - x0)`.
//! struct Stiff;
//! impl System<2> for Stiff {
//!     fn rhs(&mut self, _t: f64, x: &[f64; 2], dx: &mut [f64; 2]) {
//!         dx[0] = -x[0];
//!         dx[1] = -1000.0 * (x[1] - x[0]);
//!     }
//!     fn jacobian(&mut self, _t: f64, _x: &[f64; 2], jac: &mut [[f64; 2]; 2]) -> bool {
//!         *jac = [[-1.0, 0.0], [1000.0, -1000.0]];
//!         true
//!     }
//! }
//!
//! let mut integ = Radau5::new(Tolerances::uniform(1e-8, 1e-10), JacobianSource::Analytic);
//! let mut x = [1.0, 0.0];
//! let stats = simulate(&mut integ, &mut Stiff, 0.0, &mut x, 2.0, Output::EveryStep, &[],
//!                      10_000, |_, _| {}).expect("no failure");
//! // x1 = (1000 e^{-t} - 1000 e^{-1000 t}) / 999.
//! let exact = [(-2.0f64).exp(), 1000.0 / 999.0 * ((-2.0f64).exp() - (-2000.0f64).exp())];
//! assert!((x[0] - exact[0]).abs() < 1e-7 && (x[1] - exact[1]).abs() < 1e-7, "{x:?}");
//! assert!(stats.steps < 200, "a stiff solver takes large steps: {stats:?}");
//! ```

#![cfg_attr(not(feature = "std"), no_std)]
#![forbid(unsafe_code)]
// Index loops mirror the formulas of the methods (a_ij, k_j): kept on purpose.
#![allow(clippy::needless_range_loop)]

pub mod any;
pub mod discrete;
pub mod ensemble;
mod explicit;
mod float;
mod implicit;
mod linalg;
mod radau;
mod semi_implicit;
mod simulate;

#[cfg(not(feature = "std"))]
#[allow(unused_imports)]
use crate::float::Float as _;
use core::fmt;

#[cfg(feature = "std")]
pub use any::UnknownMethod;
pub use any::{AnyIntegrator, Method, MethodSpec, SpecError};
pub use explicit::{Dopri5, Euler, Rk4};
pub use implicit::{BackwardEuler, Rosenbrock, Sdirk2};
pub use linalg::JacobianSource;
pub use radau::Radau5;
pub use semi_implicit::SemiImplicitEuler;
pub use simulate::{simulate, Output};

/// An ODE system `dx/dt = f(t, x)` with `N` states.
pub trait System<const N: usize> {
    /// Writes `f(t, x)` into `dx`.
    fn rhs(&mut self, t: f64, x: &[f64; N], dx: &mut [f64; N]);

    /// Writes the analytic Jacobian `jac[i][j] = ∂f_i/∂x_j`; returns `false` when the
    /// system has none (integrators then use finite differences).
    fn jacobian(&mut self, t: f64, x: &[f64; N], jac: &mut [[f64; N]; N]) -> bool {
        let _ = (t, x, jac);
        false
    }

    /// The name of state `i`, for error messages.
    fn state_name(&self, i: usize) -> Option<&'static str> {
        let _ = i;
        None
    }

    /// The largest plausible magnitude of state `i` (infinite: no limit). A state past
    /// it stops the integration with [`SimError::OutOfRange`], which catches explicit
    /// methods that go unstable where saturations keep the numbers finite.
    fn state_limit(&self, i: usize) -> f64 {
        let _ = i;
        f64::INFINITY
    }

    /// The position states (indices) of the semi-implicit Euler method
    /// ([`SemiImplicitEuler`]): none unless the system says so.
    fn positions(&self) -> &[usize] {
        &[]
    }

    /// The stage of each of [`System::positions`] (empty: all in stage 1). Stage `k` is
    /// advanced after the other states and the stages below it, from their new values.
    fn position_levels(&self) -> &[u8] {
        &[]
    }

    /// Writes the rows of `f(t, x)` of the [`System::positions`] into `dx` (the other
    /// rows are left as they are); `false` when the system has no such cheaper function
    /// (the method then evaluates all of `f`).
    fn position_rhs(&mut self, t: f64, x: &[f64; N], dx: &mut [f64; N]) -> bool {
        let _ = (t, x, dx);
        false
    }
}

/// The generated `rhs` signature: `(t, x, u, p, dx)`.
pub type RhsFn<P, const N: usize, const M: usize> =
    fn(f64, &[f64; N], &[f64; M], &P, &mut [f64; N]);
/// The generated `jacobian` signature: `(t, x, u, p, jac)`.
pub type JacFn<P, const N: usize, const M: usize> =
    fn(f64, &[f64; N], &[f64; M], &P, &mut [[f64; N]; N]);

/// A generated model bound to parameters and an input law: a [`System`].
///
/// The Jacobian is `∂f/∂x` at the inputs of the moment (inputs that depend on `x`, as in
/// a closed loop, are held fixed in it; Newton iterations converge regardless).
pub struct ModelSystem<P, I, const N: usize, const M: usize> {
    /// The model's parameters.
    pub params: P,
    rhs: RhsFn<P, N, M>,
    jac: Option<JacFn<P, N, M>>,
    input: I,
    names: Option<&'static [&'static str; N]>,
    positions: &'static [usize],
    position_levels: &'static [u8],
    position_rhs: Option<RhsFn<P, N, M>>,
}

impl<P, I, const N: usize, const M: usize> ModelSystem<P, I, N, M>
where
    I: FnMut(f64, &[f64; N]) -> [f64; M],
{
    /// Binds `rhs` to `params` and `input`.
    pub fn new(rhs: RhsFn<P, N, M>, params: P, input: I) -> Self {
        ModelSystem {
            params,
            rhs,
            jac: None,
            input,
            names: None,
            positions: &[],
            position_levels: &[],
            position_rhs: None,
        }
    }

    /// The generated `POSITIONS`, `POSITION_LEVELS` and `position_rhs` of a model whose
    /// spec marks `#[position]` states, for [`SemiImplicitEuler`].
    pub fn with_positions(
        mut self,
        positions: &'static [usize],
        levels: &'static [u8],
        position_rhs: RhsFn<P, N, M>,
    ) -> Self {
        self.positions = positions;
        self.position_levels = levels;
        self.position_rhs = Some(position_rhs);
        self
    }

    /// Adds the generated analytic Jacobian.
    pub fn with_jacobian(mut self, jac: JacFn<P, N, M>) -> Self {
        self.jac = Some(jac);
        self
    }

    /// Names the states (the model's `STATE_NAMES`) for error messages.
    pub fn with_names(mut self, names: &'static [&'static str; N]) -> Self {
        self.names = Some(names);
        self
    }

    /// The inputs at `(t, x)`.
    pub fn input(&mut self, t: f64, x: &[f64; N]) -> [f64; M] {
        (self.input)(t, x)
    }
}

impl<P, I, const N: usize, const M: usize> System<N> for ModelSystem<P, I, N, M>
where
    I: FnMut(f64, &[f64; N]) -> [f64; M],
{
    fn rhs(&mut self, t: f64, x: &[f64; N], dx: &mut [f64; N]) {
        let u = (self.input)(t, x);
        (self.rhs)(t, x, &u, &self.params, dx);
    }

    fn jacobian(&mut self, t: f64, x: &[f64; N], jac: &mut [[f64; N]; N]) -> bool {
        match self.jac {
            Some(j) => {
                let u = (self.input)(t, x);
                j(t, x, &u, &self.params, jac);
                true
            }
            None => false,
        }
    }

    fn state_name(&self, i: usize) -> Option<&'static str> {
        self.names.and_then(|n| n.get(i).copied())
    }

    fn positions(&self) -> &[usize] {
        self.positions
    }

    fn position_levels(&self) -> &[u8] {
        self.position_levels
    }

    fn position_rhs(&mut self, t: f64, x: &[f64; N], dx: &mut [f64; N]) -> bool {
        match self.position_rhs {
            Some(f) => {
                let u = (self.input)(t, x);
                f(t, x, &u, &self.params, dx);
                true
            }
            None => false,
        }
    }
}

/// Makes a generated model (a module with the generated API) a [`System`] in one line:
/// `generated_system!(symdyn_models::quarter_car, params, |t, x| [road(t)])`.
#[macro_export]
macro_rules! generated_system {
    ($($m:ident)::+, $params:expr, $input:expr) => {
        $crate::ModelSystem::new($($m)::+::rhs, $params, $input)
            .with_jacobian($($m)::+::jacobian)
            .with_names(&$($m)::+::STATE_NAMES)
    };
}

/// A closure `f(t, x, dx)` as a [`System`] without a Jacobian.
pub struct FnSystem<F>(pub F);

impl<F, const N: usize> System<N> for FnSystem<F>
where
    F: FnMut(f64, &[f64; N], &mut [f64; N]),
{
    fn rhs(&mut self, t: f64, x: &[f64; N], dx: &mut [f64; N]) {
        (self.0)(t, x, dx)
    }
}

/// Why an integration stopped early. Each message names what to change.
#[derive(Clone, Debug, PartialEq)]
pub enum SimError {
    /// A state became NaN or infinite.
    NonFinite {
        /// Index of the state.
        state: usize,
        /// Its name, when the system knows it.
        name: Option<&'static str>,
        /// Time at the end of the failed step.
        t: f64,
    },
    /// The step size is not a positive finite number, or the interval is invalid.
    BadStep {
        /// The step size given.
        h: f64,
    },
    /// The adaptive step size fell below its minimum.
    StepTooSmall {
        /// Time reached.
        t: f64,
        /// The step size that was needed.
        h: f64,
    },
    /// Newton's method did not converge, even after step reductions.
    NewtonFailed {
        /// Time reached.
        t: f64,
        /// The last step size tried.
        h: f64,
    },
    /// A state left the range the system declares plausible
    /// ([`System::state_limit`]): a blow-up that saturating terms keep finite.
    OutOfRange {
        /// Index of the state.
        state: usize,
        /// Its name, when the system knows it.
        name: Option<&'static str>,
        /// Time at the end of the failed step.
        t: f64,
        /// The value reached.
        value: f64,
        /// The limit on its magnitude.
        limit: f64,
    },
    /// A tolerance is not a positive finite number ([`Tolerances::validate`]).
    BadTolerance {
        /// Index of the state.
        state: usize,
        /// Its relative tolerance.
        rtol: f64,
        /// Its absolute tolerance.
        atol: f64,
    },
    /// Output times or event times are not finite and strictly increasing (a repeated
    /// or earlier time would ask for a step of length zero or a step backwards).
    Unordered {
        /// Which list: `"output time"` or `"event"`.
        what: &'static str,
        /// The index of the first offending entry.
        index: usize,
        /// Its value.
        t: f64,
    },
    /// The step-count limit was reached.
    MaxSteps {
        /// Time reached.
        t: f64,
        /// The limit.
        steps: u64,
    },
}

impl fmt::Display for SimError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SimError::NonFinite { state, name, t } => {
                let n = StateName(*state, *name);
                write!(
                    f,
                    "state `{n}` became non-finite at t = {t} s: the step is too large for \
                     this (stiff?) problem, or the model is unstable here; reduce the step \
                     or use an implicit method (backward-euler, sdirk2, rosenbrock, radau5)"
                )
            }
            SimError::OutOfRange {
                state,
                name,
                t,
                value,
                limit,
            } => {
                let n = StateName(*state, *name);
                write!(
                    f,
                    "state `{n}` = {value:.4e} at t = {t} s is beyond its plausible range (|{n}| <= {limit}): the step is too large for this (stiff?) problem, or the model is unstable here; reduce the step or use an implicit method (backward-euler, sdirk2, rosenbrock, radau5)"
                )
            }
            SimError::BadStep { h } => write!(
                f,
                "step size {h} is not a positive finite number (or the end time is before \
                 the start)"
            ),
            SimError::StepTooSmall { t, h } => write!(
                f,
                "step size {h:e} s at t = {t} s is below the minimum: the problem is stiff \
                 or discontinuous here; use an implicit method, loosen the tolerances, or \
                 add an event time at the discontinuity"
            ),
            SimError::NewtonFailed { t, h } => write!(
                f,
                "Newton's method failed at t = {t} s even with step {h:e} s: reduce the step \
                 (or the tolerances), or check the Jacobian of the model"
            ),
            SimError::BadTolerance { state, rtol, atol } => write!(
                f,
                "tolerances of state #{state} must be positive and finite, got rtol {rtol} \
                 and atol {atol}"
            ),
            SimError::Unordered { what, index, t } => write!(
                f,
                "{what} #{index} (t = {t} s) is not after the one before it: output times \
                 and events must be finite and strictly increasing"
            ),
            SimError::MaxSteps { t, steps } => write!(
                f,
                "stopped at t = {t} s after {steps} steps (the step limit): raise the limit, \
                 or use an implicit method if the problem is stiff"
            ),
        }
    }
}

impl core::error::Error for SimError {}

/// A state by name, or `#i` when the system has no names (no allocation).
struct StateName(usize, Option<&'static str>);

impl fmt::Display for StateName {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.1 {
            Some(n) => f.write_str(n),
            None => write!(f, "#{}", self.0),
        }
    }
}

/// Counts of one integration.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Stats {
    /// Accepted steps.
    pub steps: u64,
    /// Rejected steps.
    pub rejected: u64,
    /// Right-hand-side evaluations.
    pub rhs_evals: u64,
    /// Jacobian evaluations (analytic or by finite differences).
    pub jac_evals: u64,
    /// LU factorisations.
    pub lu_decomps: u64,
    /// Newton iterations.
    pub newton_iters: u64,
}

impl fmt::Display for Stats {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "steps {}, rejected {}, rhs evaluations {}, Jacobians {}, LU factorisations {}, Newton iterations {}",
            self.steps, self.rejected, self.rhs_evals, self.jac_evals, self.lu_decomps, self.newton_iters
        )
    }
}

/// Error-control settings of the adaptive methods.
#[derive(Clone, Copy, Debug)]
pub struct Tolerances<const N: usize> {
    /// Relative tolerance per state.
    pub rtol: [f64; N],
    /// Absolute tolerance per state.
    pub atol: [f64; N],
}

impl<const N: usize> Tolerances<N> {
    /// The same tolerances for every state.
    pub fn uniform(rtol: f64, atol: f64) -> Self {
        Tolerances {
            rtol: [rtol; N],
            atol: [atol; N],
        }
    }

    /// Every tolerance positive and finite, or the first state that is not: with
    /// `atol = 0` a zero state has an error norm of 0/0, and a negative one inverts the
    /// step control. Checked by every integrator that uses them, before its first step.
    pub fn validate(&self) -> Result<(), SimError> {
        for state in 0..N {
            let (rtol, atol) = (self.rtol[state], self.atol[state]);
            let ok = |v: f64| v.is_finite() && v > 0.0;
            if !(ok(rtol) && ok(atol)) {
                return Err(SimError::BadTolerance { state, rtol, atol });
            }
        }
        Ok(())
    }

    /// `atol_i + rtol_i * max(|a_i|, |b_i|)`.
    pub(crate) fn scale(&self, a: &[f64; N], b: &[f64; N], out: &mut [f64; N]) {
        for i in 0..N {
            out[i] = self.atol[i] + self.rtol[i] * a[i].abs().max(b[i].abs());
        }
    }
}

/// The largest local error a fixed-step explicit method estimated over its steps so
/// far (its embedded lower-order companion; see [`Rk4`]), relative to its tolerance.
/// A fixed step has no error control: this is how a run finds out that its step was
/// too large, where a saturation keeps a wrong solution bounded and plausible.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LocalError {
    /// The estimate over `atol + rtol * |x|`: above 1, the step is too large for the
    /// tolerance.
    pub ratio: f64,
    /// The estimate itself, in the state's unit.
    pub error: f64,
    /// Index of the state.
    pub state: usize,
    /// Its name, when the system knows it.
    pub name: Option<&'static str>,
    /// Time at the end of the step.
    pub t: f64,
}

impl fmt::Display for LocalError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "estimated local error {:.3e} in state `{}` at t = {:.4} s ({:.3e} times the tolerance)",
            self.error,
            StateName(self.state, self.name),
            self.t,
            self.ratio
        )
    }
}

/// A one-step method, fixed-step or adaptive.
pub trait Integrator<const N: usize> {
    /// The method's name, as the CLI spells it.
    fn name(&self) -> &'static str;

    /// Advances `(t, x)` by one accepted step, never past `t_stop` (it lands on it
    /// exactly when it gets there). With no time to cover (`t_stop <= t`, or a NaN) it
    /// returns at once and changes nothing: never a step of length zero or backwards.
    fn step<S: System<N>>(
        &mut self,
        sys: &mut S,
        t: &mut f64,
        x: &mut [f64; N],
        t_stop: f64,
    ) -> Result<(), SimError>;

    /// After a discontinuity: forgets what was computed from `f` before it (the
    /// first-same-as-last derivative, the dense output, the error-control history of
    /// Dopri5 and Radau5, the Newton methods' Jacobian; Rosenbrock makes a fresh Jacobian
    /// every step, so it has nothing to forget). The step size is kept as the next
    /// proposal: an adaptive method rejects and shrinks it when the discontinuity asks
    /// for that, which is cheaper than the initial-step heuristic.
    fn reset(&mut self);

    /// The inputs, held constant over steps, change at the current time (a sample of a
    /// zero-order hold): drops what was computed from `f` at this time (first-same-as-last
    /// stages, the dense output that predicts Newton's start) but keeps the step size,
    /// the error history and the Jacobian, so an adaptive method keeps its stride across
    /// control samples. Defaults to [`Integrator::reset`].
    fn input_changed(&mut self) {
        self.reset();
    }

    /// The counts so far.
    fn stats(&self) -> Stats;

    /// The largest estimated local error so far, for fixed-step explicit methods (the
    /// adaptive ones keep theirs within tolerance by construction); `None` otherwise.
    fn worst_local_error(&self) -> Option<LocalError> {
        None
    }
}

pub(crate) fn check_finite<const N: usize, S: System<N>>(
    sys: &S,
    t: f64,
    x: &[f64; N],
) -> Result<(), SimError> {
    if let Some(i) = x.iter().position(|v| !v.is_finite()) {
        return Err(SimError::NonFinite {
            state: i,
            name: sys.state_name(i),
            t,
        });
    }
    for (i, v) in x.iter().enumerate() {
        let limit = sys.state_limit(i);
        if v.abs() > limit {
            return Err(SimError::OutOfRange {
                state: i,
                name: sys.state_name(i),
                t,
                value: *v,
                limit,
            });
        }
    }
    Ok(())
}

/// Root-mean-square norm of `e / scale`.
pub(crate) fn rms<const N: usize>(e: &[f64; N], scale: &[f64; N]) -> f64 {
    if N == 0 {
        return 0.0;
    }
    let s: f64 = e.iter().zip(scale).map(|(e, s)| (e / s).powi(2)).sum();
    (s / N as f64).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    struct Decay;
    impl System<1> for Decay {
        fn rhs(&mut self, _t: f64, x: &[f64; 1], dx: &mut [f64; 1]) {
            dx[0] = -x[0];
        }
    }

    fn fixed(h: f64, t_end: f64, last: &mut f64) -> Result<(f64, Stats), SimError> {
        let mut x = [1.0];
        let s = simulate(
            &mut Rk4::with_step(h),
            &mut Decay,
            0.0,
            &mut x,
            t_end,
            Output::EveryStep,
            &[],
            u64::MAX,
            |t, _| *last = t,
        )?;
        Ok((x[0], s))
    }

    #[test]
    fn rk4_matches_exponential() {
        let (x, _) = fixed(0.01, 1.0, &mut 0.0).unwrap();
        assert!((x - (-1.0f64).exp()).abs() < 1e-9);
    }

    #[test]
    fn last_step_lands_on_t_end() {
        let mut last = 0.0;
        let (_, s) = fixed(0.1, 0.35, &mut last).unwrap();
        assert_eq!(s.steps, 4);
        assert_eq!(last, 0.35);
    }

    #[test]
    fn bad_step_is_an_error() {
        let r = fixed(0.0, 1.0, &mut 0.0);
        assert_eq!(r, Err(SimError::BadStep { h: 0.0 }));
    }

    /// Steps `integ` over [0, t_end] from x = 1 (resetting at `reset_at`), returning x.
    fn run<I: Integrator<1>>(integ: &mut I, t_end: f64, reset_at: f64) -> f64 {
        let (mut t, mut x) = (0.0, [1.0]);
        while t < reset_at {
            integ.step(&mut Decay, &mut t, &mut x, reset_at).unwrap();
        }
        integ.reset();
        while t < t_end {
            integ.step(&mut Decay, &mut t, &mut x, t_end).unwrap();
        }
        x[0]
    }

    #[test]
    fn rk4_error_estimate_is_the_embedded_third_order_difference() {
        // For x' = -x one step gives y - ŷ = h/6 (k4 - k5) = x (h⁴/72 + h⁵/144) exactly;
        // over x (rtol 1, atol 1e-300: zero is refused) it is the same at every step, so the first one is kept.
        for h in [0.1, 0.05, 0.01] {
            let mut rk = Rk4::with_step(h).monitored(Tolerances::uniform(1.0, 1e-300));
            run(&mut rk, 1.0, 0.5);
            let w = rk.worst_local_error().expect("monitored");
            let expect = h.powi(4) / 72.0 + h.powi(5) / 144.0;
            // k4 - k5 cancels to h³/12 of |k| ~ 1: its rounding is ~ h ε absolute.
            let tol = 1e-9 * expect + h * f64::EPSILON;
            assert!(
                (w.ratio - expect).abs() <= tol,
                "h {h}: {} vs {expect}",
                w.ratio
            );
            // The error itself is the ratio times |x| there (1 >= x > e⁻¹).
            assert!(w.error <= expect * (1.0 + 1e-9) && w.error >= 0.36 * expect);
            assert_eq!(w.state, 0);
        }
    }

    #[test]
    fn euler_error_estimate_is_the_heun_difference() {
        // h/2 (f(t+h, y) - f(t, x)) = h² x / 2 for x' = -x.
        let h = 0.01;
        let mut eu = Euler::new(h).monitored(Tolerances::uniform(1.0, 1e-300));
        run(&mut eu, 1.0, 0.5);
        let w = eu.worst_local_error().expect("monitored");
        assert!((w.ratio - 0.5 * h * h).abs() <= 1e-9 * h * h, "{}", w.ratio);
    }

    #[test]
    fn monitoring_changes_nothing_and_costs_one_evaluation_per_reset() {
        // A binary step, so every step is whole and the times are exact.
        let h = 0.0625;
        let mut rk = Rk4::with_step(h);
        let x = run(&mut rk, 1.0, 0.5);
        // The raw map, unmonitored, gives the same bits.
        let (mut raw, mut y) = (Rk4::with_step(h), [1.0]);
        for k in 0..16 {
            raw.advance(&mut Decay, f64::from(k) * h, &mut y, h);
        }
        assert_eq!(x.to_bits(), y[0].to_bits());
        // 16 steps of 4 evaluations, 1 at the end of each, one first stage per reset
        // (the start and t = 0.5) instead of per step.
        assert_eq!(rk.stats().rhs_evals, 16 * 4 + 2);
    }

    /// A damped oscillator driven by an input held over 5 ms samples (a zero-order hold):
    /// smooth on the scale of the samples, so a stride longer than a sample is right.
    struct Held {
        u: f64,
    }

    impl System<2> for Held {
        fn rhs(&mut self, _t: f64, x: &[f64; 2], dx: &mut [f64; 2]) {
            *dx = [x[1], -4.0 * x[0] - 0.4 * x[1] + self.u];
        }

        fn jacobian(&mut self, _t: f64, _x: &[f64; 2], jac: &mut [[f64; 2]; 2]) -> bool {
            *jac = [[0.0, 1.0], [-4.0, -0.4]];
            true
        }
    }

    /// 400 samples of 5 ms; the input changes at each, told by `input_changed` or by
    /// `reset`. The final state and the counts.
    fn held_run<I: Integrator<2>>(mut integ: I, keep: bool) -> ([f64; 2], Stats) {
        let mut sys = Held { u: 0.0 };
        let (mut t, mut x) = (0.0, [1.0, 0.0]);
        for k in 0..400 {
            sys.u = (0.005 * k as f64).sin();
            if keep {
                integ.input_changed();
            } else {
                integ.reset();
            }
            let t_next = 0.005 * (k + 1) as f64;
            while t < t_next {
                integ.step(&mut sys, &mut t, &mut x, t_next).unwrap();
            }
        }
        (x, integ.stats())
    }

    #[test]
    fn input_changes_keep_the_stride_and_the_jacobian() {
        let tol = Tolerances::uniform(1e-6, 1e-9);
        let js = JacobianSource::Analytic;
        let (a, keep) = held_run(Radau5::new(tol, js), true);
        let (b, reset) = held_run(Radau5::new(tol, js), false);
        // About one step per sample (the first ones are shorter), and the Jacobian
        // (constant here) is kept.
        assert!(keep.steps <= 410, "{keep}");
        assert!(
            keep.jac_evals <= 2 && reset.jac_evals >= 400,
            "{keep} / {reset}"
        );
        assert!(keep.lu_decomps < reset.lu_decomps, "{keep} / {reset}");
        assert!((a[0] - b[0]).abs() < 1e-6 && (a[1] - b[1]).abs() < 1e-6);
        // Dopri5 keeps its error history: no more steps than with a reset.
        let (c, keep) = held_run(Dopri5::new(tol), true);
        let (_, reset) = held_run(Dopri5::new(tol), false);
        assert!(
            keep.steps + keep.rejected <= reset.steps + reset.rejected,
            "{keep} / {reset}"
        );
        assert!((a[0] - c[0]).abs() < 1e-5, "{a:?} vs {c:?}");
        // Rosenbrock lands on every sample and keeps the step chosen before the cut (a
        // step cut to land is not the next step's size): about one step per sample.
        let keep = held_run(Rosenbrock::new(tol, js), true).1;
        assert!(keep.rejected <= 5 && keep.steps <= 440, "{keep}");
    }
}
