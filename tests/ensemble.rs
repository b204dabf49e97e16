//! Ensembles: the generated lane functions against the scalar ones, lane by lane and bit
//! for bit, for every model; and `sim::run_lanes` against `sim::run`.

// Lanes and states are indices into structure-of-arrays data: loops over indices read best.
#![allow(clippy::needless_range_loop)]

use symdyn::models::{ModelInfo, MODELS};
use symdyn::scenario::{load_with, Overrides};
use symdyn::sim;

/// A small deterministic generator (xorshift), so failures reproduce.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    }
}

/// Same bits, or both NaN.
fn same(a: f64, b: f64) -> bool {
    a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan())
}

/// One lane's point of `m`: the spec's state and parameters perturbed (kept when the
/// perturbed parameters leave their bounds), small inputs; lane 0 at the rest state
/// exactly and lane 1 at zero, where the low-speed and zero-division arms of the
/// selects are taken and the other arms are NaN or infinite.
fn point(m: &ModelInfo, lane: usize, rng: &mut Rng) -> (f64, Vec<f64>, Vec<f64>, Vec<f64>) {
    let t = 0.25 * lane as f64;
    let x: Vec<f64> = match lane {
        0 => m.x0.to_vec(),
        1 => vec![0.0; m.n_states()],
        _ => {
            m.x0.iter()
                .map(|v| v + 0.3 * rng.next() * (1.0 + v.abs()))
                .collect()
        }
    };
    let u: Vec<f64> = (0..m.n_inputs()).map(|_| 0.1 * rng.next()).collect();
    let mut p: Vec<f64> = m
        .param_defaults
        .iter()
        .map(|v| v * (1.0 + 0.05 * rng.next()))
        .collect();
    if !matches!((m.validate_params)(&p), Ok(None)) {
        p = m.param_defaults.to_vec();
    }
    (t, x, u, p)
}

#[test]
fn lane_functions_have_the_scalar_bits_in_every_lane_of_every_model() {
    let mut checked = 0;
    for m in MODELS {
        let Some(lf) = m.lanes else {
            // Only the .tir cars and their tyre's evaluator are generated without (see
            // `NO_TWINS` in generated/build.rs).
            assert!(
                m.name.contains("tir") || m.name == "mf_tyre_eval",
                "{} has no lane functions",
                m.name
            );
            continue;
        };
        let w = lf.lanes;
        assert_eq!(w, 4, "{}: four f64 lanes", m.name);
        let (n, nu, np, ny, nnz) = (
            m.n_states(),
            m.n_inputs(),
            m.n_params(),
            m.n_outputs(),
            m.jac_pattern.len(),
        );
        let mut rng = Rng(0x9e37_79b9_7f4a_7c15 ^ n as u64);
        for round in 0..8 {
            let pts: Vec<_> = (0..w)
                .map(|l| point(m, (l + round) % 6, &mut rng))
                .collect();
            let ts: Vec<f64> = pts.iter().map(|p| p.0).collect();
            let mut xs = vec![0.0; n * w];
            let mut us = vec![0.0; nu * w];
            let mut ps = vec![0.0; np * w];
            for (l, (_, x, u, p)) in pts.iter().enumerate() {
                for i in 0..n {
                    xs[i * w + l] = x[i];
                }
                for i in 0..nu {
                    us[i * w + l] = u[i];
                }
                ps[l * np..(l + 1) * np].copy_from_slice(p);
            }
            let mut dx = vec![0.0; n * w];
            let mut y = vec![0.0; ny * w];
            let (mut dx2, mut vals) = (vec![0.0; n * w], vec![0.0; nnz * w]);
            (lf.rhs)(&ts, &xs, &us, &ps, &mut dx).unwrap();
            (lf.outputs)(&ts, &xs, &us, &ps, &mut y).unwrap();
            (lf.rhs_and_jacobian_sparse)(&ts, &xs, &us, &ps, &mut dx2, &mut vals).unwrap();
            for (l, (t, x, u, p)) in pts.iter().enumerate() {
                let mut d = vec![0.0; n];
                (m.rhs)(*t, x, u, p, &mut d).unwrap();
                let mut o = vec![0.0; ny];
                (m.outputs)(*t, x, u, p, &mut o).unwrap();
                let (mut d2, mut v) = (vec![0.0; n], vec![0.0; nnz]);
                (m.rhs_and_jacobian_sparse)(*t, x, u, p, &mut d2, &mut v).unwrap();
                for i in 0..n {
                    let what = format!(
                        "{} lane {l} round {round}: dx[{}]",
                        m.name, m.state_names[i]
                    );
                    assert!(
                        same(dx[i * w + l], d[i]),
                        "{what}: {} vs {}",
                        dx[i * w + l],
                        d[i]
                    );
                    assert!(same(dx2[i * w + l], d2[i]), "{what} (with the Jacobian)");
                }
                for i in 0..ny {
                    let (a, b) = (y[i * w + l], o[i]);
                    assert!(
                        same(a, b),
                        "{} lane {l}: y[{}] {a} vs {b}",
                        m.name,
                        m.output_names[i]
                    );
                }
                for k in 0..nnz {
                    let (a, b) = (vals[k * w + l], v[k]);
                    let (i, j) = m.jac_pattern[k];
                    assert!(same(a, b), "{} lane {l}: J[{i}][{j}] {a} vs {b}", m.name);
                }
            }
        }
        checked += 1;
    }
    assert!(checked >= 20, "{checked} models checked");
}

/// The f32 twins have eight lanes, each with the scalar f32 function's bits.
#[test]
fn f32_lanes_have_the_scalar_bits() {
    use symdyn_models_twins::f32::vehicle14_magic_formula as m;
    assert_eq!(m::lanes::LANES, 8);
    let mut rng = Rng(7);
    let p0 = m::Params::default();
    let mut x = [[0.0f32; 8]; m::N_STATES];
    let mut u = [[0.0f32; 8]; m::N_INPUTS];
    let mut t = [0.0f32; 8];
    for l in 0..8 {
        t[l] = 0.1 * l as f32;
        for i in 0..m::N_STATES {
            x[i][l] = if l == 0 {
                m::X0[i]
            } else {
                m::X0[i] + (0.3 * rng.next()) as f32 * (1.0 + m::X0[i].abs())
            };
        }
        for row in u.iter_mut() {
            row[l] = (0.1 * rng.next()) as f32;
        }
    }
    x[m::state::v_x] = [0.0, 1.0, 5.0, 10.0, 20.0, 30.0, 40.0, 50.0];
    let ps = [p0; 8];
    let mut dx = [[0.0f32; 8]; m::N_STATES];
    let mut y = [[0.0f32; 8]; m::N_OUTPUTS];
    let mut jac = [[[0.0f32; 8]; m::N_STATES]; m::N_STATES];
    let mut dx2 = [[0.0f32; 8]; m::N_STATES];
    m::lanes::rhs(&t, &x, &u, &ps, &mut dx);
    m::lanes::outputs(&t, &x, &u, &ps, &mut y);
    m::lanes::rhs_and_jacobian(&t, &x, &u, &ps, &mut dx2, &mut jac);
    for l in 0..8 {
        let xl: [f32; m::N_STATES] = std::array::from_fn(|i| x[i][l]);
        let ul: [f32; m::N_INPUTS] = std::array::from_fn(|i| u[i][l]);
        let (mut d, mut o) = ([0.0f32; m::N_STATES], [0.0f32; m::N_OUTPUTS]);
        let mut j = [[0.0f32; m::N_STATES]; m::N_STATES];
        m::rhs(t[l], &xl, &ul, &p0, &mut d);
        m::outputs(t[l], &xl, &ul, &p0, &mut o);
        let mut d2 = [0.0f32; m::N_STATES];
        m::rhs_and_jacobian(t[l], &xl, &ul, &p0, &mut d2, &mut j);
        for i in 0..m::N_STATES {
            assert_eq!(dx[i][l].to_bits(), d[i].to_bits(), "lane {l} dx[{i}]");
            assert_eq!(dx2[i][l].to_bits(), d2[i].to_bits(), "lane {l} dx[{i}]");
            for k in 0..m::N_STATES {
                assert_eq!(
                    jac[i][k][l].to_bits(),
                    j[i][k].to_bits(),
                    "lane {l} J[{i}][{k}]"
                );
            }
        }
        for i in 0..m::N_OUTPUTS {
            assert_eq!(y[i][l].to_bits(), o[i].to_bits(), "lane {l} y[{i}]");
        }
    }
}

fn scenario(which: &str, set: &[(&str, String)]) -> symdyn::scenario::Scenario {
    let o = Overrides {
        set: set
            .iter()
            .map(|(k, v)| (k.to_string(), v.clone()))
            .collect(),
        ..Default::default()
    };
    load_with(which, &o).unwrap()
}

fn bits(o: &sim::Outcome) -> Vec<u64> {
    o.trace.x.iter().flatten().map(|v| v.to_bits()).collect()
}

#[test]
fn run_lanes_is_run_bit_for_bit_with_rk4_and_a_failing_lane_stops_alone() {
    // Five cases: an ensemble of four (one of them diverging at once) and one alone.
    let mut scs: Vec<_> = [70.0, 76.0, 82.0, 88.0, 94.0]
        .iter()
        .map(|v| {
            scenario(
                "dlc80",
                &[("speed_kmh", format!("{v}")), ("duration", "3.0".into())],
            )
        })
        .collect();
    scs[2] = scenario(
        "dlc80",
        &[("duration", "3.0".into()), ("initial.v_y", "1e9".into())],
    );
    let lanes = sim::run_lanes(&scs);
    assert_eq!(lanes.len(), scs.len());
    for (i, (sc, got)) in scs.iter().zip(&lanes).enumerate() {
        let want = sim::run(sc);
        match (got, &want) {
            (Ok(a), Ok(b)) => {
                assert!(bits(a) == bits(b), "case {i}: the trace differs");
                assert_eq!(a.stats, b.stats, "case {i}");
                assert_eq!(a.local_error, b.local_error, "case {i}");
                let (ma, mb) = (a.metrics(), b.metrics());
                for (x, y) in ma.iter().zip(&mb) {
                    if !matches!(x.name, "wall" | "real_time_factor") {
                        assert!(
                            same(x.value, y.value),
                            "case {i}: {} {} vs {}",
                            x.name,
                            x.value,
                            y.value
                        );
                    }
                }
            }
            (Err(a), Err(b)) => {
                assert_eq!(a.to_string(), b.to_string(), "case {i}");
                assert_eq!(i, 2, "only case 2 fails: {a}");
            }
            _ => panic!(
                "case {i}: {:?} vs {:?}",
                got.as_ref().err(),
                want.as_ref().err()
            ),
        }
    }
    assert!(lanes[2].is_err(), "the diverging lane fails");
}

#[test]
fn adaptive_lanes_stay_within_their_tolerance_of_the_one_lane_runs() {
    use symdyn::runtime::Method;
    for method in [Method::Dopri5, Method::Rosenbrock] {
        let scs: Vec<_> = [70.0, 80.0, 90.0, 100.0]
            .iter()
            .map(|v| {
                let o = Overrides {
                    integrator: Some(method),
                    set: vec![
                        ("speed_kmh".into(), format!("{v}")),
                        ("duration".into(), "3.0".into()),
                    ],
                    ..Default::default()
                };
                load_with("dlc80", &o).unwrap()
            })
            .collect();
        let lanes = sim::run_lanes(&scs);
        for (i, (sc, got)) in scs.iter().zip(&lanes).enumerate() {
            let (a, b) = (got.as_ref().unwrap(), sim::run(sc).unwrap());
            assert_eq!(a.method, b.method);
            // One step for all lanes, from the worst: each lane at least as accurate as
            // alone, so the two differ by about the tolerance's effect on the path.
            let (ya, yb) = (a.trace.x.last().unwrap(), b.trace.x.last().unwrap());
            let iy = a.ix.y;
            assert!(
                (ya[iy] - yb[iy]).abs() < 1e-3,
                "{method} case {i}: y {} vs {}",
                ya[iy],
                yb[iy]
            );
            assert!(a.stats.steps >= b.stats.steps / 2, "{method} case {i}");
        }
    }
}
