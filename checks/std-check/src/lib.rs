//! The builtins spec (`tests/specs/builtins.model`) generated for `std` at build time
//! (`build.rs`): [`builtins`] as is, [`builtins_chunked`] with every body split into
//! chunks of 4 statements, [`builtins_inline`] with symdyn's inline maths kernels. It is
//! not in the models crate's registry (it is a test spec, not a model), so the root
//! crate's tests reach it here.

include!(concat!(env!("OUT_DIR"), "/builtins.rs"));
include!(concat!(env!("OUT_DIR"), "/builtins_chunked.rs"));
include!(concat!(env!("OUT_DIR"), "/builtins_inline.rs"));
