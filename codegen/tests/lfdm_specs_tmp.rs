#[test]
fn compile_lfdm() {
    for f in ["sedan18", "hmmwv18"] {
        let p = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(format!("../model-spec/lfdm/{f}.model"));
        match symdyn_codegen::compile_file(&p, &symdyn_codegen::CompileOptions::default()) {
            Ok(c) => {
                let m = c.model.unwrap();
                println!("{f}: {} states {} inputs {} params jac {} positions {:?}", m.states.len(), m.inputs.len(), m.params.len(), m.jac.len(), m.positions);
                let r = symdyn_codegen::emit::standalone_in(symdyn_codegen::emit::Lang::Rust, &m, &Default::default());
                std::fs::write(format!("/tmp/cg/{f}.rs"), r).unwrap();
            }
            Err(e) => panic!("{e}"),
        }
    }
}
