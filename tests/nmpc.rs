//! The NMPC driver (`[steer] kind = "nmpc"`, symdyn-nmpc): its QPs, taken from a
//! closed-loop lane change near the limit, against Clarabel (an independent interior-point
//! solver) with the KKT conditions checked from the QP's data; and the driver through
//! both ISO 3888 courses.

// The QPs' algebra written out with indices, as in the formulas.
#![allow(clippy::needless_range_loop)]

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
            for (lam, sig, a) in [(ll, sl, v - r.lower + sl), (lu, su, r.upper - v + su)] {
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
    let o = dlc(&[
        ("speed_kmh", "95"),
        ("steer.record_qps", "200"),
        ("duration", "4.0"),
    ]);
    let rec = o.nmpc.as_ref().unwrap();
    assert_eq!(rec.qps.len(), 200);
    let mut solver = QpSolver::<NX, NU, NG>::new(rec.qps[0].horizon(), IpmSettings::default());
    let mut active = 0;
    let mut worst_x: f64 = 0.0;
    let mut worst_kkt: f64 = 0.0;
    let mut accepted = 0;
    // Every second sample: 100 QPs over the same 4 s (the unoptimised test build solves
    // each twice, here and in Clarabel).
    let mut checked = 0;
    for (i, qp) in rec.qps.iter().enumerate().step_by(2) {
        checked += 1;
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
                assert!(
                    e <= 1e-6,
                    "sample {i}, x[{k}][{j}]: {} vs {}",
                    sol.x[k][j],
                    xs[k][j]
                );
            }
            if k < qp.horizon() {
                for j in 0..NU {
                    let e = (sol.u[k][j] - us[k][j]).abs();
                    worst_x = worst_x.max(e);
                    assert!(
                        e <= 1e-6,
                        "sample {i}, u[{k}][{j}]: {} vs {}",
                        sol.u[k][j],
                        us[k][j]
                    );
                }
            }
        }
        active += usize::from(
            solver.slack_max() > 1e-9
                || (0..=qp.horizon()).any(|k| {
                    (0..NR).any(|j| {
                        let (l, u) = solver.multipliers(k, j);
                        l > 1e-6 || u > 1e-6
                    })
                }),
        );
    }
    eprintln!("{checked} QPs: worst primal difference {worst_x:.2e}, worst KKT residual {worst_kkt:.2e}, {active} with active constraints, {accepted} stopped by rounding before the tolerances");
    assert_eq!(checked, 100);
    assert!(active >= 25, "only {active} QPs had an active constraint");
}

/// JSON of a bound (no infinity in JSON: ±1e300).
fn jb(v: f64) -> serde_json::Value {
    serde_json::json!(v.clamp(-1e300, 1e300))
}

fn jsoft(s: Option<symdyn_nmpc::Soft>) -> serde_json::Value {
    match s {
        Some(s) => serde_json::json!({"l2": s.l2, "l1": s.l1}),
        None => serde_json::Value::Null,
    }
}

#[test]
fn converged_sqp_of_one_horizon_matches_casadi_and_ipopt() {
    let python = std::env::var("SYMDYN_PYTHON").unwrap_or_else(|_| "python3".into());
    let has_casadi = std::process::Command::new(&python)
        .args(["-c", "import casadi"])
        .output()
        .is_ok_and(|o| o.status.success());
    if !has_casadi {
        assert!(
            std::env::var_os("SYMDYN_REQUIRE_CASADI").is_none(),
            "SYMDYN_REQUIRE_CASADI is set but `{python} -c 'import casadi'` fails"
        );
        eprintln!("skipped: no casadi for {python} (pip install casadi; SYMDYN_PYTHON names the interpreter)");
        return;
    }
    // A horizon from the end of the entry lane towards the side lane at 72 km/h, with the
    // cones of both lanes in it and the default weights and limits.
    let sc = scenario::load("dlc80_nmpc", &[]).unwrap();
    let symdyn::scenario::Steer::Nmpc(cfg) = &sc.steer else {
        panic!("dlc80_nmpc drives with the NMPC")
    };
    let cfg = symdyn::scenario::NmpcCfg {
        stages: 30,
        horizon: 1.5,
        ..cfg.clone()
    };
    let course = symdyn::control::Course::new(sc.lane_change.as_ref().unwrap());
    let car = symdyn::nmpc::CarFigures {
        mu: 1.0,
        ..Default::default()
    };
    let mut mpc = symdyn::nmpc::controller(&cfg, car, 20.0);
    let mut x0 = [0.0; NX];
    use symdyn_models::path_single_track as ctl;
    x0[ctl::state::s] = 28.0;
    x0[ctl::state::e_y] = 0.1;
    x0[ctl::state::v_x] = 20.0;
    mpc.initialize(&x0, &[0.0; NU]).unwrap();
    // The bounds and references of the initial guess, then fixed: one NLP.
    symdyn::nmpc::set_stages(&mut mpc, &cfg, &course, &car);
    let x_init = mpc.states().to_vec();
    let u_init = mpc.inputs()[..cfg.stages].to_vec();
    let stats = mpc.solve(&x0, 200, 1e-11).unwrap();
    assert!(stats.step <= 1e-11, "the SQP did not converge: {stats:?}");
    eprintln!("SQP: {stats:?}");

    let dir = tempfile::tempdir().unwrap();
    let spec = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("model-spec/controllers/path_single_track.model");
    let model = symdyn::codegen::compile_file(&spec, &Default::default())
        .unwrap()
        .model
        .unwrap();
    let sx = dir.path().join("model_sx.py");
    std::fs::write(
        &sx,
        symdyn::codegen::emit::standalone_in(
            symdyn::codegen::Lang::Casadi,
            &model,
            &Default::default(),
        ),
    )
    .unwrap();
    let params = mpc.model.map.model.params.to_array();
    let stages: Vec<_> = (0..=cfg.stages)
        .map(|k| {
            let c = &mpc.cost[k];
            let b = &mpc.bounds[k];
            serde_json::json!({
                "wx": c.wx, "x_ref": c.x_ref, "wu": c.wu, "u_ref": c.u_ref,
                "wg": c.wg, "g_ref": c.g_ref,
                "lbx": b.lbx.map(jb), "ubx": b.ubx.map(jb),
                "soft_x": b.soft_x.map(jsoft),
                "lbu": b.lbu.map(jb), "ubu": b.ubu.map(jb),
                "lg": b.lg.map(jb), "ug": b.ug.map(jb),
                "soft_g": b.soft_g.map(jsoft),
            })
        })
        .collect();
    let problem = serde_json::json!({
        "nx": NX, "nu": NU, "n": cfg.stages, "h": cfg.horizon / cfg.stages as f64,
        "params": params.to_vec(),
        "rows": [ctl::output::y_front, ctl::output::y_rear, ctl::output::grip_f, ctl::output::grip_r],
        "x0": x0, "x_init": x_init, "u_init": u_init, "stages": stages,
    });
    let pj = dir.path().join("problem.json");
    let sj = dir.path().join("solution.json");
    std::fs::write(&pj, problem.to_string()).unwrap();
    let script = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/nmpc_ipopt.py");
    let out = std::process::Command::new(&python)
        .arg(&script)
        .arg(&sx)
        .arg(&pj)
        .arg(&sj)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    eprint!("{}", String::from_utf8_lossy(&out.stdout));
    let sol: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&sj).unwrap()).unwrap();
    assert_eq!(sol["status"], "Solve_Succeeded");
    let mut worst: f64 = 0.0;
    for k in 0..=cfg.stages {
        for i in 0..NX {
            let theirs = sol["x"][k][i].as_f64().unwrap();
            let e = (mpc.states()[k][i] - theirs).abs();
            worst = worst.max(e);
            assert!(
                e <= 1e-5,
                "x[{k}][{i}]: ours {} IPOPT {theirs}",
                mpc.states()[k][i]
            );
        }
        if k < cfg.stages {
            for i in 0..NU {
                let theirs = sol["u"][k][i].as_f64().unwrap();
                let e = (mpc.inputs()[k][i] - theirs).abs();
                worst = worst.max(e);
                assert!(
                    e <= 1e-5,
                    "u[{k}][{i}]: ours {} IPOPT {theirs}",
                    mpc.inputs()[k][i]
                );
            }
        }
    }
    // The plan swerves towards the side lane.
    let ey_end = mpc.states()[cfg.stages][ctl::state::e_y];
    eprintln!("worst difference from IPOPT {worst:.2e}; e_y at the horizon's end {ey_end:.3} m");
    assert!(
        ey_end > 1.0,
        "the plan does not head for the side lane: {ey_end}"
    );
}

#[test]
fn the_drivers_through_both_courses_and_the_summary_keys() {
    // ISO 3888-1 at 95 km/h, mu = 1: beyond pure pursuit, within the NMPC.
    let pp = scenario::load(
        "dlc80",
        &[
            ("speed_kmh".into(), "95".into()),
            ("params.mu".into(), "1.0".into()),
        ],
    )
    .unwrap();
    let pp = sim::run(&pp).unwrap();
    assert!(
        !pp.gates.as_ref().unwrap().passed(),
        "pure pursuit clears 95 km/h"
    );
    let o = dlc(&[("speed_kmh", "95"), ("params.mu", "1.0")]);
    let g = o.gates.as_ref().unwrap();
    assert!(g.passed(), "{:?}", g.results);
    let m = o.metrics();
    let get = |name: &str| m.iter().find(|x| x.name == name).map(|x| x.value);
    let mean = get("nmpc_solve_ms_mean").unwrap();
    let max = get("nmpc_solve_ms_max").unwrap();
    assert!(mean > 0.0 && max >= mean, "{mean} {max}");
    assert_eq!(get("nmpc_failures"), Some(0.0));
    assert!(get("slack_max").unwrap() >= 0.0);
    let rec = o.nmpc.as_ref().unwrap();
    // 8 s at 50 Hz, the last sample included.
    assert_eq!(rec.solve_ms.len(), 401);
    // The pure-pursuit run has no NMPC keys.
    assert!(pp.metrics().iter().all(|x| !x.name.starts_with("nmpc")));

    // ISO 3888-2: its geometry, and the NMPC through it at 55 km/h.
    let sc = scenario::load("iso3888_2", &[("steer.kind".into(), "\"nmpc\"".into())]).unwrap();
    let c = symdyn::control::Course::new(sc.lane_change.as_ref().unwrap());
    let [a, b, e] = &c.gates;
    let w = 1.75;
    assert!((a.x1 - a.x0 - 12.0).abs() < 1e-12 && (b.x0 - a.x1 - 13.5).abs() < 1e-12);
    assert!((b.x1 - b.x0 - 11.0).abs() < 1e-12 && (e.x0 - b.x1 - 12.5).abs() < 1e-12);
    assert!((e.x1 - a.x0 - 61.0).abs() < 1e-12);
    assert!((b.y_left - b.y_right - (w + 1.0)).abs() < 1e-12);
    assert!((b.y_right - a.y_left - 1.0).abs() < 1e-12);
    assert!(
        (e.y_left - e.y_right - 3.0).abs() < 1e-12,
        "1.3 w + 0.25 < 3 m: 3 m"
    );
    let o = sim::run(
        &scenario::load(
            "iso3888_2",
            &[
                ("steer".into(), "{ kind = \"nmpc\" }".into()),
                ("speed_kmh".into(), "55".into()),
                ("params.mu".into(), "1.0".into()),
            ],
        )
        .unwrap(),
    )
    .unwrap();
    assert!(o.gates.as_ref().unwrap().passed(), "{:?}", o.gates);
}

#[test]
fn nmpc_keys_are_checked_by_name() {
    let err = |set: &[(&str, &str)]| {
        let mut v: Vec<(String, String)> = vec![("steer.kind".into(), "\"nmpc\"".into())];
        v.extend(set.iter().map(|(k, x)| (k.to_string(), x.to_string())));
        scenario::load("dlc80", &v).unwrap_err().to_string()
    };
    let e = err(&[("steer.stages", "1")]);
    assert!(e.contains("steer.stages") && e.contains("2..=400"), "{e}");
    let e = err(&[("steer.sample_hz", "30")]);
    assert!(
        e.contains("steer.sample_hz") && e.contains("control_dt"),
        "{e}"
    );
    let e = err(&[("steer.w_steer_rate", "0")]);
    assert!(e.contains("steer.w_steer_rate"), "{e}");
    let e = err(&[("steer.horizon", "-1")]);
    assert!(e.contains("steer.horizon"), "{e}");
    let e = err(&[("steer.horizn", "1.0")]);
    assert!(e.contains("horizn"), "{e}");
    // The NMPC needs a course.
    let e = scenario::load(
        "step_steer_30",
        &[("steer".into(), "{ kind = \"nmpc\" }".into())],
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("steer.kind") && e.contains("lane_change"), "{e}");
    // The command line: --driver, and a bad name.
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_symdyn"))
        .args([
            "simulate",
            "dlc50",
            "--driver",
            "nmpc",
            "--no-plots",
            "--set",
            "duration=1",
        ])
        .arg("--out")
        .arg(tempfile::tempdir().unwrap().path())
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{text}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        text.contains("nmpc_solve_ms_mean") && text.contains("slack_max"),
        "{text}"
    );
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_symdyn"))
        .args(["simulate", "dlc50", "--driver", "mpc"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("pure-pursuit or nmpc"));
}
