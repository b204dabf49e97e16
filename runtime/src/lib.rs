//! symdyn-runtime: the [`System`] trait and fixed-size, allocation-free integrators.
//!
//! The runtime knows nothing of vehicles: a system is `N` states and a right-hand side.
//! Generated models become systems through [`ModelSystem`], which binds the generated
//! `rhs` to parameters and an input law `u = input(t, x)`.
//!
//! For now the integrator set is RK4 (fixed step); the full set (explicit, implicit,
//! adaptive) is its own issue.

#![forbid(unsafe_code)]

use std::fmt;

/// An ODE system `dx/dt = f(t, x)` with `N` states.
pub trait System<const N: usize> {
    /// Writes `f(t, x)` into `dx`.
    fn rhs(&mut self, t: f64, x: &[f64; N], dx: &mut [f64; N]);

    /// The name of state `i`, for error messages.
    fn state_name(&self, i: usize) -> Option<&str> {
        let _ = i;
        None
    }
}

/// A generated model bound to parameters and an input law: a [`System`].
///
/// `rhs` is the generated function (`model::rhs`), `P` its `Params`, `input` gives the
/// inputs at `(t, x)` (open loop or closed loop).
pub struct ModelSystem<P, F, I, const N: usize, const M: usize> {
    /// The model's parameters.
    pub params: P,
    rhs: F,
    input: I,
    names: Option<&'static [&'static str; N]>,
}

impl<P, F, I, const N: usize, const M: usize> ModelSystem<P, F, I, N, M>
where
    F: Fn(f64, &[f64; N], &[f64; M], &P, &mut [f64; N]),
    I: FnMut(f64, &[f64; N]) -> [f64; M],
{
    /// Binds `rhs` to `params` and `input`.
    pub fn new(rhs: F, params: P, input: I) -> Self {
        ModelSystem {
            params,
            rhs,
            input,
            names: None,
        }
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

impl<P, F, I, const N: usize, const M: usize> System<N> for ModelSystem<P, F, I, N, M>
where
    F: Fn(f64, &[f64; N], &[f64; M], &P, &mut [f64; N]),
    I: FnMut(f64, &[f64; N]) -> [f64; M],
{
    fn rhs(&mut self, t: f64, x: &[f64; N], dx: &mut [f64; N]) {
        let u = (self.input)(t, x);
        (self.rhs)(t, x, &u, &self.params, dx);
    }

    fn state_name(&self, i: usize) -> Option<&str> {
        self.names.and_then(|n| n.get(i).copied())
    }
}

/// A one-step method with a fixed step size.
pub trait FixedStep<const N: usize> {
    /// Advances `x` from `t` to `t + h`.
    fn step<S: System<N>>(&mut self, sys: &mut S, t: f64, x: &mut [f64; N], h: f64);

    /// The method's order of accuracy.
    fn order(&self) -> u32;
}

/// The classical fourth-order Runge–Kutta method, with its workspace.
#[derive(Clone, Debug)]
pub struct Rk4<const N: usize> {
    k1: [f64; N],
    k2: [f64; N],
    k3: [f64; N],
    k4: [f64; N],
    tmp: [f64; N],
}

impl<const N: usize> Default for Rk4<N> {
    fn default() -> Self {
        Self::new()
    }
}

impl<const N: usize> Rk4<N> {
    /// A new integrator; stepping allocates nothing.
    pub fn new() -> Self {
        Rk4 {
            k1: [0.0; N],
            k2: [0.0; N],
            k3: [0.0; N],
            k4: [0.0; N],
            tmp: [0.0; N],
        }
    }
}

impl<const N: usize> FixedStep<N> for Rk4<N> {
    fn step<S: System<N>>(&mut self, sys: &mut S, t: f64, x: &mut [f64; N], h: f64) {
        sys.rhs(t, x, &mut self.k1);
        axpy(&mut self.tmp, x, 0.5 * h, &self.k1);
        sys.rhs(t + 0.5 * h, &self.tmp, &mut self.k2);
        axpy(&mut self.tmp, x, 0.5 * h, &self.k2);
        sys.rhs(t + 0.5 * h, &self.tmp, &mut self.k3);
        axpy(&mut self.tmp, x, h, &self.k3);
        sys.rhs(t + h, &self.tmp, &mut self.k4);
        for (((xi, a), (b, c)), d) in x
            .iter_mut()
            .zip(&self.k1)
            .zip(self.k2.iter().zip(&self.k3))
            .zip(&self.k4)
        {
            *xi += h / 6.0 * (a + 2.0 * (b + c) + d);
        }
    }

    fn order(&self) -> u32 {
        4
    }
}

/// `out = x + a k`.
fn axpy<const N: usize>(out: &mut [f64; N], x: &[f64; N], a: f64, k: &[f64; N]) {
    for ((o, xi), ki) in out.iter_mut().zip(x).zip(k) {
        *o = xi + a * ki;
    }
}

/// Why an integration stopped early.
#[derive(Clone, Debug, PartialEq)]
pub enum SimError {
    /// A state became NaN or infinite.
    NonFinite {
        /// Index of the state.
        state: usize,
        /// Its name, when the system knows it.
        name: Option<String>,
        /// Time at the end of the failed step.
        t: f64,
    },
    /// The step size is not a positive finite number, or the interval is invalid.
    BadStep {
        /// The step size given.
        h: f64,
    },
}

impl fmt::Display for SimError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SimError::NonFinite { state, name, t } => {
                let n = name.clone().unwrap_or_else(|| format!("#{state}"));
                write!(
                    f,
                    "state `{n}` became non-finite at t = {t} s: the step is too large for \
                     this (stiff?) problem, or the model is unstable here; reduce the step \
                     or use an implicit method"
                )
            }
            SimError::BadStep { h } => write!(
                f,
                "step size {h} is not a positive finite number (or t_end is before t0)"
            ),
        }
    }
}

impl std::error::Error for SimError {}

/// Counts of one integration.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Stats {
    /// Steps taken.
    pub steps: u64,
}

/// Integrates from `(t0, x)` to `t_end` with fixed steps of (at most) `h`, calling
/// `observe(t, x)` at `t0` and after every step. The last step is shortened to land
/// exactly on `t_end`. On a non-finite state it stops with [`SimError::NonFinite`],
/// leaving `x` at the last finite state.
pub fn integrate_fixed<const N: usize, S, M, O>(
    method: &mut M,
    sys: &mut S,
    t0: f64,
    x: &mut [f64; N],
    t_end: f64,
    h: f64,
    mut observe: O,
) -> Result<Stats, SimError>
where
    S: System<N>,
    M: FixedStep<N>,
    O: FnMut(f64, &[f64; N]),
{
    let valid = h.is_finite() && h > 0.0 && t_end.is_finite() && t_end >= t0;
    if !valid {
        return Err(SimError::BadStep { h });
    }
    let n = ((t_end - t0) / h).ceil().max(0.0) as u64;
    let mut stats = Stats::default();
    observe(t0, x);
    let mut t = t0;
    for k in 1..=n {
        let t_next = if k == n { t_end } else { t0 + k as f64 * h };
        let mut y = *x;
        method.step(sys, t, &mut y, t_next - t);
        stats.steps += 1;
        if let Some(i) = y.iter().position(|v| !v.is_finite()) {
            return Err(SimError::NonFinite {
                state: i,
                name: sys.state_name(i).map(str::to_string),
                t: t_next,
            });
        }
        *x = y;
        t = t_next;
        observe(t, x);
    }
    Ok(stats)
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

    #[test]
    fn rk4_matches_exponential() {
        let mut x = [1.0];
        integrate_fixed(
            &mut Rk4::new(),
            &mut Decay,
            0.0,
            &mut x,
            1.0,
            0.01,
            |_, _| {},
        )
        .unwrap();
        assert!((x[0] - (-1.0f64).exp()).abs() < 1e-9);
    }

    #[test]
    fn last_step_lands_on_t_end() {
        let mut last = 0.0;
        let mut x = [1.0];
        let s = integrate_fixed(
            &mut Rk4::new(),
            &mut Decay,
            0.0,
            &mut x,
            0.35,
            0.1,
            |t, _| last = t,
        )
        .unwrap();
        assert_eq!(s.steps, 4);
        assert_eq!(last, 0.35);
    }

    #[test]
    fn bad_step_is_an_error() {
        let mut x = [1.0];
        let r = integrate_fixed(
            &mut Rk4::new(),
            &mut Decay,
            0.0,
            &mut x,
            1.0,
            0.0,
            |_, _| {},
        );
        assert_eq!(r, Err(SimError::BadStep { h: 0.0 }));
    }
}
