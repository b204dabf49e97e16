//! The NMPC driver (`[steer] kind = "nmpc"`, symdyn-nmpc): its QPs, taken from a
//! closed-loop lane change near the limit, against Clarabel (an independent interior-point
//! solver) with the KKT conditions checked from the QP's data; and the driver through
//! both ISO 3888 courses.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, NonnegativeConeT, SolverStatus, ZeroConeT,
};
use symdyn::nmpc::{NG, NU, NX};
use symdyn::scenario;
use symdyn::sim;
use symdyn_nmpc::qp::{OcpQp, Row, RowKind};
use symdyn_nmpc::{IpmSettings, QpSolver};

type Qp = OcpQp<NX, NU, NG>;

/// The gradient of a row's value over `(x, u)`.
fn grad(row: &Row<'_, NX, NU>) -> ([f64; NX], [f64; NU]) {
    let mut gx = [0.0; NX];
    let mut gu = [0.0; NU];
    match row.kind {
        RowKind::State(i) => gx[i] = 1.0,
        RowKind::Input(i) => gu[i] = 1.0,
        RowKind::General(c, d) => {
            gx = *c;
            if let Some(d) = d {
                gu = *d;
            }
        }
    }
    (gx, gu)
}

const NR: usize = NX + NU + NG;

/// The QP in Clarabel's form: variables `x_1..x_N`, `u_0..u_{N-1}`, then one slack per
/// soft side; `x_0` is substituted. Returns `(x, u)` per stage.
fn clarabel(qp: &Qp) -> (Vec<[f64; NX]>, Vec<[f64; NU]>) {
    let n = qp.horizon();
    let xi = |k: usize, i: usize| (k - 1) * NX + i;
    let ui = |k: usize, i: usize| n * NX + k * NU + i;
    let mut nvar = n * (NX + NU);
    let (mut pi, mut pj, mut pv) = (vec![], vec![], vec![]);
    let mut q = vec![0.0; nvar];
    let mut push_p = |i: usize, j: usize, v: f64| {
        if v != 0.0 && i <= j {
            pi.push(i);
            pj.push(j);
            pv.push(v);
        }
    };
    let x0 = qp.x0;
    for k in 0..=n {
        let st = &qp.stages[k];
        if k > 0 {
            for i in 0..NX {
                q[xi(k, i)] += st.gx[i];
                for j in 0..NX {
                    push_p(xi(k, i), xi(k, j), st.q[i][j]);
                }
            }
        }
        if k < n {
            for i in 0..NU {
                q[ui(k, i)] += st.gu[i];
                for j in 0..NU {
                    push_p(ui(k, i), ui(k, j), st.r[i][j]);
                }
                for j in 0..NX {
                    if k > 0 {
                        // uᵀ S x: both triangles' share in the upper one.
                        let (a, b) = (xi(k, j), ui(k, i));
                        push_p(a.min(b), a.max(b), st.s[i][j]);
                    } else {
                        q[ui(0, i)] += st.s[i][j] * x0[j];
                    }
                }
            }
        }
    }
    // Constraints: dynamics (zero cone), then every side (nonnegative cone).
    let (mut ai, mut aj, mut av) = (vec![], vec![], vec![]);
    let mut b = vec![];
    let mut row = 0;
    for k in 0..n {
        let st = &qp.stages[k];
        for i in 0..NX {
            // x_{k+1} - A x_k - B u_k = c_k.
            ai.push(row);
            aj.push(xi(k + 1, i));
            av.push(1.0);
            let mut rhs = st.c[i];
            for j in 0..NX {
                if k > 0 {
                    ai.push(row);
                    aj.push(xi(k, j));
                    av.push(-st.a[i][j]);
                } else {
                    rhs += st.a[i][j] * x0[j];
                }
            }
            for j in 0..NU {
                ai.push(row);
                aj.push(ui(k, j));
                av.push(-st.b[i][j]);
            }
            b.push(rhs);
            row += 1;
        }
    }
    let n_eq = row;
    for k in 0..=n {
        for j in 0..NR {
            let Some(r) = qp.row(k, j) else { continue };
            let (gx, gu) = grad(&r);
            for (sgn, bound) in [(1.0, r.lower), (-1.0, r.upper)] {
                if !bound.is_finite() {
                    continue;
                }
                // sgn (v - bound) + σ ≥ 0  ⇔  -sgn v - σ + s = -sgn bound, s ≥ 0.
                let mut rhs = -sgn * bound;
                for i in 0..NX {
                    if gx[i] != 0.0 {
                        if k > 0 {
                            ai.push(row);
                            aj.push(xi(k, i));
                            av.push(-sgn * gx[i]);
                        } else {
                            rhs += sgn * gx[i] * x0[i];
                        }
                    }
                }
                for i in 0..NU {
                    if gu[i] != 0.0 {
                        ai.push(row);
                        aj.push(ui(k, i));
                        av.push(-sgn * gu[i]);
                    }
                }
                if let Some(soft) = r.soft {
                    let s = nvar;
                    nvar += 1;
                    q.push(soft.l1);
                    pi.push(s);
                    pj.push(s);
                    pv.push(soft.l2);
                    ai.push(row);
                    aj.push(s);
                    av.push(-1.0);
                    b.push(rhs);
                    row += 1;
                    // σ ≥ 0.
                    ai.push(row);
                    aj.push(s);
                    av.push(-1.0);
                    b.push(0.0);
                    row += 1;
                } else {
                    b.push(rhs);
                    row += 1;
                }
            }
        }
    }
    let p = CscMatrix::new_from_triplets(nvar, nvar, pi, pj, pv);
    let a = CscMatrix::new_from_triplets(row, nvar, ai, aj, av);
    let cones = [ZeroConeT(n_eq), NonnegativeConeT(row - n_eq)];
    let settings = DefaultSettingsBuilder::default()
        .verbose(false)
        .tol_gap_abs(1e-12)
        .tol_gap_rel(1e-12)
        .tol_feas(1e-12)
        .tol_ktratio(1e-10)
        .max_iter(200)
        .build()
        .unwrap();
    let mut solver = DefaultSolver::new(&p, &q, &a, &b, &cones, settings).unwrap();
    solver.solve();
    assert!(
        matches!(
            solver.solution.status,
            SolverStatus::Solved | SolverStatus::AlmostSolved
        ),
        "Clarabel: {:?}",
        solver.solution.status
    );
    let z = &solver.solution.x;
    let mut xs = vec![x0];
    let mut us = vec![];
    for k in 1..=n {
        xs.push(core::array::from_fn(|i| z[xi(k, i)]));
    }
    for k in 0..n {
        us.push(core::array::from_fn(|i| z[ui(k, i)]));
    }
    (xs, us)
}

/// The KKT residual of the solver's primal-dual point, from the QP's data alone:
/// stationarity, dynamics, bounds (with the slacks), sign of the multipliers and
/// complementarity, as an infinity norm.
fn kkt(qp: &Qp, s: &QpSolver<NX, NU, NG>) -> f64 {
    let sol = s.solution();
    let n = qp.horizon();
    let mut worst: f64 = 0.0;
    let mut note = |v: f64| worst = worst.max(v.abs());
    for k in 0..=n {
        let st = &qp.stages[k];
        let (x, u) = (sol.x[k], sol.u[k]);
        let mut rx = st.gx;
        let mut ru = st.gu;
        for i in 0..NX {
            for j in 0..NX {
                rx[i] += st.q[i][j] * x[j];
            }
        }
        if k < n {
            for i in 0..NU {
                for j in 0..NX {
                    ru[i] += st.s[i][j] * x[j];
                    rx[j] += st.s[i][j] * u[i];
                }
                for j in 0..NU {
                    ru[i] += st.r[i][j] * u[j];
                }
            }
            for i in 0..NX {
                let mut e = st.c[i] - sol.x[k + 1][i];
                for j in 0..NX {
                    e += st.a[i][j] * x[j];
                    rx[j] += st.a[i][j] * sol.pi[k + 1][i];
                }
                for j in 0..NU {
                    e += st.b[i][j] * u[j];
                    ru[j] += st.b[i][j] * sol.pi[k + 1][i];
                }
                note(e);
            }
        }
        if k > 0 {
            for i in 0..NX {
                rx[i] -= sol.pi[k][i];
            }
        }
        for j in 0..NR {
            let Some(r) = qp.row(k, j) else { continue };
            let (gx, gu) = grad(&r);
            let (ll, lu) = s.multipliers(k, j);
            let (sl, su) = s.slacks(k, j);
            for i in 0..NX {
                rx[i] -= (ll - lu) * gx[i];
            }
            for i in 0..NU {
                ru[i] -= (ll - lu) * gu[i];
            }
            let v = r.value(&x, &u);
            for (lam, sig, a) in [
                (ll, sl, v - r.lower + sl),
                (lu, su, r.upper - v + su),
            ] {
                if !a.is_finite() {
                    continue;
                }
                note(a.min(0.0));
                note(lam.min(0.0));
                note(sig.min(0.0));
                note(lam * a);
                if let Some(soft) = r.soft {
                    // ∂/∂σ: l2 σ + l1 - λ - λ_σ = 0 with λ_σ ≥ 0 and λ_σ σ = 0.
                    let lsig = soft.l2 * sig + soft.l1 - lam;
                    note(lsig.min(0.0));
                    note(lsig * sig);
                }
            }
        }
        if k > 0 {
            rx.iter().for_each(|v| note(*v));
        }
        if k < n {
            ru.iter().for_each(|v| note(*v));
        }
    }
    worst
}

fn dlc(extra: &[(&str, &str)]) -> sim::Outcome {
    let mut set: Vec<(String, String)> = vec![("steer.kind".into(), "nmpc".into())];
    set.extend(extra.iter().map(|(k, v)| (k.to_string(), v.to_string())));
    let sc = scenario::load("dlc80", &set).unwrap();
    sim::run(&sc).unwrap()
}

#[test]
fn closed_loop_qps_agree_with_clarabel_and_satisfy_kkt() {
    // Near the limit, so that cones and grip bind: 200 samples (4 s) cover the first two
    // lanes.
    let o = dlc(&[("speed_kmh", "95"), ("steer.record_qps", "200"), ("duration", "4.0")]);
    let rec = o.nmpc.as_ref().unwrap();
    assert_eq!(rec.qps.len(), 200);
    let mut solver = QpSolver::<NX, NU, NG>::new(rec.qps[0].horizon(), IpmSettings::default());
    let mut active = 0;
    let mut worst_x: f64 = 0.0;
    let mut worst_kkt: f64 = 0.0;
    let mut accepted = 0;
    for (i, qp) in rec.qps.iter().enumerate() {
        let stats = solver
            .solve(qp)
            .unwrap_or_else(|e| panic!("QP of sample {i}: {e}"));
        if !stats.converged {
            accepted += 1;
        }
        let r = kkt(qp, &solver);
        assert!(r <= 1e-8, "sample {i}: KKT residual {r:.3e} {stats:?}");
        worst_kkt = worst_kkt.max(r);
        let (xs, us) = clarabel(qp);
        let sol = solver.solution();
        for k in 0..=qp.horizon() {
            for j in 0..NX {
                let e = (sol.x[k][j] - xs[k][j]).abs();
                worst_x = worst_x.max(e);
                assert!(e <= 1e-6, "sample {i}, x[{k}][{j}]: {} vs {}", sol.x[k][j], xs[k][j]);
            }
            if k < qp.horizon() {
                for j in 0..NU {
                    let e = (sol.u[k][j] - us[k][j]).abs();
                    worst_x = worst_x.max(e);
                    assert!(e <= 1e-6, "sample {i}, u[{k}][{j}]: {} vs {}", sol.u[k][j], us[k][j]);
                }
            }
        }
        active += usize::from(solver.slack_max() > 1e-9 || (0..=qp.horizon()).any(|k| {
            (0..NR).any(|j| {
                let (l, u) = solver.multipliers(k, j);
                l > 1e-6 || u > 1e-6
            })
        }));
    }
    eprintln!("200 QPs: worst primal difference {worst_x:.2e}, worst KKT residual {worst_kkt:.2e}, {active} with active constraints, {accepted} stopped by rounding before the tolerances");
    assert!(active >= 60, "only {active} QPs had an active constraint");
}
