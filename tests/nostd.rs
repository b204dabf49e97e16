//! The generated code the `#![no_std]` crates (`nostd-check`, `symdyn-arc`,
//! `symdyn-estimator`) make at build time contains nothing outside `core`/`libm`, and
//! computes what the `std` build computes.

use crate::common;

use std_check::builtins as builtins_std;

use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use symdyn::codegen::{emit, Builder, Float, Function};

/// The specs the `no_std` crates generate from (their build scripts), and the options.
fn nostd_builds() -> Vec<(&'static str, Builder)> {
    let plain = |spec: &'static str| (spec, Builder::new(spec).no_std().inline_maths(false));
    vec![
        plain("model-spec/damped_oscillator.model"),
        plain("model-spec/quarter_car.model"),
        plain("model-spec/van_der_pol.model"),
        plain("tests/specs/builtins.model"),
        (
            "model-spec/quarter_car.model",
            Builder::new("model-spec/quarter_car.model")
                .no_std()
                .float(Float::F32),
        ),
        (
            "tests/specs/builtins.model",
            Builder::new("tests/specs/builtins.model").no_std(),
        ),
        (
            "model-spec/vehicle/vehicle14_magic_formula.model",
            Builder::new("model-spec/vehicle/vehicle14_magic_formula.model")
                .no_std()
                .only(&[Function::Outputs]),
        ),
        (
            "model-spec/estimator/planar3.model",
            Builder::new("model-spec/estimator/planar3.model")
                .no_std()
                .only(&[Function::Rhs, Function::Jacobian, Function::OutputJacobian]),
        ),
    ]
}

/// What a `no_std` crate includes uses nothing outside `core` and `libm`, and is one
/// module of the model's name with nothing but the index modules inside; the standalone
/// file (`symdyn codegen --no-std`) is the same items at the top level.
#[test]
fn nostd_output_uses_nothing_outside_core_and_libm() {
    let root = common::root();
    for (spec, b) in nostd_builds() {
        let g = Builder::new(root.join(spec))
            .options(b.emit_options().clone())
            .generate()
            .unwrap();
        let model = common::compile(spec);
        let standalone = emit::standalone(&model, b.emit_options());
        for code in [&g.code, &standalone] {
            assert!(!code.contains("std::"), "{spec} mentions std::");
            assert!(
                !code.contains("\nuse ") && !code.starts_with("use "),
                "{spec} has a `use`"
            );
            let mods: Vec<String> = code
                .lines()
                .filter_map(|l| l.trim_start().strip_prefix("pub mod "))
                .map(|rest| {
                    rest.chars()
                        .take_while(|c| c.is_alphanumeric() || *c == '_')
                        .collect()
                })
                .collect();
            let wrapper = usize::from(std::ptr::eq(code, &g.code));
            assert_eq!(
                mods.iter()
                    .filter(|n| !["state", "input", "param", "output"].contains(&n.as_str()))
                    .count(),
                wrapper,
                "{spec}: modules {mods:?}"
            );
        }
        assert!(
            g.code.starts_with(&format!("pub mod {} {{", model.name)),
            "{spec}"
        );
        // The standalone file is the module's body.
        let body = g.code.trim_end().strip_suffix('}').unwrap();
        assert_eq!(
            normalise(body.split_once('{').unwrap().1),
            normalise(&standalone),
            "{spec}"
        );
    }
    for lib in [
        "checks/nostd-check/src/lib.rs",
        "crates/arc/src/lib.rs",
        "crates/estimator/src/lib.rs",
    ] {
        let text = std::fs::read_to_string(root.join(lib)).unwrap();
        assert!(text.contains("\n#![no_std]\n"), "{lib} is no_std");
        // Outside its tests, the controller uses nothing of std.
        let body = text.split("#[cfg(test)]").next().unwrap();
        assert!(
            !body.contains("extern crate std") && !body.contains("std::"),
            "{lib}"
        );
    }
}

/// Code up to indentation and line breaks (prettyplease indents a module's body).
fn normalise(code: &str) -> String {
    // prettyplease breaks lines by width, and the module form is indented deeper: where a
    // line breaks it may add a trailing comma (`[a, b,]`, `::<W,>`) or, inside a macro's tokens,
    // split `self\n.value`. Layout is not what the comparison is about: drop whitespace
    // and the commas that only a break adds.
    let text: String = code.chars().filter(|c| !c.is_whitespace()).collect();
    text.replace(",]", "]")
        .replace(",)", ")")
        .replace(",}", "}")
        .replace(",>", ">")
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
