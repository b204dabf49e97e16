//! The Riccati interior-point QP on problems with closed-form solutions: an active hard
//! bound (its multiplier too), a soft bound in its linear and its quadratic regime, and
//! an unconstrained LQ horizon against the dense solution of its normal equations. The
//! closed-loop QPs of the lane change are checked against Clarabel in the root crate
//! (`tests/nmpc.rs`).

// The QPs' algebra written out with indices, as in the formulas.
#![allow(clippy::needless_range_loop)]

use symdyn_nmpc::qp::{OcpQp, QpError};
use symdyn_nmpc::{IpmSettings, QpSolver, Soft};

/// x1 = x0 + u, cost ½ r u² + ½ q x1² − g x1: the unconstrained optimum is u = g/(r+q).
fn scalar(r: f64, q: f64, g: f64) -> OcpQp<1, 1, 0> {
    let mut qp = OcpQp::new(1);
    qp.stages[0].a = [[1.0]];
    qp.stages[0].b = [[1.0]];
    qp.stages[0].r = [[r]];
    qp.stages[1].q = [[q]];
    qp.stages[1].gx = [-g];
    qp
}

#[test]
fn a_hard_bound_binds_with_its_multiplier() {
    let (r, q, g) = (1.0, 3.0, 8.0);
    let mut qp = scalar(r, q, g);
    let mut s = QpSolver::new(1, IpmSettings::default());
    s.solve(&qp).unwrap();
    assert!((s.solution().u[0][0] - g / (r + q)).abs() < 1e-9);
    // u ≤ 1: u = 1, multiplier g − (r + q).
    qp.stages[0].ubu = [1.0];
    let st = s.solve(&qp).unwrap();
    assert!(st.converged, "{st:?}");
    assert!((s.solution().u[0][0] - 1.0).abs() < 1e-9);
    assert!((s.solution().x[1][0] - 1.0).abs() < 1e-9);
    let (lo, up) = s.multipliers(0, 1);
    assert!(
        lo.abs() < 1e-9 && (up - (g - (r + q))).abs() < 1e-8,
        "{lo} {up}"
    );
}

#[test]
fn a_soft_bound_is_exact_below_its_l1_price_and_quadratic_above() {
    let (r, q, g, b) = (1.0, 1.0, 10.0, 2.0);
    let mut s = QpSolver::new(1, IpmSettings::default());
    // x1 ≤ b, soft. The hard bound's multiplier would be g − (r+q) b = 6.
    for (l1, l2) in [(8.0, 1.0), (2.0, 0.0), (2.0, 3.0)] {
        let mut qp = scalar(r, q, g);
        qp.stages[1].ubx = [b];
        qp.stages[1].soft_x = [Some(Soft { l2, l1 })];
        s.solve(&qp).unwrap();
        let sigma = ((g - (r + q) * b - l1) / (r + q + l2)).max(0.0);
        let x1 = s.solution().x[1][0];
        assert!(
            (x1 - (b + sigma)).abs() < 1e-8,
            "l1 {l1} l2 {l2}: {x1} vs {}",
            b + sigma
        );
        assert!((s.slacks(1, 0).1 - sigma).abs() < 1e-8);
        assert!((s.slack_max() - sigma).abs() < 1e-8);
    }
}

#[test]
fn an_unconstrained_horizon_is_the_dense_solution() {
    // A double integrator over 6 stages with cross terms: the QP in the inputs alone
    // (states eliminated) is dense and solved by Gaussian elimination here.
    const N: usize = 6;
    let h = 0.3;
    let a = [[1.0, h], [0.0, 1.0]];
    let b = [[0.5 * h * h], [h]];
    let mut qp: OcpQp<2, 1, 0> = OcpQp::new(N);
    qp.x0 = [1.0, -0.5];
    for (k, st) in qp.stages.iter_mut().enumerate() {
        st.a = a;
        st.b = b;
        st.c = [0.01 * k as f64, -0.02];
        st.q = [[2.0, 0.3], [0.3, 1.0]];
        st.s = [[0.1, -0.2]];
        st.r = [[0.5 + 0.1 * k as f64]];
        st.gx = [0.2, -0.1 * k as f64];
        st.gu = [0.05];
    }
    let mut s = QpSolver::new(N, IpmSettings::default());
    s.solve(&qp).unwrap();
    // x_k = F_k + Σ_j G_kj u_j.
    let mut f = vec![qp.x0];
    let mut gm = vec![vec![[0.0; 2]; N]];
    for k in 0..N {
        let st = &qp.stages[k];
        let mut fk = st.c;
        let mut gk = vec![[0.0; 2]; N];
        for i in 0..2 {
            for j in 0..2 {
                fk[i] += st.a[i][j] * f[k][j];
                for (u, gku) in gk.iter_mut().enumerate() {
                    gku[i] += st.a[i][j] * gm[k][u][j];
                }
            }
            gk[k][i] += st.b[i][0];
        }
        f.push(fk);
        gm.push(gk);
    }
    // The cost's Hessian H and gradient c in u.
    let mut hm = [[0.0; N]; N];
    let mut c = [0.0; N];
    for k in 0..=N {
        let st = &qp.stages[k];
        for u in 0..N {
            for v in 0..N {
                for i in 0..2 {
                    for j in 0..2 {
                        hm[u][v] += gm[k][u][i] * st.q[i][j] * gm[k][v][j];
                    }
                }
            }
            for i in 0..2 {
                for j in 0..2 {
                    c[u] += gm[k][u][i] * st.q[i][j] * f[k][j];
                }
                c[u] += gm[k][u][i] * st.gx[i];
            }
            if k < N {
                // uᵀ S x and ½ r u² of stage k.
                for j in 0..2 {
                    hm[k][u] += st.s[0][j] * gm[k][u][j];
                    hm[u][k] += st.s[0][j] * gm[k][u][j];
                }
            }
        }
        if k < N {
            hm[k][k] += st.r[0][0];
            c[k] += st.gu[0] + st.s[0][0] * f[k][0] + st.s[0][1] * f[k][1];
        }
    }
    // Solve H u = -c.
    let mut m = hm;
    let mut rhs = c.map(|v| -v);
    for p in 0..N {
        for r in p + 1..N {
            let l = m[r][p] / m[p][p];
            for j in p..N {
                m[r][j] -= l * m[p][j];
            }
            rhs[r] -= l * rhs[p];
        }
    }
    let mut u = [0.0; N];
    for p in (0..N).rev() {
        let mut v = rhs[p];
        for j in p + 1..N {
            v -= m[p][j] * u[j];
        }
        u[p] = v / m[p][p];
    }
    for k in 0..N {
        assert!(
            (s.solution().u[k][0] - u[k]).abs() < 1e-9,
            "u[{k}]: {} vs {}",
            s.solution().u[k][0],
            u[k]
        );
    }
}

#[test]
fn bad_problems_are_errors_not_panics() {
    let mut qp = scalar(1.0, 1.0, 1.0);
    let mut s = QpSolver::new(2, IpmSettings::default());
    assert_eq!(
        s.solve(&qp),
        Err(QpError::Horizon {
            expected: 2,
            got: 1
        })
    );
    let mut s = QpSolver::new(1, IpmSettings::default());
    qp.stages[0].lbu = [2.0];
    qp.stages[0].ubu = [1.0];
    assert_eq!(s.solve(&qp), Err(QpError::Bounds { stage: 0, row: 1 }));
    // No input weight: the reduced Hessian is singular.
    let mut qp = scalar(0.0, 0.0, 1.0);
    qp.stages[0].r = [[0.0]];
    assert!(matches!(
        s.solve(&qp),
        Err(QpError::NotPositiveDefinite { stage: 0 })
    ));
}

/// An indefinite input weight (eigenvalues 3 and −1) is refused, not floored into a
/// positive definite one: the Cholesky floor is for rounding-size pivots only.
#[test]
fn an_indefinite_hessian_is_not_positive_definite() {
    let mut qp: OcpQp<1, 2, 0> = OcpQp::new(1);
    qp.stages[0].a = [[1.0]];
    qp.stages[0].b = [[1.0, 1.0]];
    qp.stages[0].r = [[1.0, 2.0], [2.0, 1.0]];
    qp.stages[0].gu = [1.0, -1.0];
    qp.stages[1].q = [[0.0]];
    let mut s = QpSolver::new(1, IpmSettings::default());
    assert_eq!(s.solve(&qp), Err(QpError::NotPositiveDefinite { stage: 0 }));
    // Positive definite with the same off-diagonal: solved.
    qp.stages[0].r = [[3.0, 2.0], [2.0, 3.0]];
    s.solve(&qp).unwrap();
    // r u + g = 0: u = (-1, 1).
    let u = s.solution().u[0];
    assert!(
        (u[0] + 1.0).abs() < 1e-9 && (u[1] - 1.0).abs() < 1e-9,
        "{u:?}"
    );
}
