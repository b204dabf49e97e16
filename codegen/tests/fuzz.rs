//! Fuzzing the front end on stable Rust: a grammar-aware generator of spec text
//! (proptest strategies) and a mutator of the shipped specs. Properties:
//!
//! - `compile_source` (check) and emission (codegen, Rust and C) never panic and never
//!   hang (each case runs on a thread with a deadline);
//! - a spec that compiles evaluates the same simplified (what is emitted) as lowered (the
//!   IR interpreter on the spec as written), at random points.
//!
//! The suite runs a small fixed number of cases. `SYMDYN_FUZZ_SECS=600 cargo test
//! --release -p symdyn-codegen --test fuzz -- --nocapture` runs each part for that many
//! seconds instead and prints cases per minute; `SYMDYN_FUZZ_SEED` picks another seed.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use proptest::prelude::*;
use proptest::strategy::ValueTree;
use proptest::test_runner::{Config, RngAlgorithm, TestRng, TestRunner};
use symdyn_codegen::emit::{standalone_in, Lang};
use symdyn_codegen::{compile_source, Artifact, CompileOptions, EmitOptions, Model};

/// The mutator and the deadline, shared with the run-time backend's fuzz test.
mod mutator;
use mutator::{guarded, mutate, mutations, shipped_specs};

/// Cases per part in the test suite, when no time budget is given.
const CASES: usize = 48;

fn budget() -> Option<Duration> {
    let s = std::env::var("SYMDYN_FUZZ_SECS").ok()?;
    let secs: f64 = s.parse().expect("SYMDYN_FUZZ_SECS is a number of seconds");
    Some(Duration::from_secs_f64(secs))
}

fn runner() -> TestRunner {
    let seed: u64 = std::env::var("SYMDYN_FUZZ_SEED")
        .ok()
        .map_or(0x5eed_f00d, |s| {
            s.parse().expect("SYMDYN_FUZZ_SEED is an integer")
        });
    let mut bytes = [0u8; 32];
    bytes[..8].copy_from_slice(&seed.to_le_bytes());
    TestRunner::new_with_rng(
        Config::default(),
        TestRng::from_seed(RngAlgorithm::ChaCha, &bytes),
    )
}

/// An expression over the names a generated model declares (and some it does not).
fn expr() -> impl Strategy<Value = String> {
    let leaf = prop_oneof![
        4 => prop::sample::select(vec!["x0", "x1", "x2", "u0", "p0", "t", "PI", "k"]).prop_map(String::from),
        1 => prop::sample::select(vec!["nope", "der", "state", "true"]).prop_map(String::from),
        4 => prop::sample::select(vec!["0.5", "2.0", "1e-3", "3", "0.0", "1e300", "7.5e-310", "2.0[m]", "1.0[s]"])
            .prop_map(String::from),
    ];
    leaf.prop_recursive(5, 48, 4, |inner| {
        let op2 = prop::sample::select(vec![
            "+", "-", "*", "/", "<", ">", "<=", ">=", "==", "!=", "&&", "||", "^", "%",
        ]);
        let f1 = prop::sample::select(vec![
            "sin", "cos", "tan", "exp", "ln", "sqrt", "abs", "tanh", "atan", "asin", "signum",
            "cbrt", "floor", "bogus",
        ]);
        let f2 = prop::sample::select(vec!["atan2", "min", "max", "pow", "hypot", "powi"]);
        prop_oneof![
            3 => (inner.clone(), op2, inner.clone()).prop_map(|(a, o, b)| format!("({a} {o} {b})")),
            1 => inner.clone().prop_map(|a| format!("-{a}")),
            1 => inner.clone().prop_map(|a| format!("!{a}")),
            2 => (f1.clone(), inner.clone()).prop_map(|(f, a)| format!("{f}({a})")),
            1 => (f1, inner.clone()).prop_map(|(f, a)| format!("{a}.{f}()")),
            2 => (f2, inner.clone(), inner.clone()).prop_map(|(f, a, b)| format!("{f}({a}, {b})")),
            1 => (inner.clone(), -4i32..5).prop_map(|(a, n)| format!("{a}.powi({n})")),
            2 => (inner.clone(), inner.clone(), inner.clone(), inner.clone())
                .prop_map(|(c, d, a, b)| format!("if {c} > {d} {{ {a} }} else {{ {b} }}")),
            1 => (inner.clone(), inner.clone()).prop_map(|(a, b)| format!("{{ let k = {a}; k * {b} }}")),
            1 => (inner.clone(), inner).prop_map(|(a, b)| format!("({a}, {b})")),
        ]
    })
}

/// A well-formed numeric expression (names declared, arguments in range of meaning
/// but not of value): what a spec-writing tool emits, so most of these specs compile.
fn num_expr() -> impl Strategy<Value = String> {
    let leaf = prop_oneof![
        3 => prop::sample::select(vec!["x0", "x1", "x2", "u0", "p0", "t", "PI", "k"]).prop_map(String::from),
        2 => prop::sample::select(vec!["0.5", "2.0", "1e-3", "3.0", "0.0", "1.25e2"]).prop_map(String::from),
    ];
    leaf.prop_recursive(5, 40, 3, |inner| {
        let op2 = prop::sample::select(vec!["+", "-", "*", "/"]);
        let cmp = prop::sample::select(vec!["<", ">", "<=", ">="]);
        let f1 = prop::sample::select(vec![
            "sin", "cos", "tanh", "atan", "abs", "signum", "cbrt", "exp", "sqrt", "ln",
        ]);
        let f2 = prop::sample::select(vec!["atan2", "min", "max", "hypot", "pow"]);
        prop_oneof![
            4 => (inner.clone(), op2, inner.clone()).prop_map(|(a, o, b)| format!("({a} {o} {b})")),
            1 => inner.clone().prop_map(|a| format!("-{a}")),
            2 => (f1.clone(), inner.clone()).prop_map(|(f, a)| format!("{f}({a})")),
            1 => (f1, inner.clone()).prop_map(|(f, a)| format!("{a}.{f}()")),
            2 => (f2, inner.clone(), inner.clone()).prop_map(|(f, a, b)| format!("{f}({a}, {b})")),
            1 => (inner.clone(), -3i32..4).prop_map(|(a, n)| format!("{a}.powi({n})")),
            2 => (inner.clone(), cmp, inner.clone(), inner.clone(), inner.clone())
                .prop_map(|(c, o, d, a, b)| format!("if {c} {o} {d} {{ {a} }} else {{ {b} }}")),
            1 => (inner.clone(), inner).prop_map(|(a, b)| format!("{{ let q = {a}; q * {b} }}")),
        ]
    })
}

/// A well-formed spec of three states over [`num_expr`].
fn good_spec() -> impl Strategy<Value = String> {
    (prop::collection::vec(num_expr(), 3), num_expr(), num_expr()).prop_map(|(ders, k, out)| {
        let mut s = String::from(
            "model fuzz {\n    input u0;\n    param p0 = 1.5 in (0, 10);\n    state x0 = 0.1;\n    state x1 = 0.2;\n    state x2 = 0.3;\n",
        );
        // `k` in its own definition would be a (rightly rejected) cycle.
        s.push_str(&format!("    let k = {};\n", k.replace('k', "x0")));
        for (i, d) in ders.iter().enumerate() {
            s.push_str(&format!("    der x{i} = {d};\n"));
        }
        s.push_str(&format!("    output y = {out};\n}}\n"));
        s
    })
}

/// A whole spec: one to three states (a `der` each, sometimes missing or doubled), an
/// input, a bounded parameter, a model-level `let`, an output, sometimes units.
fn spec() -> impl Strategy<Value = String> {
    (
        1usize..4,
        prop::collection::vec(expr(), 3),
        expr(),
        expr(),
        any::<bool>(),
        0u8..4,
    )
        .prop_map(|(n, ders, k, out, units, quirk)| {
            let unit = if units { " [m]" } else { "" };
            let mut s =
                String::from("model fuzz {\n    input u0;\n    param p0 = 1.5 in (0, 10);\n");
            for i in 0..n {
                s.push_str(&format!("    state x{i} = 0.{i}{unit};\n"));
            }
            s.push_str(&format!("    let k = {k};\n"));
            for (i, d) in ders.iter().enumerate().take(n) {
                if quirk == 1 && i == n - 1 {
                    continue; // a state without `der`
                }
                s.push_str(&format!("    der x{i} = {d};\n"));
            }
            if quirk == 2 {
                s.push_str("    der x0 = 1.0;\n"); // a second `der`
            }
            s.push_str(&format!("    output y = {out};\n"));
            if quirk == 3 {
                s.push_str("    let k = 2.0;\n"); // a duplicate name
            }
            s.push_str("}\n");
            s
        })
}

/// Compiles and emits `text` (as the file `path`); for an accepted model, checks the
/// simplified artifacts against the lowered spec. `Ok(true)` when the spec was accepted.
fn case(path: PathBuf, text: String) -> Result<bool, String> {
    guarded(move || {
        let Ok(c) = compile_source(&path, &text, &CompileOptions::default()) else {
            return Ok(false);
        };
        let Some(m) = c.model else { return Ok(true) };
        for lang in [Lang::Rust, Lang::C] {
            let code = standalone_in(lang, &m, &EmitOptions::default());
            if code.is_empty() {
                return Err(format!("empty {lang:?} output"));
            }
        }
        agree(&m).map(|()| true)
    })?
}

/// The simplified rhs, fused rhs and outputs equal the lowered ones at a few points,
/// under the contract of `simplify` and then some: at points where every intermediate
/// value of the lowered spec is finite and below 1e8 in magnitude (the contract says
/// 1e100, but `cos` of 1e55 has no correct digits left to compare: a reassociation moves
/// the argument by an ulp, i.e. by 1e39). (Outside the contract they may differ,
/// and do: `0 * x -> 0` drops the sign of a zero, so `1 / (0 * -x)` is +inf lowered
/// and -inf simplified, which a comparison then turns into different branches. The
/// fuzzer found that one.)
fn agree(m: &Model) -> Result<(), String> {
    let p: Vec<f64> = m.params.iter().map(|v| v.value).collect();
    let u = vec![0.3; m.inputs.len()];
    for k in 0..3 {
        let x: Vec<f64> = (0..m.states.len())
            .map(|i| 0.37 * (k as f64 + 1.0) - 0.61 * i as f64)
            .collect();
        let t = 0.25 * k as f64;
        let mut roots = m.rhs.clone();
        roots.extend_from_slice(&m.output_ids);
        let all = m.graph.reachable(&roots);
        let tame = m
            .eval(&all, t, &x, &u, &p)
            .iter()
            .all(|v| v.is_finite() && v.abs() < 1e8);
        if !tame {
            continue;
        }
        let lowered = m.eval(&m.rhs, t, &x, &u, &p);
        let lowered_y = m.eval(&m.output_ids, t, &x, &u, &p);
        let rhs = m.eval_artifact(Artifact::Rhs, t, &x, &u, &p);
        let fused = m.eval_artifact(Artifact::RhsAndJacobian, t, &x, &u, &p);
        let y = m.eval_artifact(Artifact::Outputs, t, &x, &u, &p);
        let pairs = lowered
            .iter()
            .zip(&rhs)
            .chain(lowered.iter().zip(&fused))
            .chain(lowered_y.iter().zip(&y));
        for (want, got) in pairs {
            if want.is_finite() && want.abs() < 1e12 {
                let ok = (want - got).abs() <= 1e-6 * (1.0 + want.abs());
                if !ok {
                    return Err(format!("at x = {x:?}: simplified {got} vs lowered {want}"));
                }
            }
        }
    }
    Ok(())
}

/// Draws cases from `strategy` until the budget (or [`CASES`]) is spent; fails with the
/// first case that breaks a property. Returns (cases, accepted, seconds).
fn fuzz<S: Strategy<Value: std::fmt::Debug + Clone>>(
    name: &str,
    strategy: S,
    mut run: impl FnMut(S::Value) -> Result<bool, String>,
) {
    let mut runner = runner();
    let budget = budget();
    let start = Instant::now();
    let (mut n, mut accepted) = (0usize, 0usize);
    loop {
        match budget {
            Some(b) if start.elapsed() >= b => break,
            None if n >= CASES => break,
            _ => {}
        }
        let v = strategy.new_tree(&mut runner).expect("a case").current();
        match run(v.clone()) {
            Ok(a) => accepted += usize::from(a),
            Err(e) => panic!("{name}, case {n}: {e}\n{v:?}"),
        }
        n += 1;
    }
    let secs = start.elapsed().as_secs_f64();
    eprintln!(
        "{name}: {n} cases ({accepted} accepted) in {secs:.1} s, {:.0} cases per minute",
        n as f64 / secs.max(1e-9) * 60.0
    );
    assert!(n > 0);
}

#[test]
fn generated_specs_never_crash_and_accepted_ones_agree() {
    fuzz("grammar, well-formed", good_spec(), |text| {
        case(PathBuf::from("fuzz.model"), text)
    });
    fuzz("grammar, anything", spec(), |text| {
        case(PathBuf::from("fuzz.model"), text)
    });
}

#[test]
fn mutated_shipped_specs_never_crash() {
    let texts = shipped_specs(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../model-spec"));
    assert!(texts.len() >= 20);
    let n = texts.len();
    fuzz("mutator", (0..n, mutations()), |(k, edits)| {
        let (path, text) = &texts[k];
        case(path.clone(), mutate(text, &edits))
    });
}

/// The generators reach what they should: the well-formed ones mostly compile (so the
/// agreement is exercised), the free ones mostly do not (so the error paths are).
#[test]
fn the_generators_make_good_and_bad_specs() {
    let mut runner = runner();
    let mut accepted = |s: &mut dyn FnMut(&mut TestRunner) -> String| {
        (0..64)
            .filter(|_| {
                let text = s(&mut runner);
                compile_source(Path::new("fuzz.model"), &text, &CompileOptions::default()).is_ok()
            })
            .count()
    };
    let good = accepted(&mut |r| good_spec().new_tree(r).unwrap().current());
    let any = accepted(&mut |r| spec().new_tree(r).unwrap().current());
    assert!(good >= 56, "{good} of 64 well-formed specs compile");
    assert!(any <= 32, "{any} of 64 free specs compile");
}
