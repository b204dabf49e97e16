//! One bad spec per diagnostic kind: the message, the `line:col`, and (where it helps)
//! the suggested fix.

use std::path::PathBuf;

use symdyn_codegen::diag::{Diagnostics, Place};
use symdyn_codegen::{compile_file, compile_source, CompileError, CompileOptions};

fn specs() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/specs")
}

fn errors(text: &str) -> Diagnostics {
    match compile_source(
        &specs().join("inline.model"),
        text,
        &CompileOptions::default(),
    ) {
        Err(CompileError::Spec(d)) => d,
        Err(e) => panic!("expected spec errors, got {e}"),
        Ok(_) => panic!("expected errors, the spec compiled:\n{text}"),
    }
}

/// The (line, col) and help of the one diagnostic whose message contains `needle`.
fn at(d: &Diagnostics, needle: &str) -> ((usize, usize), Option<String>) {
    let hits: Vec<usize> = (0..d.len())
        .filter(|&i| d.items[i].message.contains(needle))
        .collect();
    assert_eq!(hits.len(), 1, "expected one `{needle}` in:\n{}", d.render());
    let Place { line, col, .. } = d.place(hits[0]);
    ((line, col), d.items[hits[0]].help.clone())
}

const GOOD_HEAD: &str = "model m {
    param k_s = 1.0;
    state x = 0.0;
    state v = 0.0;
";

#[test]
fn unknown_name_suggests_a_close_one() {
    let d = errors(&format!(
        "{GOOD_HEAD}    der x = v;\n    der v = -k_z * x;\n}}\n"
    ));
    let (lc, help) = at(&d, "unknown name `k_z`");
    assert_eq!(lc, (6, 14));
    assert_eq!(help.as_deref(), Some("did you mean `k_s`?"));
    let r = d.render();
    assert!(r.contains("inline.model:6:14"), "{r}");
    assert!(r.contains("───"), "the offending text is underlined:\n{r}");
}

#[test]
fn unknown_function_suggests_a_builtin() {
    let d = errors(&format!(
        "{GOOD_HEAD}    der x = v;\n    der v = sinn(x);\n}}\n"
    ));
    let (lc, help) = at(&d, "unknown function `sinn`");
    assert_eq!(lc, (6, 13));
    assert_eq!(help.as_deref(), Some("did you mean `sin`?"));
}

#[test]
fn duplicate_name() {
    let d = errors(&format!(
        "{GOOD_HEAD}    param x = 2.0;\n    der x = v;\n    der v = x;\n}}\n"
    ));
    let (lc, _) = at(&d, "duplicate name `x`");
    assert_eq!(lc, (5, 11));
    assert_eq!(d.items[0].secondary[0].text, "first defined here");
}

#[test]
fn state_without_der() {
    let d = errors(&format!("{GOOD_HEAD}    der x = v;\n}}\n"));
    let (lc, help) = at(&d, "state `v` has no `der`");
    assert_eq!(lc, (4, 11));
    assert_eq!(help.as_deref(), Some("add `der v = ...;`"));
}

#[test]
fn der_of_a_non_state() {
    let d = errors(&format!(
        "{GOOD_HEAD}    der x = v;\n    der v = x;\n    der k_s = 1.0;\n}}\n"
    ));
    let (lc, _) = at(&d, "`der` of `k_s`, which is a param, not a state");
    assert_eq!(lc, (7, 9));
    let d = errors(&format!(
        "{GOOD_HEAD}    der x = v;\n    der v = x;\n    der vv = 1.0;\n}}\n"
    ));
    let (lc, help) = at(&d, "`der` of unknown state `vv`");
    assert_eq!(lc, (7, 9));
    assert_eq!(help.as_deref(), Some("did you mean `v`?"));
}

#[test]
fn two_ders_for_one_state() {
    let d = errors(&format!(
        "{GOOD_HEAD}    der x = v;\n    der v = x;\n    der x = 2.0 * v;\n}}\n"
    ));
    let (lc, _) = at(&d, "second `der` for state `x`");
    assert_eq!(lc, (7, 9));
}

#[test]
fn cyclic_lets() {
    let d = errors(&format!(
        "{GOOD_HEAD}    let a = b + 1.0;\n    let b = c * 2.0;\n    let c = a;\n    der x = a;\n    der v = x;\n}}\n"
    ));
    let (lc, _) = at(&d, "cyclic `let`s: a -> b -> c -> a");
    assert_eq!(lc, (5, 9));
}

#[test]
fn wrong_arity() {
    let d = errors(&format!(
        "{GOOD_HEAD}    der x = atan2(v);\n    der v = x.max(1.0, 2.0);\n}}\n"
    ));
    let (lc, _) = at(&d, "`atan2` takes 2 arguments, but 1 was given");
    assert_eq!(lc, (5, 13));
    let (lc, _) = at(&d, "`max` takes 2 arguments, but 3 were given");
    assert_eq!(lc, (6, 15));
    let text = "use \"lib.model\";\nmodel m {\n    state x = 0.0;\n    der x = twice(x, 1.0);\n}\n";
    let d = errors(text);
    let (lc, help) = at(&d, "`twice` takes 1 argument, but 2 were given");
    assert_eq!(lc, (4, 13));
    assert_eq!(help.as_deref(), Some("`twice(x)`"));
}

#[test]
fn caret_is_not_a_power() {
    let d = errors(&format!(
        "{GOOD_HEAD}    der x = v;\n    der v = -k_s * x ^ 2;\n}}\n"
    ));
    let (lc, help) = at(&d, "`^` is not a power");
    assert_eq!(lc, (6, 22));
    assert_eq!(help.as_deref(), Some("write `pow(x, 2)` or `x.powi(2)`"));
}

#[test]
fn missing_use_file() {
    let d =
        errors("use \"tyres/nope.model\";\nmodel m {\n    state x = 0.0;\n    der x = 0.0;\n}\n");
    let (lc, help) = at(&d, "cannot find the file `tyres/nope.model`");
    assert_eq!(lc, (1, 5));
    assert!(help.unwrap().contains("relative to the using file"));
}

#[test]
fn use_cycle() {
    let e = compile_file(&specs().join("cycle_a.model"), &CompileOptions::default());
    let Err(CompileError::Spec(d)) = e else {
        panic!("expected a use cycle error")
    };
    let (lc, _) = at(&d, "`use` cycle");
    assert_eq!(lc, (1, 5));
    let msg = &d.items[0].message;
    assert!(
        msg.contains("cycle_a.model -> ") && msg.contains("cycle_b.model -> "),
        "{msg}"
    );
    assert_eq!(d.place(0).file.rsplit('/').next(), Some("cycle_b.model"));
}

#[test]
fn fn_from_a_file_not_used_is_unknown_and_used_one_works() {
    let text =
        "use \"lib.model\";\nmodel m {\n    state x = 1.0;\n    der x = -twice(x) + lib_k;\n}\n";
    let c = compile_source(
        &specs().join("inline.model"),
        text,
        &CompileOptions::default(),
    );
    assert!(
        c.is_ok(),
        "{}",
        c.err().map(|e| e.to_string()).unwrap_or_default()
    );
}

#[test]
fn every_error_of_a_file_is_reported() {
    let d = errors(
        "model m {
    param k = 1.0;
    state x = 0.0;
    state y = 0.0;
    let a = k ^ 2;
    der x = foo;
    der z = 1.0;
    output o = sqrt(x, y);
}
",
    );
    assert!(at(&d, "`^` is not a power").0 == (5, 15));
    assert!(at(&d, "unknown name `foo`").0 == (6, 13));
    assert!(at(&d, "`der` of unknown state `z`").0 == (7, 9));
    assert!(at(&d, "state `y` has no `der`").0 == (4, 11));
    assert!(at(&d, "`sqrt` takes 1 argument").0 == (8, 16));
    assert_eq!(d.len(), 5, "{}", d.render());
}

#[test]
fn a_syntax_error_does_not_hide_the_rest() {
    let d = errors(
        "model m {
    state x = 0.0;
    let a = 1.0 +;
    der x = undefined_thing;
}
",
    );
    assert_eq!(d.len(), 2, "{}", d.render());
    assert!(at(&d, "unknown name `undefined_thing`").0 == (4, 13));
    assert_eq!((d.place(0).line, d.place(0).col), (3, 17));
}

#[test]
fn types_and_constants_are_checked() {
    let d = errors(
        "model m {
    param k = 1.0;
    const c = k * 2.0;
    state x = 0.0;
    der x = if x { 1.0 } else { 2.0 };
    output o = x > 1.0;
    output q = x.powi(k);
}
",
    );
    assert_eq!(
        at(&d, "expected a constant expression, but `k` is a param").0,
        (3, 15)
    );
    assert_eq!(at(&d, "expected a condition, found a number").0, (5, 16));
    assert_eq!(at(&d, "expected a number, found a condition").0, (6, 16));
    assert_eq!(
        at(&d, "`powi` needs an integer constant exponent").0,
        (7, 23)
    );
}

#[test]
fn t_is_reserved_and_fns_cannot_recurse() {
    let d = errors(
        "fn f(x) { f(x) }
model m {
    state t = 0.0;
    state x = 0.0;
    der x = f(x);
}
",
    );
    assert_eq!(at(&d, "`t` is reserved for time").0, (3, 11));
    assert!(at(&d, "recursive call of `f`").0 == (1, 11));
}

#[test]
fn bad_units_are_reported() {
    let d = errors(
        "model m {
    state x = 0.0 [m/furlong];
    der x = 0.0;
}
",
    );
    assert_eq!(at(&d, "unknown unit `furlong`").0, (2, 22));
}

/// The one diagnostic whose message contains `needle`, with its rendering.
fn one<'d>(d: &'d Diagnostics, needle: &str) -> &'d symdyn_codegen::diag::Diagnostic {
    let hits: Vec<_> = d
        .items
        .iter()
        .filter(|x| x.message.contains(needle))
        .collect();
    assert_eq!(hits.len(), 1, "expected one `{needle}` in:\n{}", d.render());
    hits[0]
}

#[test]
fn adding_mismatched_units_shows_both_operands() {
    let d = errors(
        "model m {
    param k = 100.0 [N/m];
    param r = 0.3 [m];
    state x = 0.0 [m];
    state v = 0.0 [m/s];
    let f = k * x;
    let bad = f + f * r;
    der x = v;
    der v = 0.0;
}
",
    );
    let e = one(&d, "adding N·m to N");
    let (lc, help) = at(&d, "adding N·m to N");
    assert_eq!(lc, (7, 19), "the offending operand `f * r`");
    assert_eq!(e.primary.text, "this is N·m");
    assert_eq!(e.secondary.len(), 1);
    assert_eq!(e.secondary[0].text, "this is N");
    assert!(help.unwrap().contains("units must agree"));
    let r = d.render();
    assert!(
        r.contains("this is N·m") && r.contains("this is N"),
        "both spans and units are shown:\n{r}"
    );
}

#[test]
fn subtracting_comparing_and_min_max_check_units() {
    let d = errors(
        "model m {
    param a = 1.0 [m];
    param b = 2.0 [s];
    state x = 0.0 [m];
    der x = if a - b > 0.0 { 0.0 } else { 0.0 };
    output o = if a > b { a } else { a } [m];
    output p = a.max(b) [m];
    output q = atan2(a, b) [1];
}
",
    );
    assert_eq!(at(&d, "subtracting s from m").0, (5, 20));
    assert_eq!(at(&d, "comparing m with s").0, (6, 23));
    assert_eq!(
        at(&d, "the arguments of `max` have different units: m and s").0,
        (7, 22)
    );
    assert_eq!(
        at(&d, "the arguments of `atan2` have different units: m and s").0,
        (8, 25)
    );
}

#[test]
fn transcendental_arguments_must_be_dimensionless() {
    let d = errors(
        "model m {
    param l = 1.0 [m];
    param w = 2.0 [1/s];
    state x = 0.0 [m];
    der x = l * w * (l.sin() + (w * t).cos() + (l / 1.0[m]).exp() + l.ln());
}
",
    );
    let (lc, _) = at(
        &d,
        "the argument of `sin` must be dimensionless, but it is m",
    );
    assert_eq!(lc, (5, 22));
    assert_eq!(
        at(
            &d,
            "the argument of `ln` must be dimensionless, but it is m"
        )
        .0,
        (5, 69)
    );
    // w t and l / 1 m are pure numbers: no error for cos and exp.
    assert_eq!(d.len(), 2, "{}", d.render());
}

#[test]
fn der_has_the_unit_of_its_state_per_second() {
    let d = errors(
        "model m {
    param k = 100.0 [N/m];
    param mass = 10.0 [kg];
    state x = 0.0 [m];
    state v = 0.0 [m/s];
    der x = v;
    der v = k * x;
}
",
    );
    let e = one(
        &d,
        "`der v` must be m/s^2 (the unit of `v` per second), but it is N",
    );
    assert_eq!(e.secondary[0].text, "`v` is m/s");
    assert_eq!(at(&d, "`der v` must be").0, (7, 13));
    assert_eq!(d.len(), 1, "{}", d.render());
}

#[test]
fn declared_units_of_lets_outputs_and_consts_are_checked() {
    let d = errors(
        "const g = 9.81 [m/s^2];
const bad_const = 2.0 * g [m/s];
model m {
    param mass = 10.0 [kg];
    state v = 0.0 [m/s];
    let w = mass * g [N];
    let p = w * v [N];
    der v = -g;
    output e = mass * v [J];
}
",
    );
    assert_eq!(
        at(
            &d,
            "`bad_const` is declared [m/s], but its expression is m/s^2"
        )
        .0,
        (2, 19)
    );
    assert_eq!(
        at(&d, "`p` is declared [N], but its expression is N·m/s").0,
        (7, 13)
    );
    assert_eq!(
        at(&d, "`e` is declared [J], but its expression is N·s").0,
        (9, 16)
    );
    assert_eq!(d.len(), 3, "{}", d.render());
}

#[test]
fn units_flow_through_fns_and_name_the_call() {
    let d = errors(
        "fn spring(k, x, c, v) { k * x + c * v }
model m {
    param k = 100.0 [N/m];
    param c = 10.0 [N/m];
    state x = 0.0 [m];
    state v = 0.0 [m/s];
    der x = v;
    der v = spring(k, x, c, v) / 1.0[kg];
}
",
    );
    let (lc, help) = at(&d, "adding N/s to N");
    assert_eq!(lc, (1, 33), "inside the fn body");
    let help = help.unwrap();
    assert!(
        help.contains("the call of `spring` at") && help.contains("inline.model:8:13"),
        "{help}"
    );
}

#[test]
fn sqrt_and_pow_keep_whole_units() {
    let d = errors(
        "model m {
    param a = 4.0 [m^2];
    param l = 2.0 [m];
    param y = 1.0 [s];
    state x = 0.0 [m];
    der x = (a.sqrt() + l.sqrt() + pow(a, 1.5) / a + pow(l, y) + pow(l, 0.3)) / 1.0[s];
}
",
    );
    assert_eq!(at(&d, "`sqrt` of m: the result").0, (6, 25));
    assert_eq!(
        at(&d, "the exponent of `pow` must be dimensionless").0,
        (6, 61)
    );
    assert_eq!(at(&d, "`pow` of m needs a constant exponent").0, (6, 70));
    assert_eq!(d.len(), 3, "{}", d.render());
}

#[test]
fn parameter_bounds_are_parsed_and_the_default_must_lie_inside() {
    let d = errors(
        "model m {
    param k = 0.0 [N/m] in (0, inf);
    param mu = 2.0 in (0, 2];
    param c = 1.0 in [1, 0];
    param e = 1.0 in (0, x);
    state v = 0.0 in (0, 1);
    der v = -k * v * mu;
}
",
    );
    let ((line, col), help) = at(&d, "the default 0 of `k` is outside its bounds (0, inf)");
    assert_eq!((line, col), (2, 15));
    assert!(help.unwrap_or_default().contains("widen the bounds"));
    assert_eq!(at(&d, "must not exceed the upper bound").0, (4, 22));
    assert_eq!(at(&d, "a bound is a number").0, (5, 26));
    assert_eq!(at(&d, "only a `param` has bounds").0, (6, 19));
    // `mu = 2.0 in (0, 2]`: the closed end admits the default; the rejected `state v`
    // leaves its `der` without a state.
    at(&d, "`der` of unknown state `v`");
    assert_eq!(d.len(), 5, "{}", d.render());
}

#[test]
fn cbrt_takes_a_third_of_each_exponent() {
    // cbrt(m^3) is m, so this sum checks; cbrt(m^2) has no whole unit.
    let d = errors(
        "model m {
    param v = 8.0 [m^3];
    param a = 4.0 [m^2];
    state x = 0.0 [m];
    der x = (v.cbrt() + cbrt(a)) / 1.0[s];
}
",
    );
    let ((line, col), help) = at(&d, "`cbrt` of m^2: the result");
    assert_eq!((line, col), (5, 30));
    assert!(help.unwrap_or_default().contains("multiple of 3"));
    assert_eq!(d.len(), 1, "{}", d.render());
}

#[test]
fn units_of_number_literals_parse_and_are_checked() {
    let d = errors(
        "model m {
    state x = 0.0 [m];
    der x = 1.0[m/s] + 2.0[kg];
    output o = 3.0[furlong] [1];
}
",
    );
    assert_eq!(at(&d, "adding kg to m/s").0, (3, 24));
    assert_eq!(at(&d, "unknown unit `furlong`").0, (4, 20));
}

#[test]
fn bare_literals_adapt_and_unannotated_names_are_not_errors() {
    // 9.81 takes m/s^2 in the sum; 2.0 scales; `free` has no unit, so anything goes.
    let ok = compile_source(
        &specs().join("inline.model"),
        "model m {
    param free = 1.0;
    param mass = 2.0 [kg];
    state v = 0.0 [m/s];
    der v = 2.0 * (free * v - 9.81) + (mass / mass) * (9.81 - 1.0[m/s^2]) + 0.0;
    output kin = 0.5 * mass * v.powi(2) [J];
    output neg = -v.abs().max(1.0) [m/s];
}
",
        &CompileOptions::default(),
    );
    assert!(
        ok.is_ok(),
        "{}",
        ok.err().map(|e| e.to_string()).unwrap_or_default()
    );
}

/// Units are opt-in per model: without any annotation (its items, and the consts and fns
/// it reaches) `t` is unitless and nothing is checked.
#[test]
fn a_model_without_units_checks_none_and_t_is_unitless() {
    let prothero_robinson = "model pr {
    param lambda = -1000.0;
    state y = 0.0;
    der y = lambda * (y - t.sin()) + t.cos();
}";
    let c = compile_source(
        &specs().join("inline.model"),
        prothero_robinson,
        &CompileOptions::default(),
    )
    .expect("an unannotated model compiles");
    let m = c.model.expect("a model");
    // The IR interpreter: y' at y = sin t is cos t.
    let t = 0.7f64;
    let dy = m.eval_artifact(
        symdyn_codegen::Artifact::Rhs,
        t,
        &[t.sin()],
        &[],
        &[-1000.0],
    );
    assert!((dy[0] - t.cos()).abs() < 1e-12);
}

/// One annotation anywhere turns checking on, and `t` is seconds again.
#[test]
fn one_annotation_turns_units_on_with_t_in_seconds() {
    for (what, spec) in [
        (
            "a param unit",
            "model pr {
    param lambda = -1000.0 [1/s];
    state y = 0.0;
    der y = lambda * (y - t.sin()) + t.cos();
}",
        ),
        (
            "a unit literal",
            "model pr {
    param lambda = -1000.0;
    state y = 0.0;
    der y = lambda * (y - t.sin()) + t.cos() + 0.0[1/s];
}",
        ),
        (
            "a const with a unit, reached through a fn",
            "const w = 2.0 [1/s];
fn rate(x) { x * w }
model pr {
    state y = 0.0;
    der y = rate(y) + t.sin();
}",
        ),
    ] {
        let d = errors(spec);
        assert!(
            d.items
                .iter()
                .any(|i| i.message.contains("dimensionless") && i.message.contains("s")),
            "{what}: expected `t.sin()` to be checked:\n{}",
            d.render()
        );
    }
}
