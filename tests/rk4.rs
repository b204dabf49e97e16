//! RK4 on the generated damped oscillator against its closed-form solution.

use symdyn::models::damped_oscillator as osc;
use symdyn::runtime::{simulate, ModelSystem, Output, Rk4, SimError, Stats, System};

/// RK4 with fixed steps of `h` from 0 to `t_end`, observing every step.
fn fixed<S: System<2>>(
    sys: &mut S,
    x: &mut [f64; 2],
    t_end: f64,
    h: f64,
    observe: impl FnMut(f64, &[f64; 2]),
) -> Result<Stats, SimError> {
    let mut rk = Rk4::with_step(h);
    simulate(
        &mut rk,
        sys,
        0.0,
        x,
        t_end,
        Output::EveryStep,
        &[],
        u64::MAX,
        observe,
    )
}

/// x(t) for x(0) = 1, v(0) = 0, zeta < 1, no force.
fn exact(p: &osc::Params, t: f64) -> (f64, f64) {
    let (w, z) = (p.omega, p.zeta);
    let wd = w * (1.0 - z * z).sqrt();
    let e = (-z * w * t).exp();
    let (s, c) = (wd * t).sin_cos();
    let x = e * (c + z * w / wd * s);
    let v = -e * w * w / wd * s;
    (x, v)
}

fn max_error(h: f64, t_end: f64) -> f64 {
    let p = osc::Params::default();
    let mut sys =
        ModelSystem::new(osc::rhs, p, |_, _: &[f64; 2]| [0.0]).with_names(&osc::STATE_NAMES);
    let mut x = osc::X0;
    let mut err: f64 = 0.0;
    fixed(&mut sys, &mut x, t_end, h, |t, x| {
        let (xe, ve) = exact(&p, t);
        err = err.max((x[0] - xe).abs()).max((x[1] - ve).abs());
    })
    .unwrap();
    err
}

#[test]
fn matches_the_closed_form_at_dt_1e_3() {
    let e = max_error(1e-3, 10.0);
    assert!(e <= 1e-8, "max error {e:e} over 10 s");
}

#[test]
fn converges_with_fourth_order() {
    let hs = [0.08, 0.04, 0.02, 0.01];
    let errs: Vec<f64> = hs.iter().map(|&h| max_error(h, 10.0)).collect();
    for k in 1..hs.len() {
        let order = (errs[k - 1] / errs[k]).log2();
        assert!(
            (order - Rk4::<2>::ORDER as f64).abs() <= 0.3,
            "observed order {order:.3} between h = {} and {} (errors {:e}, {:e})",
            hs[k - 1],
            hs[k],
            errs[k - 1],
            errs[k]
        );
    }
}

#[test]
fn blow_up_names_the_state() {
    // Far beyond RK4's stability limit (h * omega ~ 2.8): the state diverges.
    let p = osc::Params {
        omega: 2000.0,
        ..Default::default()
    };
    let mut sys =
        ModelSystem::new(osc::rhs, p, |_, _: &[f64; 2]| [0.0]).with_names(&osc::STATE_NAMES);
    let mut x = osc::X0;
    let err = fixed(&mut sys, &mut x, 100.0, 0.01, |_, _| {}).unwrap_err();
    let msg = err.to_string();
    assert!(
        msg.contains("state `x`") || msg.contains("state `v`"),
        "{msg}"
    );
    assert!(
        x.iter().all(|v| v.is_finite()),
        "x keeps the last finite state"
    );
}
