use std::hint::black_box;
use std::time::Instant;
use symdyn::models::vehicle14_magic_formula as m;
fn main() {
    let p = m::Params::default();
    let mut x = m::X0;
    x[m::state::v_x] = 22.0;
    for w in [m::state::omega_fl, m::state::omega_fr, m::state::omega_rl, m::state::omega_rr] { x[w] = 22.0 / p.R_e; }
    let mut u = [0.0; m::N_INPUTS];
    u[m::input::delta_sw] = 0.5;
    let n = 200_000;
    let mut dx = [0.0; m::N_STATES];
    for _ in 0..std::env::var("REP").map(|v| v.parse().unwrap()).unwrap_or(3) {
    let t0 = Instant::now();
    for k in 0..n { let mut xx = x; xx[0] += k as f64 * 1e-9; m::rhs(0.0, black_box(&xx), black_box(&u), black_box(&p), &mut dx); black_box(&dx); }
    let scalar = t0.elapsed().as_secs_f64() / n as f64;
    let xl: [[f64; 4]; m::N_STATES] = core::array::from_fn(|i| [x[i]; 4]);
    let ul: [[f64; 4]; m::N_INPUTS] = core::array::from_fn(|i| [u[i]; 4]);
    let pl = [p; 4];
    let mut dxl = [[0.0; 4]; m::N_STATES];
    let t0 = Instant::now();
    for k in 0..n / 4 { let mut xx = xl; xx[0][0] += k as f64 * 1e-9; m::lanes::rhs(&[0.0; 4], black_box(&xx), black_box(&ul), black_box(&pl), &mut dxl); black_box(&dxl); }
    let lanes = t0.elapsed().as_secs_f64() / n as f64;
    // bit check
    m::lanes::rhs(&[0.0; 4], &xl, &ul, &pl, &mut dxl);
    m::rhs(0.0, &x, &u, &p, &mut dx);
    let same = (0..m::N_STATES).all(|i| dxl[i][2].to_bits() == dx[i].to_bits());
    let mut vals = [0.0; m::JAC_NNZ];
    let t0 = Instant::now();
    for k in 0..n/4 { let mut xx = x; xx[0] += k as f64 * 1e-9; m::rhs_and_jacobian_sparse(0.0, black_box(&xx), black_box(&u), black_box(&p), &mut dx, &mut vals); black_box(&vals); }
    let sj = t0.elapsed().as_secs_f64() / (n/4) as f64;
    let mut valsl = [[0.0; 4]; m::JAC_NNZ];
    let t0 = Instant::now();
    for k in 0..n / 16 { let mut xx = xl; xx[0][0] += k as f64 * 1e-9; m::lanes::rhs_and_jacobian_sparse(&[0.0; 4], black_box(&xx), black_box(&ul), black_box(&pl), &mut dxl, &mut valsl); black_box(&valsl); }
    let lj = t0.elapsed().as_secs_f64() / (n/4) as f64;
    println!("rhs scalar {:.1} ns, lanes per point {:.1} ns, ratio {:.2}, same {same}; jac scalar {:.1} lanes/pt {:.1} ratio {:.2}", scalar*1e9, lanes*1e9, lanes/scalar, sj*1e9, lj*1e9, lj/sj);
    }
}
