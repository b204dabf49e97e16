//! Nonlinear model-predictive control on generated models, `#![no_std]`.
//!
//! - [`qp`]: the stage-structured QP and its solver, a primal-dual interior-point method
//!   whose Newton systems are a Riccati recursion (HPIPM's approach), O(N (n + m)³) per
//!   iteration, with hard bounds on inputs and hard or soft (L1 + L2 slacks) bounds on
//!   states and general rows.
//! - [`sqp`]: multiple shooting on any [`StageModel`] (a runtime
//!   [`Discrete`](symdyn_runtime::discrete::Discrete) map is one: RK4 with its exact
//!   sensitivities), a Gauss–Newton Hessian for least-squares costs, and the real-time
//!   iteration: [`Nmpc::prepare`] before the state is measured, [`Nmpc::feedback`] after,
//!   [`Nmpc::shift`] to warm-start the next sample; [`Nmpc::solve`] iterates to convergence.
//!
//! Everything is allocated when an [`Nmpc`] or [`QpSolver`] is made (the crate needs
//! `alloc` for that); nothing allocates after. Input rates are bounded by making the input
//! a state and its rate the input, as `model-spec/controllers/` does.
//!
//! ```
//! use symdyn_nmpc::{IpmSettings, Nmpc};
//! use symdyn_runtime::discrete::{Discrete, DiscreteMethod, InputModel};
//!
//! /// A double integrator: position, velocity; the input is the acceleration.
//! struct Cart;
//! impl InputModel<2, 1> for Cart {
//!     fn rhs(&self, _t: f64, x: &[f64; 2], u: &[f64; 1], dx: &mut [f64; 2]) {
//!         *dx = [x[1], u[0]];
//!     }
//!     fn jacobian(&self, _t: f64, _x: &[f64; 2], _u: &[f64; 1], j: &mut [[f64; 2]; 2]) {
//!         *j = [[0.0, 1.0], [0.0, 0.0]];
//!     }
//!     fn input_jacobian(&self, _t: f64, _x: &[f64; 2], _u: &[f64; 1], b: &mut [[f64; 1]; 2]) {
//!         *b = [[0.0], [1.0]];
//!     }
//! }
//!
//! let map = Discrete::new(Cart, DiscreteMethod::Rk4, 0.1).unwrap();
//! let mut mpc: Nmpc<_, 2, 1, 0> = Nmpc::new(map, 30, IpmSettings::default());
//! for (c, b) in mpc.cost.iter_mut().zip(mpc.bounds.iter_mut()) {
//!     c.wx = [10.0, 1.0];
//!     c.x_ref = [1.0, 0.0];
//!     c.wu = [0.1];
//!     b.lbu = [-0.5];
//!     b.ubu = [0.5];
//! }
//! let x0 = [0.0, 0.0];
//! mpc.initialize(&x0, &[0.0]).unwrap();
//! let stats = mpc.solve(&x0, 20, 1e-10).unwrap();
//! // The first move is the full allowed acceleration towards the target.
//! assert!((mpc.inputs()[0][0] - 0.5).abs() < 1e-6, "{stats:?}");
//! // And the plan arrives.
//! assert!((mpc.states()[30][0] - 1.0).abs() < 0.05);
//! ```
#![no_std]
#![forbid(unsafe_code)]
#![warn(missing_docs)]
// Small dense linear algebra over fixed-size arrays reads as its formulas with indices.
#![allow(clippy::needless_range_loop)]

extern crate alloc;

pub mod qp;
pub mod sqp;

pub use qp::{IpmSettings, OcpQp, QpError, QpSolver, QpStage, QpStats, Soft};
pub use sqp::{Nmpc, NmpcError, SqpStats, StageBounds, StageCost, StageModel};
