//! The stage-structured QP of one SQP iteration and its solver: a primal-dual interior-point
//! method (Mehrotra predictor-corrector) whose Newton systems are solved by a Riccati
//! recursion, HPIPM's approach, so one iteration costs O(N (n + m)³) instead of the
//! O(N³ (n + m)³) of a dense KKT factorisation.
//!
//! The problem, over stages `k = 0..=N` with states `x_k ∈ ℝⁿ` and inputs `u_k ∈ ℝᵐ`
//! (`k < N`):
//!
//! ```text
//! min  Σ_k ½ [x;u]ᵀ [Q Sᵀ; S R] [x;u] + qᵀx + rᵀu  +  Σ_soft (½ l2 σ² + l1 σ)
//! s.t. x_0 = x̄_0,   x_{k+1} = A_k x_k + B_k u_k + c_k,
//!      lbx ≤ x_k ≤ ubx (k ≥ 1),  lbu ≤ u_k ≤ ubu,  lg ≤ C_k x_k + D_k u_k ≤ ug,
//! ```
//!
//! where a soft row's sides are relaxed by slacks `σ ≥ 0` priced with the L2 and L1
//! weights of [`Soft`]. An infinite bound is no constraint. Inputs are always hard;
//! states and general rows are soft where the stage says so. The last stage has no
//! inputs (its `B`, `R`, `S`, `r`, `D` and input bounds are unused), and the first stage's
//! state bounds are not imposed (`x_0` is given).
//!
//! Everything is allocated by [`QpSolver::new`]; [`QpSolver::solve`] allocates nothing.

use alloc::vec;
use alloc::vec::Vec;

/// A row-major `R×C` matrix.
pub type Mat<const R: usize, const C: usize> = [[f64; C]; R];

/// The price of violating a soft constraint by `σ ≥ 0`: `½ l2 σ² + l1 σ`. With `l1`
/// above the constraint's multiplier the relaxation is exact (no violation when the
/// hard problem is feasible).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Soft {
    /// Quadratic weight.
    pub l2: f64,
    /// Linear weight.
    pub l1: f64,
}

/// One stage of an [`OcpQp`].
#[derive(Clone, Debug, PartialEq)]
pub struct QpStage<const NX: usize, const NU: usize, const NG: usize> {
    /// `A_k` of `x_{k+1} = A_k x_k + B_k u_k + c_k`.
    pub a: Mat<NX, NX>,
    /// `B_k`.
    pub b: Mat<NX, NU>,
    /// `c_k`.
    pub c: [f64; NX],
    /// State Hessian `Q` (symmetric, positive semidefinite with `R` and `S`).
    pub q: Mat<NX, NX>,
    /// Cross term `S` (`uᵀ S x`).
    pub s: Mat<NU, NX>,
    /// Input Hessian `R` (positive definite).
    pub r: Mat<NU, NU>,
    /// State gradient.
    pub gx: [f64; NX],
    /// Input gradient.
    pub gu: [f64; NU],
    /// State lower bounds (`-inf`: none).
    pub lbx: [f64; NX],
    /// State upper bounds (`inf`: none).
    pub ubx: [f64; NX],
    /// Which state bounds are soft, at what price (`None`: hard).
    pub soft_x: [Option<Soft>; NX],
    /// Input lower bounds.
    pub lbu: [f64; NU],
    /// Input upper bounds.
    pub ubu: [f64; NU],
    /// General rows' state coefficients `C_k`.
    pub cg: Mat<NG, NX>,
    /// General rows' input coefficients `D_k`.
    pub dg: Mat<NG, NU>,
    /// General rows' lower bounds.
    pub lg: [f64; NG],
    /// General rows' upper bounds.
    pub ug: [f64; NG],
    /// Which general rows are soft.
    pub soft_g: [Option<Soft>; NG],
}

impl<const NX: usize, const NU: usize, const NG: usize> Default for QpStage<NX, NU, NG> {
    fn default() -> Self {
        QpStage {
            a: [[0.0; NX]; NX],
            b: [[0.0; NU]; NX],
            c: [0.0; NX],
            q: [[0.0; NX]; NX],
            s: [[0.0; NX]; NU],
            r: [[0.0; NU]; NU],
            gx: [0.0; NX],
            gu: [0.0; NU],
            lbx: [f64::NEG_INFINITY; NX],
            ubx: [f64::INFINITY; NX],
            soft_x: [None; NX],
            lbu: [f64::NEG_INFINITY; NU],
            ubu: [f64::INFINITY; NU],
            cg: [[0.0; NX]; NG],
            dg: [[0.0; NU]; NG],
            lg: [f64::NEG_INFINITY; NG],
            ug: [f64::INFINITY; NG],
            soft_g: [None; NG],
        }
    }
}

/// A stage-structured QP: the initial state and `N + 1` stages.
#[derive(Clone, Debug, PartialEq)]
pub struct OcpQp<const NX: usize, const NU: usize, const NG: usize> {
    /// The initial state `x̄_0`.
    pub x0: [f64; NX],
    /// Stages `0..=N`.
    pub stages: Vec<QpStage<NX, NU, NG>>,
}

impl<const NX: usize, const NU: usize, const NG: usize> OcpQp<NX, NU, NG> {
    /// A QP of `n` stages (plus the terminal one), all zero and unconstrained.
    pub fn new(n: usize) -> Self {
        OcpQp {
            x0: [0.0; NX],
            stages: vec![QpStage::default(); n + 1],
        }
    }

    /// The number of stages `N` (inputs `u_0..u_{N-1}`).
    pub fn horizon(&self) -> usize {
        self.stages.len() - 1
    }

    /// The row of constraint `j` (states, then inputs, then general rows) at stage `k`:
    /// its coefficients, bounds and softness; `None` for rows a stage does not impose.
    pub fn row(&self, k: usize, j: usize) -> Option<Row<'_, NX, NU>> {
        let st = &self.stages[k];
        let last = k == self.horizon();
        if j < NX {
            (k > 0).then(|| Row {
                kind: RowKind::State(j),
                lower: st.lbx[j],
                upper: st.ubx[j],
                soft: st.soft_x[j],
            })
        } else if j < NX + NU {
            let i = j - NX;
            (!last).then(|| Row {
                kind: RowKind::Input(i),
                lower: st.lbu[i],
                upper: st.ubu[i],
                soft: None,
            })
        } else {
            let i = j - NX - NU;
            Some(Row {
                kind: RowKind::General(&st.cg[i], (!last).then_some(&st.dg[i])),
                lower: st.lg[i],
                upper: st.ug[i],
                soft: st.soft_g[i],
            })
        }
    }
}

/// What a constraint row constrains.
#[derive(Clone, Copy, Debug)]
pub enum RowKind<'a, const NX: usize, const NU: usize> {
    /// One state.
    State(usize),
    /// One input.
    Input(usize),
    /// `cᵀx + dᵀu` (no `d` at the last stage).
    General(&'a [f64; NX], Option<&'a [f64; NU]>),
}

/// One constraint row of a stage.
#[derive(Clone, Copy, Debug)]
pub struct Row<'a, const NX: usize, const NU: usize> {
    /// What it constrains.
    pub kind: RowKind<'a, NX, NU>,
    /// Lower bound (`-inf`: none).
    pub lower: f64,
    /// Upper bound (`inf`: none).
    pub upper: f64,
    /// Its price when soft.
    pub soft: Option<Soft>,
}

impl<const NX: usize, const NU: usize> Row<'_, NX, NU> {
    /// The row's value at `(x, u)`.
    pub fn value(&self, x: &[f64; NX], u: &[f64; NU]) -> f64 {
        match self.kind {
            RowKind::State(i) => x[i],
            RowKind::Input(i) => u[i],
            RowKind::General(c, d) => {
                let mut v = dot(c, x);
                if let Some(d) = d {
                    v += dot(d, u);
                }
                v
            }
        }
    }

    /// Adds `w ∇v ∇vᵀ` to the stage Hessian blocks.
    fn add_outer(&self, w: f64, q: &mut Mat<NX, NX>, s: &mut Mat<NU, NX>, r: &mut Mat<NU, NU>) {
        match self.kind {
            RowKind::State(i) => q[i][i] += w,
            RowKind::Input(i) => r[i][i] += w,
            RowKind::General(c, d) => {
                for i in 0..NX {
                    let wc = w * c[i];
                    if wc != 0.0 {
                        for j in 0..NX {
                            q[i][j] += wc * c[j];
                        }
                    }
                }
                if let Some(d) = d {
                    for i in 0..NU {
                        let wd = w * d[i];
                        for j in 0..NX {
                            s[i][j] += wd * c[j];
                        }
                        for j in 0..NU {
                            r[i][j] += wd * d[j];
                        }
                    }
                }
            }
        }
    }

    /// Adds `w ∇v` to the stage gradient.
    fn add_grad(&self, w: f64, gx: &mut [f64; NX], gu: &mut [f64; NU]) {
        match self.kind {
            RowKind::State(i) => gx[i] += w,
            RowKind::Input(i) => gu[i] += w,
            RowKind::General(c, d) => {
                for i in 0..NX {
                    gx[i] += w * c[i];
                }
                if let Some(d) = d {
                    for i in 0..NU {
                        gu[i] += w * d[i];
                    }
                }
            }
        }
    }
}

fn dot<const N: usize>(a: &[f64; N], b: &[f64; N]) -> f64 {
    let mut s = 0.0;
    for i in 0..N {
        s += a[i] * b[i];
    }
    s
}

/// Settings of the interior-point method.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IpmSettings {
    /// Iteration limit.
    pub max_iter: usize,
    /// Stationarity and feasibility tolerance (infinity norm).
    pub tol_res: f64,
    /// Complementarity tolerance (the largest product `λ t`).
    pub tol_comp: f64,
    /// Fraction of the distance to the boundary a step may go.
    pub tau: f64,
    /// At the iteration limit, or when rounding stops the iteration near a degenerate
    /// solution, an iterate whose residual and complementarity are both below this is
    /// returned as the solution (not converged, see [`QpStats::converged`]) instead of an
    /// error: what a real-time loop wants from a QP that stalls at its optimum.
    pub accept: f64,
}

impl Default for IpmSettings {
    fn default() -> Self {
        IpmSettings {
            max_iter: 50,
            tol_res: 1e-9,
            tol_comp: 1e-9,
            tau: 0.995,
            accept: 1e-6,
        }
    }
}

/// Why a QP solve failed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum QpError {
    /// A reduced input Hessian `R + Bᵀ P B` was not positive definite at this stage.
    NotPositiveDefinite {
        /// The stage.
        stage: usize,
    },
    /// The iteration limit was reached before the tolerances.
    MaxIterations {
        /// Residual infinity norm at the end.
        residual: f64,
    },
    /// A value became non-finite.
    NonFinite,
    /// The QP does not have the horizon the solver was made for.
    Horizon {
        /// The solver's.
        expected: usize,
        /// The QP's.
        got: usize,
    },
    /// A lower bound exceeds its upper bound.
    Bounds {
        /// The stage.
        stage: usize,
        /// The row (states, inputs, general rows).
        row: usize,
    },
}

impl core::fmt::Display for QpError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            QpError::NotPositiveDefinite { stage } => write!(
                f,
                "the reduced input Hessian is not positive definite at stage {stage}: give every input a positive weight"
            ),
            QpError::MaxIterations { residual } => write!(
                f,
                "the interior-point method stopped at its iteration limit (residual {residual:.3e})"
            ),
            QpError::NonFinite => f.write_str("the QP solve produced a non-finite value"),
            QpError::Horizon { expected, got } => {
                write!(f, "the QP has {got} stages, the solver was made for {expected}")
            }
            QpError::Bounds { stage, row } => {
                write!(f, "row {row} of stage {stage} has a lower bound above its upper bound")
            }
        }
    }
}

impl core::error::Error for QpError {}

/// What one solve did.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct QpStats {
    /// Interior-point iterations.
    pub iterations: usize,
    /// Residual infinity norm at the end (stationarity, dynamics, inequalities).
    pub residual: f64,
    /// Mean complementarity at the end.
    pub mu: f64,
    /// Largest complementarity product at the end.
    pub comp_max: f64,
    /// Whether the tolerances were met (false: accepted at the iteration limit).
    pub converged: bool,
}

/// The interior-point variables of one side of one row.
#[derive(Clone, Copy, Debug, Default)]
struct Side {
    /// Whether this side bounds anything.
    on: bool,
    /// +1 for a lower bound, -1 for an upper one.
    sgn: f64,
    /// The bound.
    bound: f64,
    /// Soft weights (0, 0 for hard).
    l2: f64,
    l1: f64,
    soft: bool,
    /// Inequality slack `t = sgn (v - bound) + σ ≥ 0` and its multiplier.
    t: f64,
    lam: f64,
    /// The soft slack `σ ≥ 0` and its multiplier.
    sig: f64,
    lsig: f64,
    /// Residuals: primal `sgn (v - bound) + σ - t`, stationarity in σ.
    rp: f64,
    rs: f64,
    /// Newton step.
    dt: f64,
    dlam: f64,
    dsig: f64,
    dlsig: f64,
    /// Condensed weight and the pieces of the σ elimination.
    d: f64,
    ds: f64,
    zeta: f64,
}

/// A primal-dual solution of an [`OcpQp`].
#[derive(Clone, Debug, PartialEq)]
pub struct QpSolution<const NX: usize, const NU: usize> {
    /// States `x_0..=x_N`.
    pub x: Vec<[f64; NX]>,
    /// Inputs `u_0..u_{N-1}` (one more, unused, for the terminal stage).
    pub u: Vec<[f64; NU]>,
    /// Multipliers of the dynamics `x_{k+1} = ...`, `pi[k + 1]` for the step from `k`
    /// (`pi[0]` is unused).
    pub pi: Vec<[f64; NX]>,
}

impl<const NX: usize, const NU: usize> QpSolution<NX, NU> {
    /// `self = other` for a solution of the same horizon, in place (a derived
    /// `clone_from` would allocate).
    fn copy_from(&mut self, other: &Self) {
        self.x.copy_from_slice(&other.x);
        self.u.copy_from_slice(&other.u);
        self.pi.copy_from_slice(&other.pi);
    }
}

/// The Riccati interior-point solver of [`OcpQp`]s of one horizon and size; every
/// workspace is allocated here.
#[derive(Clone, Debug)]
pub struct QpSolver<const NX: usize, const NU: usize, const NG: usize> {
    n: usize,
    /// Settings.
    pub settings: IpmSettings,
    sol: QpSolution<NX, NU>,
    sides: Vec<[Side; 2]>,
    // The rows with a bound (indices into `sides`), stage by stage: `stage_rows[k]..
    // stage_rows[k + 1]` are stage k's. Capacity for every row, so filling never
    // allocates.
    active: Vec<usize>,
    stage_rows: Vec<usize>,
    // Newton direction.
    dx: Vec<[f64; NX]>,
    du: Vec<[f64; NU]>,
    dpi: Vec<[f64; NX]>,
    // Residuals of stationarity and dynamics.
    rx: Vec<[f64; NX]>,
    ru: Vec<[f64; NU]>,
    req: Vec<[f64; NX]>,
    // The condensed gradients (right-hand side of the Newton system).
    qt: Vec<[f64; NX]>,
    rt: Vec<[f64; NU]>,
    fac: Factor<NX, NU>,
    // Iterative refinement: the residual of the condensed Newton system and the correction.
    ex: Vec<[f64; NX]>,
    eu: Vec<[f64; NU]>,
    eeq: Vec<[f64; NX]>,
    cx: Vec<[f64; NX]>,
    cu: Vec<[f64; NU]>,
    cpi: Vec<[f64; NX]>,
    stats: QpStats,
    // The best acceptable iterate so far.
    best_sol: QpSolution<NX, NU>,
    best_sides: Vec<[Side; 2]>,
    best_stats: QpStats,
}

/// Per stage: a state vector, an input vector and a second state vector.
type Stagewise<'a, const NX: usize, const NU: usize> =
    (&'a [[f64; NX]], &'a [[f64; NU]], &'a [[f64; NX]]);

/// The Riccati factorisation of one Newton system: the condensed Hessian blocks, `P_k`,
/// the Cholesky factor of `R̄_k`, `S̄_k`, and the vector pass's `p_k` and feed-forward.
#[derive(Clone, Debug)]
struct Factor<const NX: usize, const NU: usize> {
    qc: Vec<Mat<NX, NX>>,
    sc: Vec<Mat<NU, NX>>,
    rc: Vec<Mat<NU, NU>>,
    p: Vec<Mat<NX, NX>>,
    lr: Vec<Mat<NU, NU>>,
    sbar: Vec<Mat<NU, NX>>,
    pv: Vec<[f64; NX]>,
    kf: Vec<[f64; NU]>,
}

impl<const NX: usize, const NU: usize> Factor<NX, NU> {
    fn new(m: usize) -> Self {
        Factor {
            qc: vec![[[0.0; NX]; NX]; m],
            sc: vec![[[0.0; NX]; NU]; m],
            rc: vec![[[0.0; NU]; NU]; m],
            p: vec![[[0.0; NX]; NX]; m],
            lr: vec![[[0.0; NU]; NU]; m],
            sbar: vec![[[0.0; NX]; NU]; m],
            pv: vec![[0.0; NX]; m],
            kf: vec![[0.0; NU]; m],
        }
    }

    /// Solves the condensed Newton system `min ½ Δzᵀ H̃ Δz + (qt, rt)ᵀ Δz` subject to
    /// `Δx_{k+1} = A Δx_k + B Δu_k + req_k`, `Δx_0 = 0`, into `(dx, du, dpi)`.
    #[allow(clippy::too_many_arguments)]
    fn solve<const NG: usize>(
        &mut self,
        qp: &OcpQp<NX, NU, NG>,
        qt: &[[f64; NX]],
        rt: &[[f64; NU]],
        req: &[[f64; NX]],
        dx: &mut [[f64; NX]],
        du: &mut [[f64; NU]],
        dpi: &mut [[f64; NX]],
    ) {
        let n = qp.horizon();
        // Backward vector pass.
        self.pv[n] = qt[n];
        for k in (0..n).rev() {
            let st = &qp.stages[k];
            let pn = &self.p[k + 1];
            let mut h = self.pv[k + 1];
            for i in 0..NX {
                for j in 0..NX {
                    h[i] += pn[i][j] * req[k][j];
                }
            }
            let mut sb = rt[k];
            let mut qb = qt[k];
            for l in 0..NX {
                for i in 0..NU {
                    sb[i] += st.b[l][i] * h[l];
                }
                for i in 0..NX {
                    qb[i] += st.a[l][i] * h[l];
                }
            }
            // kf = -R̄⁻¹ s̄.
            let lr = &self.lr[k];
            let mut kf = sb;
            forward(lr, &mut kf);
            backward(lr, &mut kf);
            for v in kf.iter_mut() {
                *v = -*v;
            }
            self.kf[k] = kf;
            // p_k = q̄ + S̄ᵀ kf.
            let sbar = &self.sbar[k];
            for i in 0..NX {
                for m in 0..NU {
                    qb[i] += sbar[m][i] * kf[m];
                }
            }
            self.pv[k] = qb;
        }
        // Forward pass: Δu = -R̄⁻¹(S̄ Δx + s̄) = K Δx + kf.
        dx[0] = [0.0; NX];
        for k in 0..n {
            let st = &qp.stages[k];
            let x = dx[k];
            let mut t = [0.0; NU];
            let sbar = &self.sbar[k];
            for m in 0..NU {
                for j in 0..NX {
                    t[m] += sbar[m][j] * x[j];
                }
            }
            let lr = &self.lr[k];
            forward(lr, &mut t);
            backward(lr, &mut t);
            let mut u = self.kf[k];
            for m in 0..NU {
                u[m] -= t[m];
            }
            du[k] = u;
            let mut xn = req[k];
            for i in 0..NX {
                for j in 0..NX {
                    xn[i] += st.a[i][j] * x[j];
                }
                for j in 0..NU {
                    xn[i] += st.b[i][j] * u[j];
                }
            }
            dx[k + 1] = xn;
            let pn = &self.p[k + 1];
            let mut dp = self.pv[k + 1];
            for i in 0..NX {
                for j in 0..NX {
                    dp[i] += pn[i][j] * xn[j];
                }
            }
            dpi[k + 1] = dp;
        }
        du[n] = [0.0; NU];
    }

    /// The residual of `(dx, du, dpi)` in the condensed Newton system (stationarity and
    /// dynamics), into `(ex, eu, eeq)`; returns its infinity norm.
    #[allow(clippy::too_many_arguments)]
    fn residual<const NG: usize>(
        &self,
        qp: &OcpQp<NX, NU, NG>,
        (qt, rt, req): Stagewise<'_, NX, NU>,
        (dx, du, dpi): Stagewise<'_, NX, NU>,
        ex: &mut [[f64; NX]],
        eu: &mut [[f64; NU]],
        eeq: &mut [[f64; NX]],
    ) -> f64 {
        let n = qp.horizon();
        let mut worst: f64 = 0.0;
        for k in 0..=n {
            let st = &qp.stages[k];
            let (q, s, r) = (&self.qc[k], &self.sc[k], &self.rc[k]);
            let mut gx = qt[k];
            let mut gu = rt[k];
            for i in 0..NX {
                for j in 0..NX {
                    gx[i] += q[i][j] * dx[k][j];
                }
            }
            if k < n {
                for i in 0..NU {
                    for j in 0..NX {
                        gu[i] += s[i][j] * dx[k][j];
                        gx[j] += s[i][j] * du[k][i];
                    }
                    for j in 0..NU {
                        gu[i] += r[i][j] * du[k][j];
                    }
                }
                let mut e = req[k];
                for i in 0..NX {
                    for j in 0..NX {
                        gx[j] += st.a[i][j] * dpi[k + 1][i];
                        e[i] += st.a[i][j] * dx[k][j];
                    }
                    for j in 0..NU {
                        gu[j] += st.b[i][j] * dpi[k + 1][i];
                        e[i] += st.b[i][j] * du[k][j];
                    }
                    e[i] -= dx[k + 1][i];
                    worst = worst.max(e[i].abs());
                }
                eeq[k] = e;
                for v in gu {
                    worst = worst.max(v.abs());
                }
            } else {
                gu = [0.0; NU];
            }
            if k > 0 {
                for i in 0..NX {
                    gx[i] -= dpi[k][i];
                    worst = worst.max(gx[i].abs());
                }
            } else {
                gx = [0.0; NX];
            }
            ex[k] = gx;
            eu[k] = gu;
        }
        worst
    }
}

impl<const NX: usize, const NU: usize, const NG: usize> QpSolver<NX, NU, NG> {
    const NR: usize = NX + NU + NG;

    /// A solver for QPs of horizon `n`.
    pub fn new(n: usize, settings: IpmSettings) -> Self {
        let m = n + 1;
        QpSolver {
            n,
            settings,
            sol: QpSolution {
                x: vec![[0.0; NX]; m],
                u: vec![[0.0; NU]; m],
                pi: vec![[0.0; NX]; m],
            },
            sides: vec![[Side::default(); 2]; m * Self::NR],
            active: Vec::with_capacity(m * Self::NR),
            stage_rows: vec![0; m + 1],
            dx: vec![[0.0; NX]; m],
            du: vec![[0.0; NU]; m],
            dpi: vec![[0.0; NX]; m],
            rx: vec![[0.0; NX]; m],
            ru: vec![[0.0; NU]; m],
            req: vec![[0.0; NX]; m],
            qt: vec![[0.0; NX]; m],
            rt: vec![[0.0; NU]; m],
            fac: Factor::new(m),
            ex: vec![[0.0; NX]; m],
            eu: vec![[0.0; NU]; m],
            eeq: vec![[0.0; NX]; m],
            cx: vec![[0.0; NX]; m],
            cu: vec![[0.0; NU]; m],
            cpi: vec![[0.0; NX]; m],
            stats: QpStats::default(),
            best_sol: QpSolution {
                x: vec![[0.0; NX]; m],
                u: vec![[0.0; NU]; m],
                pi: vec![[0.0; NX]; m],
            },
            best_sides: vec![[Side::default(); 2]; m * Self::NR],
            best_stats: QpStats::default(),
        }
    }

    /// The horizon the solver was made for.
    pub fn horizon(&self) -> usize {
        self.n
    }

    /// The last solution.
    pub fn solution(&self) -> &QpSolution<NX, NU> {
        &self.sol
    }

    /// What the last solve did.
    pub fn stats(&self) -> QpStats {
        self.stats
    }

    /// The multipliers of row `j` at stage `k` of the last solve: `(lower, upper)`, zero
    /// for a side without a bound. With them, `∇L = Hz + g + (dynamics) - Σ (λ_l - λ_u) ∇v`.
    pub fn multipliers(&self, k: usize, j: usize) -> (f64, f64) {
        let s = &self.sides[k * Self::NR + j];
        (
            if s[0].on { s[0].lam } else { 0.0 },
            if s[1].on { s[1].lam } else { 0.0 },
        )
    }

    /// The soft slacks of row `j` at stage `k`: `(lower, upper)`.
    pub fn slacks(&self, k: usize, j: usize) -> (f64, f64) {
        let s = &self.sides[k * Self::NR + j];
        (
            if s[0].on && s[0].soft { s[0].sig } else { 0.0 },
            if s[1].on && s[1].soft { s[1].sig } else { 0.0 },
        )
    }

    /// The largest soft slack of the last solve.
    pub fn slack_max(&self) -> f64 {
        let mut m: f64 = 0.0;
        for &g in &self.active {
            for s in &self.sides[g] {
                if s.on && s.soft {
                    m = m.max(s.sig);
                }
            }
        }
        m
    }

    /// Solves `qp`; the solution is [`Self::solution`].
    pub fn solve(&mut self, qp: &OcpQp<NX, NU, NG>) -> Result<QpStats, QpError> {
        if qp.horizon() != self.n {
            return Err(QpError::Horizon {
                expected: self.n,
                got: qp.horizon(),
            });
        }
        self.init(qp)?;
        let st = self.settings;
        let mut stats = QpStats::default();
        let mut failure = None;
        let mut best = f64::INFINITY;
        let mut since_best = 0;
        for it in 0..=st.max_iter {
            let (res, mu, comp_max) = self.residuals(qp);
            stats = QpStats {
                iterations: it,
                residual: res,
                mu,
                comp_max,
                converged: res <= st.tol_res && comp_max <= st.tol_comp,
            };
            if !(res.is_finite() && mu.is_finite()) {
                break;
            }
            if stats.converged {
                self.stats = stats;
                return Ok(stats);
            }
            // Near a degenerate solution rounding can make later iterates worse: the best
            // one good enough to accept is kept. When rounding holds the residual within
            // ten times the tolerance for a few iterations, more iterations do not help.
            let merit = res.max(comp_max);
            if merit <= st.accept && merit < best {
                best = merit;
                since_best = 0;
                self.best_sol.copy_from(&self.sol);
                self.best_sides.copy_from_slice(&self.sides);
                self.best_stats = stats;
            } else {
                since_best += 1;
            }
            if best <= 10.0 * st.tol_res && since_best >= STALL {
                break;
            }
            if it == st.max_iter {
                break;
            }
            // Predictor: the affine direction (target complementarity 0).
            if let Err(e) = self.factorize(qp) {
                // Rounding near a degenerate solution (a side active with a zero
                // multiplier): the iterate so far may be good enough.
                failure = Some(e);
                break;
            }
            self.direction(qp, 0.0, false);
            let alpha_aff = self.max_step(1.0);
            let m = self.n_comp();
            let mu_aff = if m == 0 {
                0.0
            } else {
                self.comp_after(alpha_aff) / m as f64
            };
            let sigma = if mu > 0.0 {
                let r = (mu_aff / mu).min(1.0);
                r * r * r
            } else {
                0.0
            };
            // Corrector with centring, on the same factorisation. The target stays near
            // the tolerance: complementarity far below it only makes the barrier weights,
            // and the rounding in the Riccati recursion, larger.
            self.direction(qp, (sigma * mu).max(0.1 * st.tol_comp), true);
            let alpha = self.max_step(st.tau);
            if !alpha.is_finite() {
                failure = Some(QpError::NonFinite);
                break;
            }
            self.update(alpha);
        }
        let (res, mu, comp_max) = self.residuals(qp);
        stats.residual = res;
        stats.mu = mu;
        stats.comp_max = comp_max;
        if res.max(comp_max) > best {
            self.sol.copy_from(&self.best_sol);
            self.sides.copy_from_slice(&self.best_sides);
            stats = QpStats {
                iterations: stats.iterations,
                ..self.best_stats
            };
        }
        self.stats = stats;
        if stats.residual <= st.accept && stats.comp_max <= st.accept {
            return Ok(stats);
        }
        if !stats.residual.is_finite() {
            return Err(QpError::NonFinite);
        }
        Err(failure.unwrap_or(QpError::MaxIterations {
            residual: stats.residual,
        }))
    }

    fn n_comp(&self) -> usize {
        let mut m = 0;
        for &g in &self.active {
            for s in &self.sides[g] {
                if s.on {
                    m += 1 + usize::from(s.soft);
                }
            }
        }
        m
    }

    /// Sets up the sides and a strictly interior starting point.
    fn init(&mut self, qp: &OcpQp<NX, NU, NG>) -> Result<(), QpError> {
        let n = self.n;
        self.active.clear();
        for k in 0..=n {
            self.stage_rows[k] = self.active.len();
            self.sol.x[k] = if k == 0 { qp.x0 } else { [0.0; NX] };
            self.sol.u[k] = [0.0; NU];
            self.sol.pi[k] = [0.0; NX];
            for j in 0..Self::NR {
                let sides = &mut self.sides[k * Self::NR + j];
                *sides = [Side::default(); 2];
                let Some(row) = qp.row(k, j) else { continue };
                if row.lower > row.upper {
                    return Err(QpError::Bounds { stage: k, row: j });
                }
                let v = row.value(&self.sol.x[k], &self.sol.u[k]);
                for (side, (sgn, bound)) in
                    sides.iter_mut().zip([(1.0, row.lower), (-1.0, row.upper)])
                {
                    if !bound.is_finite() {
                        continue;
                    }
                    let (l2, l1) = row.soft.map_or((0.0, 0.0), |s| (s.l2, s.l1));
                    let soft = row.soft.is_some();
                    let sig = if soft { 1.0 } else { 0.0 };
                    let a = sgn * (v - bound) + sig;
                    *side = Side {
                        on: true,
                        sgn,
                        bound,
                        l2,
                        l1,
                        soft,
                        t: a.max(1.0),
                        lam: 1.0,
                        sig,
                        lsig: if soft { 1.0 } else { 0.0 },
                        ..Side::default()
                    };
                }
                if sides[0].on || sides[1].on {
                    self.active.push(k * Self::NR + j);
                }
            }
        }
        self.stage_rows[n + 1] = self.active.len();
        Ok(())
    }

    /// All residuals at the current iterate; returns (infinity norm, mean and largest
    /// complementarity product).
    fn residuals(&mut self, qp: &OcpQp<NX, NU, NG>) -> (f64, f64, f64) {
        let n = self.n;
        let mut res: f64 = 0.0;
        let mut comp = 0.0;
        let mut comp_max: f64 = 0.0;
        let mut m = 0usize;
        for k in 0..=n {
            let st = &qp.stages[k];
            let x = self.sol.x[k];
            let u = self.sol.u[k];
            let last = k == n;
            // Stationarity: H z + g + dynamics duals - Σ λ sgn ∇v.
            let mut rx = st.gx;
            let mut ru = [0.0; NU];
            for i in 0..NX {
                for j in 0..NX {
                    rx[i] += st.q[i][j] * x[j];
                }
            }
            if !last {
                ru = st.gu;
                for i in 0..NU {
                    for j in 0..NX {
                        ru[i] += st.s[i][j] * x[j];
                        rx[j] += st.s[i][j] * u[i];
                    }
                    for j in 0..NU {
                        ru[i] += st.r[i][j] * u[j];
                    }
                }
                let pin = &self.sol.pi[k + 1];
                for i in 0..NX {
                    for j in 0..NX {
                        rx[j] += st.a[i][j] * pin[i];
                    }
                    for j in 0..NU {
                        ru[j] += st.b[i][j] * pin[i];
                    }
                }
                // Dynamics.
                let mut e = st.c;
                for i in 0..NX {
                    for j in 0..NX {
                        e[i] += st.a[i][j] * x[j];
                    }
                    for j in 0..NU {
                        e[i] += st.b[i][j] * u[j];
                    }
                    e[i] -= self.sol.x[k + 1][i];
                    res = res.max(e[i].abs());
                }
                self.req[k] = e;
            }
            if k > 0 {
                for i in 0..NX {
                    rx[i] -= self.sol.pi[k][i];
                }
            }
            for &g in &self.active[self.stage_rows[k]..self.stage_rows[k + 1]] {
                let j = g - k * Self::NR;
                let Some(row) = qp.row(k, j) else { continue };
                let v = row.value(&x, &u);
                for s in self.sides[g].iter_mut() {
                    if !s.on {
                        continue;
                    }
                    row.add_grad(-s.lam * s.sgn, &mut rx, &mut ru);
                    s.rp = s.sgn * (v - s.bound) + s.sig - s.t;
                    res = res.max(s.rp.abs());
                    comp += s.lam * s.t;
                    comp_max = comp_max.max(s.lam * s.t);
                    m += 1;
                    if s.soft {
                        s.rs = s.l2 * s.sig + s.l1 - s.lam - s.lsig;
                        res = res.max(s.rs.abs());
                        comp += s.lsig * s.sig;
                        comp_max = comp_max.max(s.lsig * s.sig);
                        m += 1;
                    }
                }
            }
            if k > 0 {
                for v in rx {
                    res = res.max(v.abs());
                }
            }
            if !last {
                for v in ru {
                    res = res.max(v.abs());
                }
            }
            self.rx[k] = rx;
            self.ru[k] = ru;
        }
        (res, if m == 0 { 0.0 } else { comp / m as f64 }, comp_max)
    }

    /// The Riccati factorisation of the condensed Newton system at the current iterate.
    fn factorize(&mut self, qp: &OcpQp<NX, NU, NG>) -> Result<(), QpError> {
        let n = self.n;
        for k in (0..=n).rev() {
            let st = &qp.stages[k];
            let mut q = st.q;
            let mut s = st.s;
            let mut r = st.r;
            for &g in &self.active[self.stage_rows[k]..self.stage_rows[k + 1]] {
                let j = g - k * Self::NR;
                let Some(row) = qp.row(k, j) else { continue };
                for sd in self.sides[g].iter_mut() {
                    if !sd.on {
                        continue;
                    }
                    sd.d = sd.lam / sd.t;
                    let w = if sd.soft {
                        sd.ds = sd.lsig / sd.sig;
                        sd.zeta = sd.l2 + sd.d + sd.ds;
                        // D - D²/ζ without the cancellation when D is large.
                        sd.d * (sd.l2 + sd.ds) / sd.zeta
                    } else {
                        sd.d
                    };
                    row.add_outer(w, &mut q, &mut s, &mut r);
                }
            }
            self.fac.qc[k] = q;
            self.fac.sc[k] = s;
            self.fac.rc[k] = r;
            if k == n {
                self.fac.p[k] = q;
                continue;
            }
            let pn = &self.fac.p[k + 1];
            let a = &st.a;
            let b = &st.b;
            // PA = P A, PB = P B.
            let mut pa = [[0.0; NX]; NX];
            let mut pb = [[0.0; NU]; NX];
            for i in 0..NX {
                for l in 0..NX {
                    let pil = pn[i][l];
                    if pil != 0.0 {
                        for j in 0..NX {
                            pa[i][j] += pil * a[l][j];
                        }
                        for j in 0..NU {
                            pb[i][j] += pil * b[l][j];
                        }
                    }
                }
            }
            for i in 0..NX {
                for l in 0..NX {
                    let ali = a[l][i];
                    if ali != 0.0 {
                        for j in i..NX {
                            q[i][j] += ali * pa[l][j];
                        }
                    }
                }
                for j in 0..i {
                    q[i][j] = q[j][i];
                }
            }
            for i in 0..NU {
                for l in 0..NX {
                    let bli = b[l][i];
                    if bli != 0.0 {
                        for j in 0..NX {
                            s[i][j] += bli * pa[l][j];
                        }
                        for j in 0..NU {
                            r[i][j] += bli * pb[l][j];
                        }
                    }
                }
            }
            let l = cholesky(&r).ok_or(QpError::NotPositiveDefinite { stage: k })?;
            // P_k = Q̄ - S̄ᵀ R̄⁻¹ S̄ = Q̄ - (L⁻¹S̄)ᵀ(L⁻¹S̄).
            let mut ls = s;
            for j in 0..NX {
                let mut col = [0.0; NU];
                for i in 0..NU {
                    col[i] = s[i][j];
                }
                forward(&l, &mut col);
                for i in 0..NU {
                    ls[i][j] = col[i];
                }
            }
            if k > 0 {
                let mut p = q;
                for i in 0..NX {
                    for j in i..NX {
                        let mut acc = 0.0;
                        for m in 0..NU {
                            acc += ls[m][i] * ls[m][j];
                        }
                        p[i][j] -= acc;
                        p[j][i] = p[i][j];
                    }
                }
                self.fac.p[k] = p;
            }
            self.fac.lr[k] = l;
            self.fac.sbar[k] = s;
        }
        Ok(())
    }

    /// The Newton direction for complementarity target `mu_t`; with `corrector`, the
    /// second-order term of the last (affine) direction is subtracted (Mehrotra).
    fn direction(&mut self, qp: &OcpQp<NX, NU, NG>, mu_t: f64, corrector: bool) {
        let n = self.n;
        // Condensed gradients.
        for k in 0..=n {
            let mut qt = self.rx[k];
            let mut rt = self.ru[k];
            for &g in &self.active[self.stage_rows[k]..self.stage_rows[k + 1]] {
                let j = g - k * Self::NR;
                let Some(row) = qp.row(k, j) else { continue };
                for sd in self.sides[g].iter_mut() {
                    if !sd.on {
                        continue;
                    }
                    let mut rc = mu_t - sd.lam * sd.t;
                    if corrector {
                        rc -= sd.dt * sd.dlam;
                    }
                    let mut g = -rc / sd.t + sd.d * sd.rp;
                    if sd.soft {
                        let mut rcs = mu_t - sd.lsig * sd.sig;
                        if corrector {
                            rcs -= sd.dsig * sd.dlsig;
                        }
                        let rho = -sd.rs + rc / sd.t - sd.d * sd.rp + rcs / sd.sig;
                        g += sd.d * rho / sd.zeta;
                        // Kept for the back-substitution of σ.
                        sd.dsig = rho;
                        sd.dlsig = rcs;
                    }
                    sd.dlam = rc;
                    row.add_grad(sd.sgn * g, &mut qt, &mut rt);
                }
            }
            self.qt[k] = qt;
            self.rt[k] = rt;
        }
        self.fac.solve(
            qp,
            &self.qt,
            &self.rt,
            &self.req,
            &mut self.dx,
            &mut self.du,
            &mut self.dpi,
        );
        // Iterative refinement: the barrier weights grow without bound near the solution
        // and the Riccati recursion subtracts terms of their size, so one solve can lose
        // many digits; the residual, solved for with the same factors, wins them back.
        let scale = self.rhs_norm();
        for _ in 0..REFINEMENTS {
            let e = self.fac.residual(
                qp,
                (&self.qt, &self.rt, &self.req),
                (&self.dx, &self.du, &self.dpi),
                &mut self.ex,
                &mut self.eu,
                &mut self.eeq,
            );
            if e.is_nan() || e <= 1e-14 * scale {
                break;
            }
            self.fac.solve(
                qp,
                &self.ex,
                &self.eu,
                &self.eeq,
                &mut self.cx,
                &mut self.cu,
                &mut self.cpi,
            );
            for k in 0..=n {
                for i in 0..NX {
                    self.dx[k][i] += self.cx[k][i];
                    self.dpi[k][i] += self.cpi[k][i];
                }
                for i in 0..NU {
                    self.du[k][i] += self.cu[k][i];
                }
            }
        }
        // The inequality parts of the direction.
        for k in 0..=n {
            let dx = self.dx[k];
            let du = self.du[k];
            for &g in &self.active[self.stage_rows[k]..self.stage_rows[k + 1]] {
                let j = g - k * Self::NR;
                let Some(row) = qp.row(k, j) else { continue };
                let dv = row.value(&dx, &du);
                for sd in self.sides[g].iter_mut() {
                    if !sd.on {
                        continue;
                    }
                    let rc = sd.dlam;
                    if sd.soft {
                        let rho = sd.dsig;
                        let rcs = sd.dlsig;
                        sd.dsig = (rho - sd.d * sd.sgn * dv) / sd.zeta;
                        sd.dlsig = (rcs - sd.lsig * sd.dsig) / sd.sig;
                    } else {
                        sd.dsig = 0.0;
                    }
                    sd.dt = sd.rp + sd.sgn * dv + sd.dsig;
                    sd.dlam = (rc - sd.lam * sd.dt) / sd.t;
                }
            }
        }
    }

    /// The infinity norm of the Newton system's right-hand side.
    fn rhs_norm(&self) -> f64 {
        let mut m: f64 = 0.0;
        for k in 0..=self.n {
            for v in self.qt[k].iter().chain(&self.req[k]) {
                m = m.max(v.abs());
            }
            for v in &self.rt[k] {
                m = m.max(v.abs());
            }
        }
        m
    }

    /// The largest step in (0, 1] that keeps every positive variable at least
    /// `1 - tau` of its value inside.
    fn max_step(&self, tau: f64) -> f64 {
        let mut a: f64 = 1.0;
        let mut limit = |v: f64, dv: f64| {
            if dv < 0.0 {
                a = a.min(-tau * v / dv);
            }
        };
        for &g in &self.active {
            for s in &self.sides[g] {
                if s.on {
                    limit(s.t, s.dt);
                    limit(s.lam, s.dlam);
                    if s.soft {
                        limit(s.sig, s.dsig);
                        limit(s.lsig, s.dlsig);
                    }
                }
            }
        }
        a
    }

    /// Σ complementarity after a step `alpha` along the current direction.
    fn comp_after(&self, alpha: f64) -> f64 {
        let mut c = 0.0;
        for &g in &self.active {
            for s in &self.sides[g] {
                if s.on {
                    c += (s.t + alpha * s.dt) * (s.lam + alpha * s.dlam);
                    if s.soft {
                        c += (s.sig + alpha * s.dsig) * (s.lsig + alpha * s.dlsig);
                    }
                }
            }
        }
        c
    }

    fn update(&mut self, alpha: f64) {
        for k in 0..=self.n {
            for i in 0..NX {
                self.sol.x[k][i] += alpha * self.dx[k][i];
                self.sol.pi[k][i] += alpha * self.dpi[k][i];
            }
            for i in 0..NU {
                self.sol.u[k][i] += alpha * self.du[k][i];
            }
        }
        for &g in &self.active {
            for s in self.sides[g].iter_mut() {
                if s.on {
                    s.t += alpha * s.dt;
                    s.lam += alpha * s.dlam;
                    if s.soft {
                        s.sig += alpha * s.dsig;
                        s.lsig += alpha * s.dlsig;
                    }
                }
            }
        }
    }
}

/// Iterations without a better iterate after which a near-converged solve stops.
const STALL: usize = 3;

/// Iterative-refinement steps per Newton solve at most.
const REFINEMENTS: usize = 2;

/// Lower Cholesky factor of a symmetric positive definite matrix. A pivot that rounding
/// has left below `1e-13` of its diagonal entry is raised to that (the Riccati recursion
/// subtracts terms of the size of the barrier weights, which grow without bound near the
/// solution); a pivot that was never positive, or that is negative by more than the
/// rounding of the terms it was formed from, is `None`: the matrix is indefinite.
fn cholesky<const N: usize>(a: &Mat<N, N>) -> Option<Mat<N, N>> {
    let mut l = [[0.0; N]; N];
    for j in 0..N {
        let mut d = a[j][j];
        // The size of the terms: what rounding can have cancelled is a few ulps of it.
        let mut size = a[j][j].abs();
        for k in 0..j {
            d -= l[j][k] * l[j][k];
            size += l[j][k] * l[j][k];
        }
        let floor = 1e-13 * a[j][j];
        if !(a[j][j] > 0.0 && d.is_finite()) || d < -1e-10 * size {
            return None;
        }
        if d < floor {
            d = floor;
        }
        let d = libm::sqrt(d);
        l[j][j] = d;
        for i in j + 1..N {
            let mut v = a[i][j];
            for k in 0..j {
                v -= l[i][k] * l[j][k];
            }
            l[i][j] = v / d;
        }
    }
    Some(l)
}

/// `v ← L⁻¹ v`.
fn forward<const N: usize>(l: &Mat<N, N>, v: &mut [f64; N]) {
    for i in 0..N {
        let mut s = v[i];
        for k in 0..i {
            s -= l[i][k] * v[k];
        }
        v[i] = s / l[i][i];
    }
}

/// `v ← L⁻ᵀ v`.
fn backward<const N: usize>(l: &Mat<N, N>, v: &mut [f64; N]) {
    for i in (0..N).rev() {
        let mut s = v[i];
        for k in i + 1..N {
            s -= l[k][i] * v[k];
        }
        v[i] = s / l[i][i];
    }
}
