//! Every model in `model-spec/`: generated code against the IR interpreter and finite
//! differences, at 100+ random points each.

use crate::common;

use symdyn::models::MODELS;

#[test]
fn every_spec_with_a_model_is_generated() {
    let dir = common::root().join("model-spec");
    for s in common::specs(&dir) {
        let text = std::fs::read_to_string(&s).unwrap();
        let rel = s
            .strip_prefix(&dir)
            .unwrap()
            .to_string_lossy()
            .replace('\\', "/");
        let has_model = text.lines().any(|l| l.trim_start().starts_with("model "));
        let found = MODELS.iter().any(|m| m.spec == rel);
        assert_eq!(
            has_model, found,
            "{rel}: model present = {has_model}, generated = {found}"
        );
    }
    assert!(MODELS.len() >= 3);
}

#[test]
fn generated_code_matches_ir_and_finite_differences() {
    // The models on every core, the largest first (the .tir cars take most of the time).
    let mut models: Vec<_> = MODELS.iter().collect();
    models.sort_by_key(|m| std::cmp::Reverse(m.jac_pattern.len()));
    symdyn::codegen::build::par_map(&models, |info| {
        let model = common::compile(&format!("model-spec/{}", info.spec));
        common::check_model(info, &model, 120, 2.0, common::seed_of(info.name));
    });
}

#[test]
fn slice_wrappers_reject_wrong_lengths() {
    let info = symdyn::models::find("quarter_car").unwrap();
    let mut dx = [0.0; 4];
    let e = (info.rhs)(0.0, &[0.0; 3], &[0.0], info.param_defaults, &mut dx).unwrap_err();
    assert_eq!((e.what, e.expected, e.found), ("x", 4, 3));
    assert!(symdyn::models::find("no_such_model").is_none());
}

#[test]
fn params_round_trip_and_defaults_follow_the_spec() {
    use symdyn::models::quarter_car as qc;
    let p = qc::Params::default();
    assert_eq!(p.m_s, 385.8);
    assert_eq!(p.k_t, 200000.0);
    assert_eq!(qc::Params::from_array(&p.to_array()), p);
    assert_eq!(p.to_array(), qc::PARAM_DEFAULTS);
    assert_eq!(qc::STATE_NAMES, ["z_s", "dz_s", "z_u", "dz_u"]);
    assert_eq!(qc::STATE_UNITS, ["m", "m/s", "m", "m/s"]);
}

#[test]
fn params_validate_against_the_spec_bounds() {
    use symdyn::models::quarter_car as qc;
    assert_eq!(qc::Params::default().validate(), Ok(()));
    let bad = qc::Params {
        m_s: 0.0,
        ..Default::default()
    };
    let e = bad.validate().unwrap_err();
    assert_eq!((e.index, e.name, e.value), (qc::param::m_s, "m_s", 0.0));
    assert_eq!((e.lo, e.hi, e.lo_closed), (0.0, f64::INFINITY, false));
    assert_eq!(
        e.to_string(),
        "parameter `m_s` = 0 is outside its bounds (0, inf)"
    );
    // NaN is outside every bound; a closed end admits its value: c_s in [0, inf).
    let nan = qc::Params {
        k_t: f64::NAN,
        ..Default::default()
    };
    assert_eq!(nan.validate().unwrap_err().name, "k_t");
    let undamped = qc::Params {
        c_s: 0.0,
        ..Default::default()
    };
    assert_eq!(undamped.validate(), Ok(()));
    // Mixed brackets (tests/specs/builtins.model): a in (0, 3], b in [-1, 0).
    use nostd_check::builtins as b;
    let p = |a: f64, bb: f64| b::Params { a, b: bb }.validate();
    assert_eq!(p(3.0, -1.0), Ok(()));
    assert_eq!(p(3.0 + 1e-12, -0.5).unwrap_err().name, "a");
    assert_eq!(p(1.0, 0.0).unwrap_err().name, "b");
    assert_eq!(p(0.0, -0.5).unwrap_err().name, "a");
}

/// The kink list that lets the finite-difference check skip a column finds each kind
/// of kink, and only when the stencil crosses it.
#[test]
fn kinks_are_found_where_the_stencil_crosses_them() {
    let text = "model kinks {\n    state x = 1.0;\n    state y = 1.0;\n    \
        der x = x.abs() + y.max(0.5) + if y > 2.0 { 1.0 } else { 0.0 };\n    \
        der y = atan2(y, x);\n}\n";
    let c = symdyn::codegen::compile_source(
        std::path::Path::new("kinks.model"),
        text,
        &symdyn::codegen::CompileOptions::default(),
    )
    .expect("compiles");
    let model = c.model.expect("a model");
    let kinks = common::Kinks::of(&model, &model.rhs);
    let crossed = |x: f64, y: f64, j: usize, h: f64| {
        let pt = common::Point {
            t: 0.0,
            x: vec![x, y],
            u: vec![],
            p: vec![],
        };
        let base = pt.x[j];
        kinks.crossed(&model, &pt, j, common::Wrt::State, base - h, base + h)
    };
    // Smooth here in both directions.
    assert!(!crossed(0.3, 1.0, 0, 1e-4));
    assert!(!crossed(0.3, 1.0, 1, 1e-4));
    // abs at x = 0, max at y = 0.5, the select at y = 2.
    assert!(crossed(5e-5, 1.0, 0, 1e-4));
    assert!(crossed(0.3, 0.5 + 5e-5, 1, 1e-4));
    assert!(crossed(0.3, 2.0 - 5e-5, 1, 1e-4));
    // atan2's branch cut: y through 0 with x < 0 (and not with x > 0, beyond abs's kink).
    assert!(crossed(-0.3, 5e-5, 1, 1e-4));
    assert!(!crossed(-0.3, 1.0, 1, 1e-4));
}

#[test]
fn incremental_pricing_of_the_local_search_chooses_as_full_walks() {
    // The search after extraction prices a trial move by what it changes; the reference
    // walks the whole solution for every trial. Same choices, so the same artifacts.
    use symdyn::codegen::{compile_file, CompileOptions};
    let nodes = |g: &symdyn::codegen::ir::Graph, r: &[symdyn::codegen::ir::Id]| {
        g.reachable(r)
            .into_iter()
            .map(|id| format!("{:?}", g.node(id)))
            .collect::<Vec<_>>()
    };
    for spec in [
        "model-spec/vehicle/ride7.model",
        "model-spec/vehicle/vehicle14_linear.model",
    ] {
        let path = common::root().join(spec);
        let fast = compile_file(&path, &CompileOptions::default()).unwrap();
        let mut opts = CompileOptions::default();
        opts.limits.full_walks = true;
        let walked = compile_file(&path, &opts).unwrap();
        let (fast, walked) = (fast.model.unwrap(), walked.model.unwrap());
        assert_eq!(fast.simplified.len(), walked.simplified.len());
        for (a, b) in fast.simplified.iter().zip(&walked.simplified) {
            assert_eq!(
                a.report.cost_out, b.report.cost_out,
                "{spec}: {:?}",
                a.artifact
            );
            assert_eq!(
                nodes(&a.graph, &a.roots),
                nodes(&b.graph, &b.roots),
                "{spec}: {:?}",
                a.artifact
            );
        }
    }
}
