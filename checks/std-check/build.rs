//! The builtins spec (every builtin and expression form) generated for `std` through
//! the build API: as is, with every body chunked into functions of 4 statements (the
//! chunking machinery on every form: selects, booleans across chunks), and with
//! symdyn's inline maths kernels.

use symdyn_codegen::Builder;

fn main() -> Result<(), symdyn_codegen::BuildError> {
    let spec = "../../tests/specs/builtins.model";
    Builder::new(spec)
        .inline_maths(false)
        .write_to_out_dir("builtins.rs")?;
    Builder::new(spec)
        .inline_maths(false)
        .chunk(4)
        .module("builtins_chunked")
        .write_to_out_dir("builtins_chunked.rs")?;
    Builder::new(spec)
        .module("builtins_inline")
        .write_to_out_dir("builtins_inline.rs")?;
    Ok(())
}
