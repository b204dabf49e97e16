//! Multiple shooting, Gauss–Newton SQP and the real-time iteration.
//!
//! The nonlinear problem over the horizon is
//!
//! ```text
//! min  Σ_k ½ ‖x_k − x_ref,k‖²_Wx + ½ ‖u_k − u_ref,k‖²_Wu + ½ ‖g_k(x_k, u_k) − g_ref,k‖²_Wg
//!      (+ the soft constraints' slack prices)
//! s.t. x_0 = x̄_0,  x_{k+1} = Φ_k(x_k, u_k),  bounds on x_k, u_k and g_k(x_k, u_k),
//! ```
//!
//! with `Φ_k` the stage's discrete map (the runtime's RK4 with its exact `A_d`, `B_d`)
//! and `g_k` the stage's constraint rows (outputs of the generated model with their exact
//! Jacobians). Each SQP iteration linearises both at the current trajectory and solves
//! the QP in the deviations with the Gauss–Newton Hessian `Jᵀ W J` of the least-squares
//! cost. The real-time iteration splits one such iteration: [`Nmpc::prepare`] (all
//! model evaluations, before the state is measured) and [`Nmpc::feedback`] (the QP from
//! the measured state; its first input is applied at once). [`Nmpc::shift`] moves the
//! trajectory one stage on, the warm start of the next sample.

use alloc::vec;
use alloc::vec::Vec;

use symdyn_runtime::discrete::{Discrete, DiscreteError, InputModel};

use crate::qp::{IpmSettings, Mat, OcpQp, QpError, QpSolver, QpStats, Soft};

/// The model of every stage: the discrete map and the constraint rows. Stage-varying
/// data (a path's curvature, a course's boundaries) is the implementer's, indexed by `k`.
pub trait StageModel<const NX: usize, const NU: usize, const NG: usize> {
    /// `xn = Φ_k(x, u)`, `a = ∂Φ_k/∂x`, `b = ∂Φ_k/∂u`.
    fn dynamics(
        &mut self,
        k: usize,
        x: &[f64; NX],
        u: &[f64; NU],
        xn: &mut [f64; NX],
        a: &mut Mat<NX, NX>,
        b: &mut Mat<NX, NU>,
    ) -> Result<(), DiscreteError>;

    /// The constraint rows `g = g_k(x, u)` and their Jacobians (at the last stage `u` is the
    /// last input and `gu` is not used).
    fn constraints(
        &mut self,
        k: usize,
        x: &[f64; NX],
        u: &[f64; NU],
        g: &mut [f64; NG],
        gx: &mut Mat<NG, NX>,
        gu: &mut Mat<NG, NU>,
    );
}

/// A runtime discrete map is a stage model without constraint rows, the same at every
/// stage.
impl<Mo: InputModel<NX, NU>, const NX: usize, const NU: usize> StageModel<NX, NU, 0>
    for Discrete<Mo, NX, NU>
{
    fn dynamics(
        &mut self,
        k: usize,
        x: &[f64; NX],
        u: &[f64; NU],
        xn: &mut [f64; NX],
        a: &mut Mat<NX, NX>,
        b: &mut Mat<NX, NU>,
    ) -> Result<(), DiscreteError> {
        self.step_with_sensitivities(k as f64 * self.h(), x, u, xn, a, b)
    }

    fn constraints(
        &mut self,
        _: usize,
        _: &[f64; NX],
        _: &[f64; NU],
        _: &mut [f64; 0],
        _: &mut Mat<0, NX>,
        _: &mut Mat<0, NU>,
    ) {
    }
}

/// The least-squares cost of one stage: diagonal weights and references.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StageCost<const NX: usize, const NU: usize, const NG: usize> {
    /// State weights.
    pub wx: [f64; NX],
    /// State reference.
    pub x_ref: [f64; NX],
    /// Input weights (positive: the QP needs a positive definite input Hessian).
    pub wu: [f64; NU],
    /// Input reference.
    pub u_ref: [f64; NU],
    /// Constraint-row weights (least squares on `g_k`, e.g. outputs to track).
    pub wg: [f64; NG],
    /// Constraint-row reference.
    pub g_ref: [f64; NG],
}

impl<const NX: usize, const NU: usize, const NG: usize> Default for StageCost<NX, NU, NG> {
    fn default() -> Self {
        StageCost {
            wx: [0.0; NX],
            x_ref: [0.0; NX],
            wu: [1.0; NU],
            u_ref: [0.0; NU],
            wg: [0.0; NG],
            g_ref: [0.0; NG],
        }
    }
}

/// The bounds of one stage (infinite: none).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StageBounds<const NX: usize, const NU: usize, const NG: usize> {
    /// State lower bounds (not imposed at stage 0).
    pub lbx: [f64; NX],
    /// State upper bounds.
    pub ubx: [f64; NX],
    /// Softness of the state bounds.
    pub soft_x: [Option<Soft>; NX],
    /// Input lower bounds (hard).
    pub lbu: [f64; NU],
    /// Input upper bounds (hard).
    pub ubu: [f64; NU],
    /// Constraint-row lower bounds.
    pub lg: [f64; NG],
    /// Constraint-row upper bounds.
    pub ug: [f64; NG],
    /// Softness of the constraint rows.
    pub soft_g: [Option<Soft>; NG],
}

impl<const NX: usize, const NU: usize, const NG: usize> Default for StageBounds<NX, NU, NG> {
    fn default() -> Self {
        StageBounds {
            lbx: [f64::NEG_INFINITY; NX],
            ubx: [f64::INFINITY; NX],
            soft_x: [None; NX],
            lbu: [f64::NEG_INFINITY; NU],
            ubu: [f64::INFINITY; NU],
            lg: [f64::NEG_INFINITY; NG],
            ug: [f64::INFINITY; NG],
            soft_g: [None; NG],
        }
    }
}

/// Why an NMPC iteration failed. The trajectory is left as it was.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum NmpcError {
    /// A stage's discrete map failed.
    Model {
        /// The stage.
        stage: usize,
        /// Why.
        error: DiscreteError,
    },
    /// A model or constraint value at this stage is not finite.
    NonFinite {
        /// The stage.
        stage: usize,
    },
    /// The QP solver failed.
    Qp(QpError),
    /// [`Nmpc::feedback`] was called without a [`Nmpc::prepare`] since the last one.
    NotPrepared,
    /// [`Nmpc::solve`] took its `max_iter` iterations (none, for `max_iter = 0`) without a
    /// step at most `tol`. Unlike the other errors the trajectory holds the last iterate.
    MaxIterations {
        /// Iterations taken.
        iterations: usize,
        /// The last step's infinity norm (infinite when none was taken).
        step: f64,
    },
}

impl core::fmt::Display for NmpcError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            NmpcError::Model { stage, error } => write!(f, "stage {stage}: {error}"),
            NmpcError::NonFinite { stage } => {
                write!(
                    f,
                    "stage {stage}: the model or a constraint row is not finite"
                )
            }
            NmpcError::Qp(e) => write!(f, "QP: {e}"),
            NmpcError::NotPrepared => f.write_str("feedback without a preparation phase"),
            NmpcError::MaxIterations { iterations, step } => write!(
                f,
                "the SQP did not converge in {iterations} iterations (last step {step:e})"
            ),
        }
    }
}

impl core::error::Error for NmpcError {}

impl From<QpError> for NmpcError {
    fn from(e: QpError) -> Self {
        NmpcError::Qp(e)
    }
}

/// What a converged SQP did.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SqpStats {
    /// SQP iterations.
    pub iterations: usize,
    /// Interior-point iterations of all QPs.
    pub qp_iterations: usize,
    /// The last step's infinity norm.
    pub step: f64,
}

/// A nonlinear MPC over `N` stages of a [`StageModel`]: the trajectory, the stage costs
/// and bounds (public, set them before [`Nmpc::prepare`]), the QP and its solver.
pub struct Nmpc<M, const NX: usize, const NU: usize, const NG: usize> {
    /// The stage model.
    pub model: M,
    /// Stage costs `0..=N` (the last one's input weights are unused).
    pub cost: Vec<StageCost<NX, NU, NG>>,
    /// Stage bounds `0..=N`.
    pub bounds: Vec<StageBounds<NX, NU, NG>>,
    x: Vec<[f64; NX]>,
    u: Vec<[f64; NU]>,
    g: Vec<[f64; NG]>,
    qp: OcpQp<NX, NU, NG>,
    solver: QpSolver<NX, NU, NG>,
    prepared: bool,
    last_qp: QpStats,
}

impl<M: StageModel<NX, NU, NG>, const NX: usize, const NU: usize, const NG: usize>
    Nmpc<M, NX, NU, NG>
{
    /// An NMPC of horizon `n` stages (at least 1), trajectory zero, default costs and no
    /// bounds. Everything it will use is allocated here.
    pub fn new(model: M, n: usize, settings: IpmSettings) -> Self {
        let n = n.max(1);
        Nmpc {
            model,
            cost: vec![StageCost::default(); n + 1],
            bounds: vec![StageBounds::default(); n + 1],
            x: vec![[0.0; NX]; n + 1],
            u: vec![[0.0; NU]; n + 1],
            g: vec![[0.0; NG]; n + 1],
            qp: OcpQp::new(n),
            solver: QpSolver::new(n, settings),
            prepared: false,
            last_qp: QpStats::default(),
        }
    }

    /// The horizon `N`.
    pub fn horizon(&self) -> usize {
        self.x.len() - 1
    }

    /// The predicted states `x_0..=x_N`.
    pub fn states(&self) -> &[[f64; NX]] {
        &self.x
    }

    /// The planned inputs `u_0..u_{N-1}` (and a copy of the last one for stage `N`).
    pub fn inputs(&self) -> &[[f64; NU]] {
        &self.u
    }

    /// The constraint rows at the last linearisation.
    pub fn rows(&self) -> &[[f64; NG]] {
        &self.g
    }

    /// The last QP (built by [`Nmpc::prepare`] and [`Nmpc::feedback`]).
    pub fn qp(&self) -> &OcpQp<NX, NU, NG> {
        &self.qp
    }

    /// The QP solver, with the last solution, multipliers and slacks.
    pub fn qp_solver(&self) -> &QpSolver<NX, NU, NG> {
        &self.solver
    }

    /// What the last QP solve did.
    pub fn qp_stats(&self) -> QpStats {
        self.last_qp
    }

    /// The trajectory rolled out from `x0` with the inputs `u` held at every stage.
    pub fn initialize(&mut self, x0: &[f64; NX], u: &[f64; NU]) -> Result<(), NmpcError> {
        let n = self.horizon();
        let mut x = *x0;
        let mut a = [[0.0; NX]; NX];
        let mut b = [[0.0; NU]; NX];
        for k in 0..=n {
            self.x[k] = x;
            self.u[k] = *u;
            if k < n {
                let mut xn = [0.0; NX];
                self.model
                    .dynamics(k, &x, u, &mut xn, &mut a, &mut b)
                    .map_err(|error| NmpcError::Model { stage: k, error })?;
                x = xn;
            }
        }
        self.prepared = false;
        Ok(())
    }

    /// Sets the trajectory (`x` of `N + 1` states, `u` of `N` inputs); shorter slices
    /// leave the rest as it was.
    pub fn set_trajectory(&mut self, x: &[[f64; NX]], u: &[[f64; NU]]) {
        for (d, s) in self.x.iter_mut().zip(x) {
            *d = *s;
        }
        for (d, s) in self.u.iter_mut().zip(u) {
            *d = *s;
        }
        let n = self.horizon();
        self.u[n] = self.u[n - 1];
        self.prepared = false;
    }

    /// The preparation phase: the model, its sensitivities and the constraint rows along
    /// the current trajectory, into the QP (all but the initial state).
    pub fn prepare(&mut self) -> Result<(), NmpcError> {
        let n = self.horizon();
        self.prepared = false;
        self.u[n] = self.u[n - 1];
        for k in 0..=n {
            let x = self.x[k];
            let u = self.u[k];
            let st = &mut self.qp.stages[k];
            if k < n {
                let mut xn = [0.0; NX];
                self.model
                    .dynamics(k, &x, &u, &mut xn, &mut st.a, &mut st.b)
                    .map_err(|error| NmpcError::Model { stage: k, error })?;
                for i in 0..NX {
                    st.c[i] = xn[i] - self.x[k + 1][i];
                }
                if !finite2(&st.a) || !finite2(&st.b) {
                    return Err(NmpcError::NonFinite { stage: k });
                }
            }
            let mut g = [0.0; NG];
            let mut gx = [[0.0; NX]; NG];
            let mut gu = [[0.0; NU]; NG];
            self.model.constraints(k, &x, &u, &mut g, &mut gx, &mut gu);
            if g.iter().any(|v| !v.is_finite()) || !finite2(&gx) || !finite2(&gu) {
                return Err(NmpcError::NonFinite { stage: k });
            }
            self.g[k] = g;
            let c = &self.cost[k];
            let bd = &self.bounds[k];
            // Gauss–Newton: H = Jᵀ W J, gradient Jᵀ W r.
            st.q = [[0.0; NX]; NX];
            st.s = [[0.0; NX]; NU];
            st.r = [[0.0; NU]; NU];
            for i in 0..NX {
                st.q[i][i] = c.wx[i];
                st.gx[i] = c.wx[i] * (x[i] - c.x_ref[i]);
            }
            for i in 0..NU {
                st.r[i][i] = c.wu[i];
                st.gu[i] = c.wu[i] * (u[i] - c.u_ref[i]);
            }
            for r in 0..NG {
                let w = c.wg[r];
                if w == 0.0 {
                    continue;
                }
                let e = w * (g[r] - c.g_ref[r]);
                for i in 0..NX {
                    st.gx[i] += gx[r][i] * e;
                    for j in 0..NX {
                        st.q[i][j] += w * gx[r][i] * gx[r][j];
                    }
                }
                for i in 0..NU {
                    st.gu[i] += gu[r][i] * e;
                    for j in 0..NX {
                        st.s[i][j] += w * gu[r][i] * gx[r][j];
                    }
                    for j in 0..NU {
                        st.r[i][j] += w * gu[r][i] * gu[r][j];
                    }
                }
            }
            for i in 0..NX {
                st.lbx[i] = bd.lbx[i] - x[i];
                st.ubx[i] = bd.ubx[i] - x[i];
            }
            st.soft_x = bd.soft_x;
            for i in 0..NU {
                st.lbu[i] = bd.lbu[i] - u[i];
                st.ubu[i] = bd.ubu[i] - u[i];
            }
            st.cg = gx;
            st.dg = gu;
            for r in 0..NG {
                st.lg[r] = bd.lg[r] - g[r];
                st.ug[r] = bd.ug[r] - g[r];
            }
            st.soft_g = bd.soft_g;
        }
        self.prepared = true;
        Ok(())
    }

    /// The feedback phase: the QP from the measured state `x0`, the trajectory moved by
    /// its solution; returns the input to apply now. On an error the trajectory is left as
    /// it was.
    pub fn feedback(&mut self, x0: &[f64; NX]) -> Result<[f64; NU], NmpcError> {
        if !self.prepared {
            return Err(NmpcError::NotPrepared);
        }
        for i in 0..NX {
            self.qp.x0[i] = x0[i] - self.x[0][i];
        }
        self.last_qp = self.solver.solve(&self.qp)?;
        let sol = self.solver.solution();
        let n = self.horizon();
        for k in 0..=n {
            for i in 0..NX {
                self.x[k][i] += sol.x[k][i];
            }
            if k < n {
                for i in 0..NU {
                    self.u[k][i] += sol.u[k][i];
                }
            }
        }
        self.x[0] = *x0;
        self.u[n] = self.u[n - 1];
        self.prepared = false;
        Ok(self.u[0])
    }

    /// The largest step of the last feedback (infinity norm over states and inputs).
    pub fn last_step(&self) -> f64 {
        let sol = self.solver.solution();
        let n = self.horizon();
        let mut m: f64 = 0.0;
        for k in 0..=n {
            if k > 0 {
                for v in sol.x[k] {
                    m = m.max(v.abs());
                }
            }
            if k < n {
                for v in sol.u[k] {
                    m = m.max(v.abs());
                }
            }
        }
        m
    }

    /// Moves the trajectory one stage on (the warm start of the next sample): the last
    /// state and input are repeated.
    pub fn shift(&mut self) {
        let n = self.horizon();
        self.x.copy_within(1.., 0);
        self.u.copy_within(1..n, 0);
        self.u[n] = self.u[n - 1];
        self.prepared = false;
    }

    /// Moves the trajectory `stages` stages on (a sample period over a stage length, so
    /// not always whole): whole stages by [`Nmpc::shift`], the rest by linear
    /// interpolation between neighbouring states, in place.
    pub fn advance(&mut self, stages: f64) {
        if !(stages.is_finite() && stages > 0.0) {
            return;
        }
        let n = self.horizon();
        let whole = libm::floor(stages);
        for _ in 0..(whole as usize).min(n) {
            self.shift();
        }
        let frac = stages - whole;
        if frac > 1e-9 {
            // Forward order: x[k + 1] is still the old one when x[k] reads it.
            for k in 0..n {
                for i in 0..NX {
                    self.x[k][i] += frac * (self.x[k + 1][i] - self.x[k][i]);
                }
            }
            self.prepared = false;
        }
    }

    /// Full SQP from `x0`: preparation and feedback repeated until a step's infinity norm
    /// is at most `tol`; [`NmpcError::MaxIterations`] when `max_iter` iterations (or
    /// `max_iter = 0`) do not get there.
    pub fn solve(
        &mut self,
        x0: &[f64; NX],
        max_iter: usize,
        tol: f64,
    ) -> Result<SqpStats, NmpcError> {
        let mut stats = SqpStats::default();
        for it in 1..=max_iter {
            self.prepare()?;
            self.feedback(x0)?;
            stats.iterations = it;
            stats.qp_iterations += self.last_qp.iterations;
            stats.step = self.last_step();
            // `<=` is false for NaN: a NaN step never converges.
            if stats.step <= tol {
                return Ok(stats);
            }
        }
        Err(NmpcError::MaxIterations {
            iterations: stats.iterations,
            step: if stats.iterations == 0 {
                f64::INFINITY
            } else {
                stats.step
            },
        })
    }
}

fn finite2<const R: usize, const C: usize>(m: &Mat<R, C>) -> bool {
    m.iter().all(|r| r.iter().all(|v| v.is_finite()))
}
