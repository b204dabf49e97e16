//! The committed generated files (the `#![no_std]` crate `nostd-check`, and the std
//! output used by `tests/builtins.rs`) equal fresh `symdyn codegen` output, contain
//! nothing outside `core`/`libm`, and compute what the `std` build computes.
//! `SYMDYN_BLESS=1 cargo test --test nostd` rewrites them.

mod common;

/// The std build of the builtins spec (also used by tests/builtins.rs).
#[rustfmt::skip]
#[allow(dead_code, clippy::all)]
#[path = "generated/builtins.rs"]
mod builtins_std;

use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use symdyn::codegen::{emit, EmitOptions, Float, Function, Math};

/// The ARC controller calls only `outputs` (and `Params`, the index modules), so its crate
/// commits only that.
const ARC_ONLY: &[Function] = &[Function::Outputs];

/// The sideslip EKF steps its model with the runtime's discrete map (rhs and both
/// Jacobians) and corrects with `outputs` and `output_jacobian`.
const ESTIMATOR_ONLY: &[Function] = &[
    Function::Rhs,
    Function::Jacobian,
    Function::InputJacobian,
    Function::Outputs,
    Function::OutputJacobian,
];

/// (spec, committed file, maths, `--only`, float type, chunk size, inline maths)
type Committed = (
    &'static str,
    &'static str,
    Math,
    Option<&'static [Function]>,
    Float,
    Option<usize>,
    bool,
);

const FILES: &[Committed] = &[
    (
        "model-spec/damped_oscillator.model",
        "nostd-check/src/damped_oscillator.rs",
        Math::Libm,
        None,
        Float::F64,
        None,
        false,
    ),
    (
        "model-spec/quarter_car.model",
        "nostd-check/src/quarter_car.rs",
        Math::Libm,
        None,
        Float::F64,
        None,
        false,
    ),
    (
        "model-spec/van_der_pol.model",
        "nostd-check/src/van_der_pol.rs",
        Math::Libm,
        None,
        Float::F64,
        None,
        false,
    ),
    (
        "model-spec/vehicle/vehicle14_magic_formula.model",
        "arc/src/vehicle14_magic_formula.rs",
        Math::Libm,
        Some(ARC_ONLY),
        Float::F64,
        None,
        false,
    ),
    (
        "model-spec/estimator/planar3.model",
        "estimator/src/planar3.rs",
        Math::Libm,
        Some(ESTIMATOR_ONLY),
        Float::F64,
        None,
        false,
    ),
    (
        "tests/specs/builtins.model",
        "nostd-check/src/builtins.rs",
        Math::Libm,
        None,
        Float::F64,
        None,
        false,
    ),
    (
        "model-spec/quarter_car.model",
        "nostd-check/src/quarter_car_f32.rs",
        Math::Libm,
        None,
        Float::F32,
        None,
        false,
    ),
    (
        "tests/specs/builtins.model",
        "nostd-check/src/builtins_f32.rs",
        Math::Libm,
        None,
        Float::F32,
        None,
        false,
    ),
    (
        "tests/specs/builtins.model",
        "tests/generated/builtins.rs",
        Math::Std,
        None,
        Float::F64,
        None,
        false,
    ),
    // Chunked into functions of 4 statements: the chunking machinery on every builtin
    // and expression form (selects, booleans across chunks).
    (
        "tests/specs/builtins.model",
        "tests/generated/builtins_chunked.rs",
        Math::Std,
        None,
        Float::F64,
        Some(4),
        false,
    ),
    // With symdyn's own maths kernels (`EmitOptions::inline`): every builtin under the
    // IR and finite-difference checks, atan, atan2, sin, cos, exp, tanh and ln from
    // `emit/kernels.rs`; in std and, with libm for the rest, in no_std.
    (
        "tests/specs/builtins.model",
        "nostd-check/src/builtins_inline.rs",
        Math::Libm,
        None,
        Float::F64,
        None,
        true,
    ),
    (
        "tests/specs/builtins.model",
        "tests/generated/builtins_inline.rs",
        Math::Std,
        None,
        Float::F64,
        None,
        true,
    ),
];

#[test]
fn committed_outputs_are_fresh() {
    let bless = std::env::var_os("SYMDYN_BLESS").is_some();
    let mut stale = Vec::new();
    for (spec, file, math, only, float, chunk, inline) in FILES {
        let model = common::compile(spec);
        let opts = EmitOptions {
            math: *math,
            only: only.map(<[Function]>::to_vec),
            float: *float,
            chunk: *chunk,
            inline: *inline,
            ..Default::default()
        };
        let code = emit::standalone(&model, &opts);
        let path = common::root().join(file);
        let old = std::fs::read_to_string(&path).unwrap_or_default();
        if old != code {
            if bless {
                std::fs::write(&path, &code).unwrap();
            } else {
                stale.push(*file);
            }
        }
    }
    assert!(
        stale.is_empty(),
        "stale generated files {stale:?}: run `SYMDYN_BLESS=1 cargo test --test nostd`"
    );
}

#[test]
fn standalone_files_use_nothing_outside_core_and_libm() {
    for (_, file, math, _, _, _, _) in FILES {
        let code = std::fs::read_to_string(common::root().join(file)).unwrap();
        assert!(!code.contains("std::"), "{file} mentions std::");
        assert!(
            !code.contains("\nuse ") && !code.starts_with("use "),
            "{file} has a `use`"
        );
        // The only modules are the index modules (`state::v_x`, ...), not a wrapper.
        for line in code
            .lines()
            .filter(|l| l.trim_start().starts_with("pub mod "))
        {
            let rest = &line.trim_start()["pub mod ".len()..];
            let name: String = rest
                .chars()
                .take_while(|c| c.is_alphanumeric() || *c == '_')
                .collect();
            assert!(
                ["state", "input", "param", "output"].contains(&name.as_str()),
                "{file} has a module `{name}`: it must not be wrapped in one"
            );
        }
        if *math == Math::Std {
            assert!(!code.contains("libm::"), "{file}");
        }
    }
    for lib in ["nostd-check/src/lib.rs", "arc/src/lib.rs"] {
        let text = std::fs::read_to_string(common::root().join(lib)).unwrap();
        assert!(text.contains("\n#![no_std]\n"), "{lib} is no_std");
        // Outside its tests, the controller uses nothing of std.
        let body = text.split("#[cfg(test)]").next().unwrap();
        assert!(
            !body.contains("extern crate std") && !body.contains("std::"),
            "{lib}"
        );
    }
}

/// The builtins spec calls every maths function: its `libm` build (nostd-check) agrees with
/// its std build (tests/generated) to a few ulps, in values and Jacobians.
#[test]
fn libm_build_agrees_with_std_build() {
    use nostd_check::builtins as a;
    let mut rng = StdRng::seed_from_u64(3);
    let close =
        |x: f64, y: f64, scale: f64| (x - y).abs() <= 1e-12 * x.abs().max(y.abs()).max(scale);
    for _ in 0..500 {
        let x: [f64; 4] = std::array::from_fn(|_| rng.gen_range(-3.0..3.0));
        let u: [f64; 2] = std::array::from_fn(|_| rng.gen_range(-1.0..1.0));
        let t = rng.gen_range(0.0..5.0);
        let (mut da, mut db) = ([0.0; 4], [0.0; 4]);
        a::rhs(t, &x, &u, &a::Params::default(), &mut da);
        builtins_std::rhs(t, &x, &u, &builtins_std::Params::default(), &mut db);
        let (mut ja, mut jb) = ([[0.0; 4]; 4], [[0.0; 4]; 4]);
        a::jacobian(t, &x, &u, &a::Params::default(), &mut ja);
        builtins_std::jacobian(t, &x, &u, &builtins_std::Params::default(), &mut jb);
        let scale = db.iter().fold(1e-300f64, |m, v| m.max(v.abs()));
        for i in 0..4 {
            assert!(close(da[i], db[i], scale), "rhs {da:?} vs {db:?} at {x:?}");
            let row = jb[i].iter().fold(1e-300f64, |m, v| m.max(v.abs()));
            for j in 0..4 {
                assert!(close(ja[i][j], jb[i][j], row), "jac[{i}][{j}] at {x:?}");
            }
        }
    }
    // A vehicle: the ARC crate's libm MF outputs (atan, sin, exp, ...) against std's.
    use symdyn::models::vehicle14_magic_formula as m;
    for k in 0..200 {
        let mut x = m::X0;
        let v = 5.0 + 0.15 * f64::from(k);
        x[m::state::v_x] = v;
        x[m::state::v_y] = rng.gen_range(-1.0..1.0);
        x[m::state::r] = rng.gen_range(-0.5..0.5);
        for w in [
            m::state::omega_fl,
            m::state::omega_fr,
            m::state::omega_rl,
            m::state::omega_rr,
        ] {
            x[w] = v / 0.285 * rng.gen_range(0.9..1.1);
        }
        let mut u = [0.0; m::N_INPUTS];
        u[m::input::delta_sw] = rng.gen_range(-2.0..2.0);
        let (mut ya, mut yb) = ([0.0; m::N_OUTPUTS], [0.0; m::N_OUTPUTS]);
        symdyn_arc::vehicle::outputs(
            0.0,
            &x,
            &u,
            &symdyn_arc::vehicle::Params::default(),
            &mut ya,
        );
        m::outputs(0.0, &x, &u, &m::Params::default(), &mut yb);
        for i in 0..m::N_OUTPUTS {
            assert!(
                close(ya[i], yb[i], 1e-9),
                "{}: {} vs {}",
                m::OUTPUT_NAMES[i],
                ya[i],
                yb[i]
            );
        }
    }
}

/// The runtime built into the `#![no_std]` crate steps the model as the std build does.
#[test]
fn nostd_runtime_steps_like_std() {
    use symdyn::models::quarter_car as m;
    use symdyn::runtime::discrete::{Discrete, DiscreteMethod};
    use symdyn::runtime::generated_model;
    let (x, u) = ([0.01, -0.05, 0.002, 0.1], [0.01]);
    let (x1, ad, bd) = nostd_check::rk4_step_with_sensitivities(&x, &u, 1e-3).unwrap();
    let d = Discrete::new(
        generated_model!(m, m::Params::default()),
        DiscreteMethod::Rk4,
        1e-3,
    )
    .unwrap();
    let (mut y1, mut ad2, mut bd2) = ([0.0; 4], [[0.0; 4]; 4], [[0.0; 1]; 4]);
    d.step_with_sensitivities(0.0, &x, &u, &mut y1, &mut ad2, &mut bd2)
        .unwrap();
    for i in 0..4 {
        assert!((x1[i] - y1[i]).abs() <= 1e-15 * y1[i].abs().max(1.0));
        for j in 0..4 {
            assert!((ad[i][j] - ad2[i][j]).abs() <= 1e-14 * ad2[i][j].abs().max(1.0));
        }
        assert!((bd[i][0] - bd2[i][0]).abs() <= 1e-14 * bd2[i][0].abs().max(1.0));
    }
    // On a constant road the quarter car settles where the tyre carries the step: the
    // wheel rises by the road height, the body by the same (springs in series).
    let x = nostd_check::rk4_simulate(0.02, 1e-3, 20_000).unwrap();
    assert!(
        (x[0] - 0.02).abs() < 1e-6 && (x[2] - 0.02).abs() < 1e-6,
        "{x:?}"
    );
}
