//! Discrete-time models: the map `x⁺ = Φ(t, x, u)` of one fixed step `h` with the inputs
//! held (zero-order hold), and its exact sensitivities `A_d = ∂Φ/∂x`, `B_d = ∂Φ/∂u`, for
//! what estimators (EKF) and MPC consume.
//!
//! The sensitivities come from the model's own Jacobians, never from finite differences:
//! explicit Euler `A_d = I + hA`; RK4 by differentiating the four stages (the exact
//! derivative of the RK4 map); backward Euler by the implicit-function theorem at the
//! converged Newton iterate, `A_d = (I − hA(x⁺))⁻¹`, `B_d = (I − hA(x⁺))⁻¹ hB(x⁺)`.
//!
//! Invariants: a fixed amount of work per call (a fixed number of Newton iterations, no
//! step control), no allocation, no panic — a failure (singular Newton matrix, a
//! non-finite state) is a [`DiscreteError`].

use core::fmt;

#[cfg(not(feature = "std"))]
#[allow(unused_imports)]
use crate::float::Float as _;
use crate::linalg::InlineLu as Lu;
use crate::Method;

/// A continuous model with inputs: `dx/dt = f(t, x, u)` and its Jacobians.
pub trait InputModel<const N: usize, const M: usize> {
    /// `dx = f(t, x, u)`.
    fn rhs(&self, t: f64, x: &[f64; N], u: &[f64; M], dx: &mut [f64; N]);
    /// `jac[i][j] = ∂f_i/∂x_j`.
    fn jacobian(&self, t: f64, x: &[f64; N], u: &[f64; M], jac: &mut [[f64; N]; N]);
    /// `b[i][j] = ∂f_i/∂u_j`.
    fn input_jacobian(&self, t: f64, x: &[f64; N], u: &[f64; M], b: &mut [[f64; M]; N]);
}

/// A model whose right-hand side also depends on `K` parameters held over a step, for
/// the parameter sensitivities `∂Φ/∂p` that calibration needs.
pub trait ParamModel<const N: usize, const M: usize, const K: usize>: InputModel<N, M> {
    /// `s[i][j] = ∂f_i/∂p_j`.
    fn param_jacobian(&self, t: f64, x: &[f64; N], u: &[f64; M], s: &mut [[f64; K]; N]);
}

/// The generated `rhs` signature `(t, x, u, p, dx)`.
pub type RhsFn<P, const N: usize, const M: usize> =
    fn(f64, &[f64; N], &[f64; M], &P, &mut [f64; N]);
/// The generated `jacobian` signature.
pub type JacFn<P, const N: usize, const M: usize> =
    fn(f64, &[f64; N], &[f64; M], &P, &mut [[f64; N]; N]);
/// The generated `input_jacobian` signature.
pub type InputJacFn<P, const N: usize, const M: usize> =
    fn(f64, &[f64; N], &[f64; M], &P, &mut [[f64; M]; N]);

/// A generated model bound to its parameters: an [`InputModel`]. Build it with
/// [`generated_model!`](crate::generated_model).
#[derive(Clone, Copy)]
pub struct GeneratedModel<P, const N: usize, const M: usize> {
    /// The parameters.
    pub params: P,
    rhs: RhsFn<P, N, M>,
    jac: JacFn<P, N, M>,
    input_jac: InputJacFn<P, N, M>,
}

impl<P, const N: usize, const M: usize> GeneratedModel<P, N, M> {
    /// Binds the generated functions to `params`.
    pub fn new(
        rhs: RhsFn<P, N, M>,
        jac: JacFn<P, N, M>,
        input_jac: InputJacFn<P, N, M>,
        params: P,
    ) -> Self {
        GeneratedModel {
            params,
            rhs,
            jac,
            input_jac,
        }
    }
}

impl<P, const N: usize, const M: usize> InputModel<N, M> for GeneratedModel<P, N, M> {
    fn rhs(&self, t: f64, x: &[f64; N], u: &[f64; M], dx: &mut [f64; N]) {
        (self.rhs)(t, x, u, &self.params, dx)
    }
    fn jacobian(&self, t: f64, x: &[f64; N], u: &[f64; M], jac: &mut [[f64; N]; N]) {
        (self.jac)(t, x, u, &self.params, jac)
    }
    fn input_jacobian(&self, t: f64, x: &[f64; N], u: &[f64; M], b: &mut [[f64; M]; N]) {
        (self.input_jac)(t, x, u, &self.params, b)
    }
}

/// A generated model module as an [`InputModel`] in one line:
/// `generated_model!(symdyn_models::quarter_car, quarter_car::Params::default())`.
#[macro_export]
macro_rules! generated_model {
    ($($m:ident)::+, $params:expr) => {
        $crate::discrete::GeneratedModel::new(
            $($m)::+::rhs,
            $($m)::+::jacobian,
            $($m)::+::input_jacobian,
            $params,
        )
    };
}

/// The one-step methods that have a discrete map with exact sensitivities.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DiscreteMethod {
    /// Explicit Euler.
    Euler,
    /// Classic RK4.
    Rk4,
    /// Backward Euler with this many full Newton iterations (from `x`), at least 1.
    BackwardEuler {
        /// Newton iterations per step.
        newton_iters: u32,
    },
}

impl DiscreteMethod {
    /// Newton iterations of [`DiscreteMethod::BackwardEuler`] when not told otherwise:
    /// enough for quadratic convergence from the previous state at controller steps.
    pub const NEWTON_ITERS: u32 = 4;

    /// The discrete method of a runtime [`Method`], if it has one.
    pub const fn of(m: Method) -> Option<DiscreteMethod> {
        match m {
            Method::Euler => Some(DiscreteMethod::Euler),
            Method::Rk4 => Some(DiscreteMethod::Rk4),
            Method::BackwardEuler => Some(DiscreteMethod::BackwardEuler {
                newton_iters: Self::NEWTON_ITERS,
            }),
            _ => None,
        }
    }
}

/// Why a discrete step failed or could not be set up.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum DiscreteError {
    /// The step is not a positive finite number.
    BadStep(f64),
    /// Backward Euler was given no Newton iteration.
    NoNewtonIterations,
    /// `I − hA` is singular (or not finite) at the Newton iterate.
    Singular {
        /// Time at the start of the step.
        t: f64,
    },
    /// The new state is not finite.
    NonFinite {
        /// Index of the first non-finite state.
        state: usize,
        /// Time at the start of the step.
        t: f64,
    },
}

impl fmt::Display for DiscreteError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            DiscreteError::BadStep(h) => {
                write!(f, "the step must be a positive number of seconds, got {h}")
            }
            DiscreteError::NoNewtonIterations => {
                f.write_str("backward Euler needs at least one Newton iteration")
            }
            DiscreteError::Singular { t } => write!(
                f,
                "the Newton matrix I - hA is singular in the step from t = {t} s: reduce the step"
            ),
            DiscreteError::NonFinite { state, t } => write!(
                f,
                "state #{state} became non-finite in the step from t = {t} s: reduce the step \
                 or use backward-euler"
            ),
        }
    }
}

impl core::error::Error for DiscreteError {}

/// A model discretised with a fixed step: `Φ` and its sensitivities.
#[derive(Clone, Copy)]
pub struct Discrete<Mo, const N: usize, const M: usize> {
    /// The continuous model.
    pub model: Mo,
    h: f64,
    method: DiscreteMethod,
}

type Mat<const R: usize, const C: usize> = [[f64; C]; R];

fn identity<const N: usize>() -> Mat<N, N> {
    let mut m = [[0.0; N]; N];
    for (i, row) in m.iter_mut().enumerate() {
        row[i] = 1.0;
    }
    m
}

/// `a · b` for an `N×N` `a` and an `N×C` `b`.
fn mul<const N: usize, const C: usize>(a: &Mat<N, N>, b: &Mat<N, C>, out: &mut Mat<N, C>) {
    for i in 0..N {
        let mut row = [0.0; C];
        for k in 0..N {
            let aik = a[i][k];
            if aik != 0.0 {
                for j in 0..C {
                    row[j] += aik * b[k][j];
                }
            }
        }
        out[i] = row;
    }
}

fn check<const N: usize>(x: &[f64; N], t: f64) -> Result<(), DiscreteError> {
    match x.iter().position(|v| !v.is_finite()) {
        Some(state) => Err(DiscreteError::NonFinite { state, t }),
        None => Ok(()),
    }
}

impl<Mo: InputModel<N, M>, const N: usize, const M: usize> Discrete<Mo, N, M> {
    /// `model` stepped by `method` with step `h`.
    pub fn new(model: Mo, method: DiscreteMethod, h: f64) -> Result<Self, DiscreteError> {
        if !(h.is_finite() && h > 0.0) {
            return Err(DiscreteError::BadStep(h));
        }
        if method == (DiscreteMethod::BackwardEuler { newton_iters: 0 }) {
            return Err(DiscreteError::NoNewtonIterations);
        }
        Ok(Discrete { model, h, method })
    }

    /// The step.
    pub fn h(&self) -> f64 {
        self.h
    }

    /// The method.
    pub fn method(&self) -> DiscreteMethod {
        self.method
    }

    /// `x⁺ = Φ(t, x, u)` into `out`.
    pub fn step(
        &self,
        t: f64,
        x: &[f64; N],
        u: &[f64; M],
        out: &mut [f64; N],
    ) -> Result<(), DiscreteError> {
        self.run::<0>(t, x, u, out, None, |_, _, _| {})
    }

    /// `x⁺ = Φ(t, x, u)` into `out`, `A_d = ∂Φ/∂x` into `ad`, `B_d = ∂Φ/∂u` into `bd`.
    pub fn step_with_sensitivities(
        &self,
        t: f64,
        x: &[f64; N],
        u: &[f64; M],
        out: &mut [f64; N],
        ad: &mut Mat<N, N>,
        bd: &mut Mat<N, M>,
    ) -> Result<(), DiscreteError> {
        let held =
            |ts: f64, xs: &[f64; N], b: &mut Mat<N, M>| self.model.input_jacobian(ts, xs, u, b);
        self.run(t, x, u, out, Some((ad, bd)), held)
    }

    /// `x⁺ = Φ(t, x, u; p)` into `out`, `A_d = ∂Φ/∂x` into `ad` and `P_d = ∂Φ/∂p` into
    /// `pd`, the parameters held over the step as the inputs are (so `P_d` is exact in
    /// the way `B_d` is). A trajectory's sensitivity `S = ∂x_k/∂p` then follows
    /// `S⁺ = A_d S + P_d`.
    pub fn step_with_param_sensitivities<const K: usize>(
        &self,
        t: f64,
        x: &[f64; N],
        u: &[f64; M],
        out: &mut [f64; N],
        ad: &mut Mat<N, N>,
        pd: &mut Mat<N, K>,
    ) -> Result<(), DiscreteError>
    where
        Mo: ParamModel<N, M, K>,
    {
        let held =
            |ts: f64, xs: &[f64; N], s: &mut Mat<N, K>| self.model.param_jacobian(ts, xs, u, s);
        self.run(t, x, u, out, Some((ad, pd)), held)
    }

    /// One step; with `sens`, `A_d` and the sensitivity to `C` quantities held over the
    /// step (inputs or parameters) whose ∂f/∂· `held` evaluates.
    fn run<const C: usize>(
        &self,
        t: f64,
        x: &[f64; N],
        u: &[f64; M],
        out: &mut [f64; N],
        sens: Option<(&mut Mat<N, N>, &mut Mat<N, C>)>,
        held: impl Fn(f64, &[f64; N], &mut Mat<N, C>),
    ) -> Result<(), DiscreteError> {
        let h = self.h;
        match self.method {
            DiscreteMethod::Euler => {
                let mut f = [0.0; N];
                self.model.rhs(t, x, u, &mut f);
                for i in 0..N {
                    out[i] = x[i] + h * f[i];
                }
                if let Some((ad, bd)) = sens {
                    self.model.jacobian(t, x, u, ad);
                    held(t, x, bd);
                    for i in 0..N {
                        for j in 0..N {
                            ad[i][j] = f64::from(u8::from(i == j)) + h * ad[i][j];
                        }
                        for j in 0..C {
                            bd[i][j] *= h;
                        }
                    }
                }
            }
            DiscreteMethod::Rk4 => self.rk4(t, x, u, out, sens, held),
            DiscreteMethod::BackwardEuler { newton_iters } => {
                self.backward_euler(t, x, u, newton_iters, out, sens, held)?
            }
        }
        check(out, t)
    }

    /// RK4 with its stages differentiated: `K_s = ∂k_s/∂(x, u)` by the chain rule
    /// through `k_s = f(t_s, x + c_s h k_{s-1}, u)` (`u` standing for whatever `held`
    /// differentiates by).
    fn rk4<const C: usize>(
        &self,
        t: f64,
        x: &[f64; N],
        u: &[f64; M],
        out: &mut [f64; N],
        sens: Option<(&mut Mat<N, N>, &mut Mat<N, C>)>,
        held: impl Fn(f64, &[f64; N], &mut Mat<N, C>),
    ) {
        let h = self.h;
        let c = [0.0, 0.5, 0.5, 1.0];
        let w = [1.0, 2.0, 2.0, 1.0];
        let mut k = [0.0; N];
        let mut xs = *x;
        let mut acc = [0.0; N];
        let want = sens.is_some();
        // ∂k_{s-1}/∂x, ∂k_{s-1}/∂u; the accumulated weighted sums.
        let mut kx = [[0.0; N]; N];
        let mut ku = [[0.0; C]; N];
        let mut sx = [[0.0; N]; N];
        let mut su = [[0.0; C]; N];
        let mut a = [[0.0; N]; N];
        let mut b = [[0.0; C]; N];
        let mut zx = [[0.0; N]; N];
        let mut zu = [[0.0; C]; N];
        for s in 0..4 {
            if s > 0 {
                for i in 0..N {
                    xs[i] = x[i] + c[s] * h * k[i];
                }
            }
            let ts = t + c[s] * h;
            let mut kn = [0.0; N];
            self.model.rhs(ts, &xs, u, &mut kn);
            if want {
                self.model.jacobian(ts, &xs, u, &mut a);
                held(ts, &xs, &mut b);
                // ∂x_s/∂x = I + c h K_{s-1}x, ∂x_s/∂u = c h K_{s-1}u.
                for i in 0..N {
                    for j in 0..N {
                        zx[i][j] = f64::from(u8::from(i == j)) + c[s] * h * kx[i][j];
                    }
                    for j in 0..C {
                        zu[i][j] = c[s] * h * ku[i][j];
                    }
                }
                mul(&a, &zx, &mut kx);
                mul(&a, &zu, &mut ku);
                for i in 0..N {
                    for j in 0..N {
                        sx[i][j] += w[s] * kx[i][j];
                    }
                    for j in 0..C {
                        ku[i][j] += b[i][j];
                        su[i][j] += w[s] * ku[i][j];
                    }
                }
            }
            for i in 0..N {
                acc[i] += w[s] * kn[i];
            }
            k = kn;
        }
        for i in 0..N {
            out[i] = x[i] + h / 6.0 * acc[i];
        }
        if let Some((ad, bd)) = sens {
            for i in 0..N {
                for j in 0..N {
                    ad[i][j] = f64::from(u8::from(i == j)) + h / 6.0 * sx[i][j];
                }
                for j in 0..C {
                    bd[i][j] = h / 6.0 * su[i][j];
                }
            }
        }
    }

    /// Backward Euler: `z = x + h f(t + h, z, u)` by `iters` full Newton iterations from
    /// `z = x`; the sensitivities by the implicit-function theorem at the last iterate.
    #[allow(clippy::too_many_arguments)]
    fn backward_euler<const C: usize>(
        &self,
        t: f64,
        x: &[f64; N],
        u: &[f64; M],
        iters: u32,
        out: &mut [f64; N],
        sens: Option<(&mut Mat<N, N>, &mut Mat<N, C>)>,
        held: impl Fn(f64, &[f64; N], &mut Mat<N, C>),
    ) -> Result<(), DiscreteError> {
        let h = self.h;
        let t1 = t + h;
        let mut z = *x;
        let mut a = [[0.0; N]; N];
        let newton = |a: &Mat<N, N>| -> Result<Lu<f64, N>, DiscreteError> {
            let mut m = identity::<N>();
            for i in 0..N {
                for j in 0..N {
                    m[i][j] -= h * a[i][j];
                }
            }
            Lu::new(m).ok_or(DiscreteError::Singular { t })
        };
        for _ in 0..iters {
            let mut f = [0.0; N];
            self.model.rhs(t1, &z, u, &mut f);
            self.model.jacobian(t1, &z, u, &mut a);
            // G(z) = z − x − h f(z); (I − hA) δ = −G.
            let mut r = [0.0; N];
            for i in 0..N {
                r[i] = x[i] + h * f[i] - z[i];
            }
            newton(&a)?.solve(&mut r);
            for i in 0..N {
                z[i] += r[i];
            }
            check(&z, t)?;
        }
        *out = z;
        if let Some((ad, bd)) = sens {
            self.model.jacobian(t1, &z, u, &mut a);
            let lu = newton(&a)?;
            let mut b = [[0.0; C]; N];
            held(t1, &z, &mut b);
            // Column by column: (I − hA) A_d = I, (I − hA) B_d = hB.
            for j in 0..N {
                let mut col = [0.0; N];
                col[j] = 1.0;
                lu.solve(&mut col);
                for i in 0..N {
                    ad[i][j] = col[i];
                }
            }
            for j in 0..C {
                let mut col = [0.0; N];
                for i in 0..N {
                    col[i] = h * b[i][j];
                }
                lu.solve(&mut col);
                for i in 0..N {
                    bd[i][j] = col[i];
                }
            }
        }
        Ok(())
    }
}

/// `W` copies of a continuous model with inputs evaluated at once, each lane at its own
/// time, state and inputs (`x[i][l]` is state `i` of lane `l`): the generated ensemble
/// functions (`NAME::lanes`) bound to their parameters.
pub trait LaneInputModel<const N: usize, const M: usize, const W: usize> {
    /// `dx[i][l] = f_i(t[l], x[·][l], u[·][l])`.
    fn rhs(&self, t: &[f64; W], x: &[[f64; W]; N], u: &[[f64; W]; M], dx: &mut [[f64; W]; N]);
}

/// The discrete map of [`Discrete`] in `W` lanes at once, each lane with its own time
/// and step: explicit Euler and RK4, the arithmetic of [`Discrete::step`] lane by lane
/// (the same operations in the same order), so each lane's `x⁺` has the bits of the
/// one-lane step whenever the lane functions give the bits of the scalar ones. Backward
/// Euler has no lane form: its Newton iterations and their failures are per lane.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LaneDiscrete {
    method: DiscreteMethod,
}

impl LaneDiscrete {
    /// The lane map of `method`; `None` for backward Euler.
    pub fn new(method: DiscreteMethod) -> Option<Self> {
        matches!(method, DiscreteMethod::Euler | DiscreteMethod::Rk4)
            .then_some(LaneDiscrete { method })
    }

    /// `out = Φ(t, x, u)` with step `h[l]` in lane `l`; per lane, the error
    /// [`Discrete::new`] or [`Discrete::step`] would have given it.
    pub fn step<Mo: LaneInputModel<N, M, W>, const N: usize, const M: usize, const W: usize>(
        &self,
        model: &Mo,
        t: &[f64; W],
        h: &[f64; W],
        x: &[[f64; W]; N],
        u: &[[f64; W]; M],
        out: &mut [[f64; W]; N],
    ) -> [Result<(), DiscreteError>; W] {
        match self.method {
            DiscreteMethod::Euler => {
                let mut f = [[0.0; W]; N];
                model.rhs(t, x, u, &mut f);
                for i in 0..N {
                    for l in 0..W {
                        out[i][l] = x[i][l] + h[l] * f[i][l];
                    }
                }
            }
            _ => {
                let c = [0.0, 0.5, 0.5, 1.0];
                let w = [1.0, 2.0, 2.0, 1.0];
                let mut k = [[0.0; W]; N];
                let mut xs = *x;
                let mut acc = [[0.0; W]; N];
                for s in 0..4 {
                    if s > 0 {
                        for i in 0..N {
                            for l in 0..W {
                                xs[i][l] = x[i][l] + c[s] * h[l] * k[i][l];
                            }
                        }
                    }
                    let ts: [f64; W] = core::array::from_fn(|l| t[l] + c[s] * h[l]);
                    let mut kn = [[0.0; W]; N];
                    model.rhs(&ts, &xs, u, &mut kn);
                    for i in 0..N {
                        for l in 0..W {
                            acc[i][l] += w[s] * kn[i][l];
                        }
                    }
                    k = kn;
                }
                for i in 0..N {
                    for l in 0..W {
                        out[i][l] = x[i][l] + h[l] / 6.0 * acc[i][l];
                    }
                }
            }
        }
        core::array::from_fn(|l| {
            if !(h[l].is_finite() && h[l] > 0.0) {
                return Err(DiscreteError::BadStep(h[l]));
            }
            match (0..N).find(|&i| !out[i][l].is_finite()) {
                Some(state) => Err(DiscreteError::NonFinite { state, t: t[l] }),
                None => Ok(()),
            }
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `dx = A x + B u` with a fixed, non-symmetric `A`.
    struct Linear;

    const A: [[f64; 3]; 3] = [[-1.0, 2.0, 0.0], [-3.0, -0.5, 1.0], [0.5, 0.0, -2.0]];
    const B: [[f64; 1]; 3] = [[1.0], [0.0], [2.0]];

    impl InputModel<3, 1> for Linear {
        fn rhs(&self, _t: f64, x: &[f64; 3], u: &[f64; 1], dx: &mut [f64; 3]) {
            for i in 0..3 {
                dx[i] = (0..3).map(|j| A[i][j] * x[j]).sum::<f64>() + B[i][0] * u[0];
            }
        }
        fn jacobian(&self, _t: f64, _x: &[f64; 3], _u: &[f64; 1], jac: &mut [[f64; 3]; 3]) {
            *jac = A;
        }
        fn input_jacobian(&self, _t: f64, _x: &[f64; 3], _u: &[f64; 1], b: &mut [[f64; 1]; 3]) {
            *b = B;
        }
    }

    /// A nonlinear, time-varying system, one lane and four at once with the same
    /// operations per lane.
    struct Pendulum;

    fn pendulum(t: f64, x: [f64; 2], u: f64) -> [f64; 2] {
        [x[1], -9.81 * x[0].sin() - 0.3 * x[1] + u * (2.0 * t).cos()]
    }

    impl InputModel<2, 1> for Pendulum {
        fn rhs(&self, t: f64, x: &[f64; 2], u: &[f64; 1], dx: &mut [f64; 2]) {
            *dx = pendulum(t, *x, u[0]);
        }
        fn jacobian(&self, _t: f64, _x: &[f64; 2], _u: &[f64; 1], _jac: &mut [[f64; 2]; 2]) {}
        fn input_jacobian(&self, _t: f64, _x: &[f64; 2], _u: &[f64; 1], _b: &mut [[f64; 1]; 2]) {}
    }

    impl LaneInputModel<2, 1, 4> for Pendulum {
        fn rhs(&self, t: &[f64; 4], x: &[[f64; 4]; 2], u: &[[f64; 4]; 1], dx: &mut [[f64; 4]; 2]) {
            for l in 0..4 {
                let d = pendulum(t[l], [x[0][l], x[1][l]], u[0][l]);
                dx[0][l] = d[0];
                dx[1][l] = d[1];
            }
        }
    }

    #[test]
    fn lane_steps_have_the_bits_of_one_lane_steps_and_fail_alone() {
        assert_eq!(
            LaneDiscrete::new(DiscreteMethod::BackwardEuler { newton_iters: 2 }),
            None
        );
        let t = [0.0, 1.3, 7.25, 0.01];
        let h = [0.01, 0.003, 0.1, 0.02];
        let x = [[0.3, -1.2, 2.9, 0.0], [0.0, 4.0, -0.7, 1e-3]];
        let u = [[1.0, -0.5, 0.25, 3.0]];
        for method in [DiscreteMethod::Euler, DiscreteMethod::Rk4] {
            let lanes = LaneDiscrete::new(method).unwrap();
            let mut out = [[0.0; 4]; 2];
            let res = lanes.step(&Pendulum, &t, &h, &x, &u, &mut out);
            for l in 0..4 {
                assert_eq!(res[l], Ok(()));
                let d = Discrete::new(Pendulum, method, h[l]).unwrap();
                let mut one = [0.0; 2];
                d.step(t[l], &[x[0][l], x[1][l]], &[u[0][l]], &mut one)
                    .unwrap();
                assert_eq!(one[0].to_bits(), out[0][l].to_bits(), "{method:?} lane {l}");
                assert_eq!(one[1].to_bits(), out[1][l].to_bits(), "{method:?} lane {l}");
            }
            // A lane with a NaN state and a lane with a bad step fail; the others not.
            let (mut bad_x, mut bad_h) = (x, h);
            bad_x[1][2] = f64::NAN;
            bad_h[0] = 0.0;
            let res = lanes.step(&Pendulum, &t, &bad_h, &bad_x, &u, &mut out);
            assert_eq!(res[0], Err(DiscreteError::BadStep(0.0)));
            assert_eq!(res[1], Ok(()));
            assert!(matches!(res[2], Err(DiscreteError::NonFinite { t, .. }) if t == 7.25));
            assert_eq!(res[3], Ok(()));
        }
    }

    #[test]
    fn rk4_sensitivity_of_a_linear_system_is_the_taylor_polynomial() {
        let h = 0.1;
        let d = Discrete::new(Linear, DiscreteMethod::Rk4, h).unwrap();
        let (mut x1, mut ad, mut bd) = ([0.0; 3], [[0.0; 3]; 3], [[0.0; 1]; 3]);
        d.step_with_sensitivities(0.0, &[0.3, -0.2, 0.1], &[0.5], &mut x1, &mut ad, &mut bd)
            .unwrap();
        // I + hA + (hA)²/2 + (hA)³/6 + (hA)⁴/24, and B_d = h (I + hA/2 + (hA)²/6 + (hA)³/24) B.
        let mut ha = A;
        for row in &mut ha {
            for v in row.iter_mut() {
                *v *= h;
            }
        }
        let (mut p, mut expect, mut bsum) = (identity::<3>(), identity::<3>(), identity::<3>());
        for (k, fact) in [(1, 1.0), (2, 2.0), (3, 6.0), (4, 24.0)] {
            let mut next = [[0.0; 3]; 3];
            mul(&ha, &p, &mut next);
            p = next;
            for i in 0..3 {
                for j in 0..3 {
                    expect[i][j] += p[i][j] / fact;
                    if k < 4 {
                        bsum[i][j] += p[i][j] / (fact * f64::from(k + 1));
                    }
                }
            }
        }
        for i in 0..3 {
            for j in 0..3 {
                assert!(
                    (ad[i][j] - expect[i][j]).abs() < 4.0 * f64::EPSILON,
                    "{i},{j}"
                );
            }
            let b: f64 = (0..3).map(|k| h * bsum[i][k] * B[k][0]).sum();
            assert!((bd[i][0] - b).abs() < 4.0 * f64::EPSILON, "B {i}");
        }
    }

    #[test]
    fn backward_euler_of_a_linear_system_is_the_resolvent() {
        let h = 0.2;
        let d =
            Discrete::new(Linear, DiscreteMethod::BackwardEuler { newton_iters: 1 }, h).unwrap();
        let x = [0.3, -0.2, 0.1];
        let (mut x1, mut ad, mut bd) = ([0.0; 3], [[0.0; 3]; 3], [[0.0; 1]; 3]);
        d.step_with_sensitivities(0.0, &x, &[0.5], &mut x1, &mut ad, &mut bd)
            .unwrap();
        // (I − hA) A_d = I and (I − hA) x⁺ = x + hBu.
        for i in 0..3 {
            for j in 0..3 {
                let v: f64 = (0..3)
                    .map(|k| (f64::from(u8::from(i == k)) - h * A[i][k]) * ad[k][j])
                    .sum();
                assert!((v - f64::from(u8::from(i == j))).abs() < 1e-14);
            }
            let r: f64 = (0..3)
                .map(|k| (f64::from(u8::from(i == k)) - h * A[i][k]) * x1[k])
                .sum();
            assert!((r - x[i] - h * B[i][0] * 0.5).abs() < 1e-14);
        }
    }

    #[test]
    fn bad_setups_are_errors() {
        assert_eq!(
            Discrete::new(Linear, DiscreteMethod::Rk4, 0.0).err(),
            Some(DiscreteError::BadStep(0.0))
        );
        assert_eq!(
            Discrete::new(
                Linear,
                DiscreteMethod::BackwardEuler { newton_iters: 0 },
                0.1
            )
            .err(),
            Some(DiscreteError::NoNewtonIterations)
        );
    }
}
