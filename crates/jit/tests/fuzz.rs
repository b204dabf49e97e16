//! The reliability fuzzer's mutated specs through the run-time backend: every shipped
//! spec, mutated, compiles to an error or to functions that evaluate at X0; never a
//! panic, never a hang.

use std::path::{Path, PathBuf};

use proptest::strategy::{Strategy, ValueTree};
use proptest::test_runner::{Config, RngAlgorithm, TestRng, TestRunner};
use symdyn_jit::{JitModel, JitOptions};

#[path = "../../../codegen/tests/mutator/mod.rs"]
mod mutator;
use mutator::{guarded, mutate, mutations, shipped_specs};

/// Cases in the test suite.
const CASES: usize = 48;

/// Compiles `text`; an accepted model's every function is called at X0.
fn case(path: PathBuf, text: String) -> Result<bool, String> {
    guarded(move || {
        let opts = JitOptions::default();
        let m = match JitModel::compile_source(&path, &text, &opts) {
            Ok(m) => m,
            Err(e) => {
                if e.to_string().is_empty() {
                    return Err("an empty error".to_string());
                }
                return Ok(false);
            }
        };
        let (n, nu, np, ny) = (m.n_states(), m.n_inputs(), m.n_params(), m.n_outputs());
        let (x, p) = (m.x0().to_vec(), m.param_defaults().to_vec());
        let u = vec![0.1; nu];
        let e = |e: symdyn_jit::ShapeError| e.to_string();
        m.rhs(0.0, &x, &u, &p, &mut vec![0.0; n]).map_err(e)?;
        m.jacobian(0.0, &x, &u, &p, &mut vec![0.0; n * n])
            .map_err(e)?;
        m.input_jacobian(0.0, &x, &u, &p, &mut vec![0.0; n * nu])
            .map_err(e)?;
        m.outputs(0.0, &x, &u, &p, &mut vec![0.0; ny]).map_err(e)?;
        m.output_jacobian(0.0, &x, &u, &p, &mut vec![0.0; ny * n])
            .map_err(e)?;
        if let Some(r) = m.param_jacobian(0.0, &x, &u, &p, &mut vec![0.0; n * np]) {
            r.map_err(e)?;
        }
        m.validate_params(&p).map_err(e)?;
        Ok(true)
    })?
}

#[test]
fn mutated_shipped_specs_compile_or_fail_cleanly() {
    let texts = shipped_specs(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../../model-spec"));
    assert!(texts.len() >= 20);
    let seed = 0x5eed_f00d_u64;
    let mut bytes = [0u8; 32];
    bytes[..8].copy_from_slice(&seed.to_le_bytes());
    let mut runner = TestRunner::new_with_rng(
        Config::default(),
        TestRng::from_seed(RngAlgorithm::ChaCha, &bytes),
    );
    let strategy = (0..texts.len(), mutations());
    let mut accepted = 0;
    for k in 0..CASES {
        let (i, edits) = strategy.new_tree(&mut runner).expect("a case").current();
        let (path, text) = &texts[i];
        match case(path.clone(), mutate(text, &edits)) {
            Ok(a) => accepted += usize::from(a),
            Err(e) => panic!("case {k} ({}, {edits:?}): {e}", path.display()),
        }
    }
    eprintln!("{CASES} mutated specs, {accepted} accepted");
}
