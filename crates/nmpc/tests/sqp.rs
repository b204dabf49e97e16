//! `Nmpc::solve` reports what it reached: a step at most `tol`, or `MaxIterations` with
//! the iterations taken and the last step (none taken for `max_iter = 0`).

use symdyn_nmpc::{IpmSettings, Nmpc, NmpcError};
use symdyn_runtime::discrete::{Discrete, DiscreteMethod, InputModel};

/// A double integrator with a quadratic drag, so that the SQP needs several iterations.
struct Cart;
impl InputModel<2, 1> for Cart {
    fn rhs(&self, _t: f64, x: &[f64; 2], u: &[f64; 1], dx: &mut [f64; 2]) {
        *dx = [x[1], u[0] - 0.5 * x[1] * x[1].abs()];
    }
    fn jacobian(&self, _t: f64, x: &[f64; 2], _u: &[f64; 1], j: &mut [[f64; 2]; 2]) {
        *j = [[0.0, 1.0], [0.0, -x[1].abs()]];
    }
    fn input_jacobian(&self, _t: f64, _x: &[f64; 2], _u: &[f64; 1], b: &mut [[f64; 1]; 2]) {
        *b = [[0.0], [1.0]];
    }
}

fn mpc() -> Nmpc<Discrete<Cart, 2, 1>, 2, 1, 0> {
    let map = Discrete::new(Cart, DiscreteMethod::Rk4, 0.1).unwrap();
    let mut mpc: Nmpc<_, 2, 1, 0> = Nmpc::new(map, 20, IpmSettings::default());
    for (c, b) in mpc.cost.iter_mut().zip(mpc.bounds.iter_mut()) {
        c.wx = [10.0, 1.0];
        c.x_ref = [1.0, 0.0];
        c.wu = [0.1];
        b.lbu = [-2.0];
        b.ubu = [2.0];
    }
    mpc.initialize(&[0.0, 0.0], &[0.0]).unwrap();
    mpc
}

#[test]
fn solve_reports_convergence_or_the_iteration_limit() {
    let x0 = [0.0, 0.0];
    // No iteration allowed: no success.
    let mut m = mpc();
    match m.solve(&x0, 0, 1e-10) {
        Err(NmpcError::MaxIterations { iterations, step }) => {
            assert_eq!(iterations, 0);
            assert_eq!(step, f64::INFINITY);
        }
        other => panic!("{other:?}"),
    }
    // One iteration cannot reach 1e-12 on a nonlinear model.
    let mut m = mpc();
    match m.solve(&x0, 1, 1e-12) {
        Err(NmpcError::MaxIterations { iterations, step }) => {
            assert_eq!(iterations, 1);
            assert!(step > 1e-12, "{step}");
        }
        other => panic!("{other:?}"),
    }
    // Enough iterations converge, and say how far.
    let mut m = mpc();
    let stats = m.solve(&x0, 50, 1e-10).unwrap();
    assert!(stats.step <= 1e-10 && stats.iterations > 1, "{stats:?}");
}
