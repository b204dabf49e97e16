use std::hint::black_box;
use symdyn::models::vehicle14_magic_formula as m;
fn main() {
    let which = std::env::args().nth(1).unwrap();
    let p = m::Params::default();
    let mut x = m::X0;
    x[m::state::v_x] = 22.0;
    for w in [m::state::omega_fl, m::state::omega_fr, m::state::omega_rl, m::state::omega_rr] { x[w] = 22.0 / p.R_e; }
    let mut u = [0.0; m::N_INPUTS];
    u[m::input::delta_sw] = 0.5;
    let n = 4_000_000;
    let mut dx = [0.0; m::N_STATES];
    let xl: [[f64; 4]; m::N_STATES] = core::array::from_fn(|i| [x[i]; 4]);
    let ul: [[f64; 4]; m::N_INPUTS] = core::array::from_fn(|i| [u[i]; 4]);
    let pl = [p; 4];
    let mut dxl = [[0.0; 4]; m::N_STATES];
    if which == "s" {
        for k in 0..n { let mut xx = x; xx[0] += k as f64 * 1e-12; m::rhs(0.0, black_box(&xx), black_box(&u), black_box(&p), &mut dx); black_box(&dx); }
    } else {
        for k in 0..n / 4 { let mut xx = xl; xx[0][0] += k as f64 * 1e-12; m::lanes::rhs(&[0.0; 4], black_box(&xx), black_box(&ul), black_box(&pl), &mut dxl); black_box(&dxl); }
    }
}
