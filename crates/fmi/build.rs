//! The quarter car that this crate's own build binds `fmi2.rs` to (for its lint, tests and
//! bench), generated at build time from the spec in the package (`quarter_car.model`, a
//! link to `model-spec/` in the repository), so the published crate builds on its own.
//! And the tests' importer logger, in C because the FMI logger is C-variadic: linked into
//! the test binaries only.

fn main() -> Result<(), symdyn_codegen::BuildError> {
    symdyn_codegen::Builder::new("quarter_car.model")
        .module("quarter_car")
        .write_to_out_dir("quarter_car.rs")?;

    println!("cargo:rerun-if-changed=tests/logger.c");
    // Only the tests need it: a build without a C compiler still builds the library.
    match cc::Build::new()
        .file("tests/logger.c")
        .warnings(true)
        .cargo_metadata(false)
        .try_compile_intermediates()
    {
        Ok(objects) => {
            for o in objects {
                println!("cargo:rustc-link-arg-tests={}", o.display());
            }
        }
        Err(e) => println!("cargo:warning=no C compiler for the tests' FMI logger: {e}"),
    }
    Ok(())
}
