//! The sub-model validations of the source study, as consistency tests: ride7 driven by
//! a pitch-mode bump matches vehicle14 (zero steer, constant speed) in heave and pitch;
//! handling7 and vehicle14 agree on the steady yaw rate in the linear range.

use symdyn::models::{handling7 as h7, ride7 as r7, vehicle14_dugoff as v14};
use symdyn::runtime::{generated_system, simulate, JacobianSource, Output, Radau5, Tolerances};

/// Half-cosine bump, 5 cm high, 1 m long.
fn bump(s: f64) -> f64 {
    if (0.0..=1.0).contains(&s) {
        0.025 * (1.0 - (2.0 * std::f64::consts::PI * s).cos())
    } else {
        0.0
    }
}

#[test]
fn ride7_matches_vehicle14_over_a_pitch_mode_bump() {
    let v = 20.0 / 3.6;
    let p = v14::Params {
        CdA: 0.0,
        f_r: 0.0,
        ..Default::default()
    };
    let wheelbase = p.a + p.b;
    let road = move |t: f64| (bump(v * (t - 0.5)), bump(v * (t - 0.5) - wheelbase));
    let tol = Tolerances::uniform(1e-9, 1e-12);
    let t_end = 2.5;
    // vehicle14
    let mut sys = generated_system!(v14, p, move |t, _| {
        let (f, r) = road(t);
        let mut u = [0.0; v14::N_INPUTS];
        for (k, z) in [(9, f), (10, f), (11, r), (12, r)] {
            u[k] = z;
        }
        u
    });
    let mut x = v14::X0;
    x[v14::state::v_x] = v;
    for w in [
        v14::state::omega_fl,
        v14::state::omega_fr,
        v14::state::omega_rl,
        v14::state::omega_rr,
    ] {
        x[w] = v / p.R_e;
    }
    let (zs, th) = (v14::state::z_s, v14::state::theta);
    let mut full = Vec::new();
    let mut integ = Radau5::new(tol, JacobianSource::Analytic);
    simulate(
        &mut integ,
        &mut sys,
        0.0,
        &mut x,
        t_end,
        Output::Grid(0.01),
        &[],
        1_000_000,
        |_, x| full.push((x[zs], x[th])),
    )
    .unwrap();
    // ride7 with the same road and a_x = a_y = 0.
    let rp = r7::Params::default();
    let mut rsys = generated_system!(r7, rp, move |t, _| {
        let (f, r) = road(t);
        let mut u = [0.0; r7::N_INPUTS];
        u[0] = f;
        u[1] = f;
        u[2] = r;
        u[3] = r;
        u
    });
    let mut xr = r7::X0;
    let mut ride = Vec::new();
    let mut integ = Radau5::new(Tolerances::uniform(1e-9, 1e-12), JacobianSource::Analytic);
    simulate(
        &mut integ,
        &mut rsys,
        0.0,
        &mut xr,
        t_end,
        Output::Grid(0.01),
        &[],
        1_000_000,
        |_, x| ride.push((x[0], x[2])),
    )
    .unwrap();
    assert_eq!(full.len(), ride.len());
    let peak = |s: &[(f64, f64)], k: usize| {
        s.iter()
            .map(|p| if k == 0 { p.0 } else { p.1 }.abs())
            .fold(0.0, f64::max)
    };
    for k in 0..2 {
        let (a, b) = (peak(&full, k), peak(&ride, k));
        println!(
            "{}: vehicle14 peak {a:.6}, ride7 peak {b:.6}",
            ["heave", "pitch"][k]
        );
        assert!((a - b).abs() / b < 0.01, "peaks differ: {a} vs {b}");
        let worst = full
            .iter()
            .zip(&ride)
            .map(|(p, q)| {
                if k == 0 {
                    (p.0 - q.0).abs()
                } else {
                    (p.1 - q.1).abs()
                }
            })
            .fold(0.0, f64::max);
        assert!(worst / b < 0.01, "histories differ by {worst} (peak {b})");
    }
}

#[test]
fn handling7_and_vehicle14_agree_on_the_steady_yaw_rate() {
    let v = 20.0;
    let delta = 0.5f64.to_radians();
    let tol = Tolerances::uniform(1e-8, 1e-10);
    let p = v14::Params {
        CdA: 0.0,
        f_r: 0.0,
        ..Default::default()
    };
    let dsw = delta * p.i_s;
    let mut sys = generated_system!(v14, p, move |_, _| {
        let mut u = [0.0; v14::N_INPUTS];
        u[0] = dsw;
        u
    });
    let mut x = v14::X0;
    x[v14::state::v_x] = v;
    for w in [
        v14::state::omega_fl,
        v14::state::omega_fr,
        v14::state::omega_rl,
        v14::state::omega_rr,
    ] {
        x[w] = v / p.R_e;
    }
    simulate(
        &mut Radau5::new(tol, JacobianSource::Analytic),
        &mut sys,
        0.0,
        &mut x,
        8.0,
        Output::EveryStep,
        &[],
        1_000_000,
        |_, _| {},
    )
    .unwrap();
    let r_full = x[v14::state::r];
    let hp = h7::Params {
        CdA: 0.0,
        f_r: 0.0,
        ..Default::default()
    };
    let mut hsys = generated_system!(h7, hp, move |_, _| {
        let mut u = [0.0; h7::N_INPUTS];
        u[0] = dsw;
        u
    });
    let mut xh = h7::X0;
    xh[h7::state::v_x] = v;
    for w in [
        h7::state::omega_fl,
        h7::state::omega_fr,
        h7::state::omega_rl,
        h7::state::omega_rr,
    ] {
        xh[w] = v / hp.R_e;
    }
    let tol_h = Tolerances::uniform(1e-8, 1e-10);
    simulate(
        &mut Radau5::new(tol_h, JacobianSource::Analytic),
        &mut hsys,
        0.0,
        &mut xh,
        8.0,
        Output::EveryStep,
        &[],
        1_000_000,
        |_, _| {},
    )
    .unwrap();
    let r_h = xh[h7::state::r];
    println!("steady yaw rate: vehicle14 {r_full:.6}, handling7 {r_h:.6} rad/s");
    assert!((r_full - r_h).abs() / r_full < 0.03);
}
