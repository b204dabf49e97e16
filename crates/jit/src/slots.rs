//! A run-time model as a [`ModelInfo`], the registry's entry type that every tool takes.
//!
//! A `ModelInfo` holds plain `fn` pointers, which carry no data, so a compiled model
//! cannot hand out its own. Instead there are [`SLOTS`] sets of functions, set `K`
//! calling whatever model occupies slot `K`; a model takes the next free slot when asked
//! for its `ModelInfo` and keeps it for the life of the process (the `ModelInfo` is
//! `'static`, and so are the names it points to). The cost is one atomic load and one
//! indirect call per evaluation.

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Mutex, OnceLock};

use seq_macro::seq;
use symdyn_models_core::{
    ModelInfo, ParamBoundError, ParamJacobians, ShapeError, SliceFn, SliceFn2, ValidateFn,
};

use crate::JitModel;

/// How many run-time models one process can turn into a [`ModelInfo`].
pub const SLOTS: usize = 256;

static MODELS: [OnceLock<JitModel>; SLOTS] = [const { OnceLock::new() }; SLOTS];
static NEXT: AtomicUsize = AtomicUsize::new(0);
/// `ModelInfo`s already made, by the address of their model, so that asking twice
/// takes one slot.
static MADE: Mutex<Vec<(usize, &'static ModelInfo)>> = Mutex::new(Vec::new());

/// A string that lives as long as the process (a `ModelInfo`'s names are `'static`).
pub(crate) fn leak_str(s: &str) -> &'static str {
    Box::leak(s.to_string().into_boxed_str())
}

pub(crate) fn leak_strs(v: impl Iterator<Item = String>) -> &'static [&'static str] {
    Box::leak(
        v.map(|s| leak_str(&s))
            .collect::<Vec<_>>()
            .into_boxed_slice(),
    )
}

fn leak<T: Clone>(v: &[T]) -> &'static [T] {
    Box::leak(v.to_vec().into_boxed_slice())
}

/// No model in the slot: impossible for a slot whose `ModelInfo` exists.
const EMPTY: ShapeError = ShapeError {
    what: "model",
    expected: 1,
    found: 0,
};

fn model<const K: usize>() -> Result<&'static JitModel, ShapeError> {
    MODELS[K].get().ok_or(EMPTY)
}

/// The trampolines of slot `K`: each calls the same function of the model in the slot.
macro_rules! trampolines {
    ($($f:ident),*; $($f2:ident),*; $($opt:ident),*) => {
        $(
            fn $f<const K: usize>(
                t: f64,
                x: &[f64],
                u: &[f64],
                p: &[f64],
                o: &mut [f64],
            ) -> Result<(), ShapeError> {
                model::<K>()?.$f(t, x, u, p, o)
            }
        )*
        $(
            fn $f2<const K: usize>(
                t: f64,
                x: &[f64],
                u: &[f64],
                p: &[f64],
                d: &mut [f64],
                o: &mut [f64],
            ) -> Result<(), ShapeError> {
                model::<K>()?.$f2(t, x, u, p, d, o)
            }
        )*
        $(
            fn $opt<const K: usize>(
                t: f64,
                x: &[f64],
                u: &[f64],
                p: &[f64],
                o: &mut [f64],
            ) -> Result<(), ShapeError> {
                model::<K>()?.$opt(t, x, u, p, o).unwrap_or(Err(EMPTY))
            }
        )*
    };
}

trampolines!(
    rhs, jacobian, jacobian_sparse, input_jacobian, outputs, output_jacobian,
    output_input_jacobian;
    rhs_and_jacobian, rhs_and_jacobian_sparse;
    param_jacobian, output_param_jacobian
);

fn validate<const K: usize>(p: &[f64]) -> Result<Option<ParamBoundError>, ShapeError> {
    model::<K>()?.validate_params(p)
}

/// The functions of one slot.
#[derive(Clone, Copy)]
struct SlotFns {
    rhs: SliceFn,
    jacobian: SliceFn,
    jacobian_sparse: SliceFn,
    input_jacobian: SliceFn,
    outputs: SliceFn,
    output_jacobian: SliceFn,
    output_input_jacobian: SliceFn,
    param_jacobian: SliceFn,
    output_param_jacobian: SliceFn,
    rhs_and_jacobian: SliceFn2,
    rhs_and_jacobian_sparse: SliceFn2,
    validate: ValidateFn,
}

impl SlotFns {
    const fn of<const K: usize>() -> SlotFns {
        SlotFns {
            rhs: rhs::<K>,
            jacobian: jacobian::<K>,
            jacobian_sparse: jacobian_sparse::<K>,
            input_jacobian: input_jacobian::<K>,
            outputs: outputs::<K>,
            output_jacobian: output_jacobian::<K>,
            output_input_jacobian: output_input_jacobian::<K>,
            param_jacobian: param_jacobian::<K>,
            output_param_jacobian: output_param_jacobian::<K>,
            rhs_and_jacobian: rhs_and_jacobian::<K>,
            rhs_and_jacobian_sparse: rhs_and_jacobian_sparse::<K>,
            validate: validate::<K>,
        }
    }
}

seq!(K in 0..256 {
    static FNS: [SlotFns; SLOTS] = [#(SlotFns::of::<K>(),)*];
});

/// The `ModelInfo` of `m`: its slot's, made on the first call.
pub(crate) fn register(m: &JitModel) -> Result<&'static ModelInfo, String> {
    let key = std::sync::Arc::as_ptr(&m.inner) as usize;
    let mut made = MADE.lock().unwrap_or_else(|p| p.into_inner());
    if let Some((_, info)) = made.iter().find(|(k, _)| *k == key) {
        return Ok(info);
    }
    let k = NEXT.fetch_add(1, Ordering::Relaxed);
    if k >= SLOTS {
        return Err(format!(
            "more than {SLOTS} run-time models in one process: `{}` cannot be loaded",
            m.name()
        ));
    }
    MODELS[k]
        .set(m.clone())
        .map_err(|_| "a run-time model slot was taken twice".to_string())?;
    let f = FNS[k];
    let meta = m.meta();
    let names = |v: &[crate::Var]| leak_strs(v.iter().map(|v| v.name.clone()));
    let units = |v: &[crate::Var]| leak_strs(v.iter().map(|v| v.unit.clone()));
    let info: &'static ModelInfo = Box::leak(Box::new(ModelInfo {
        name: leak_str(&meta.name),
        spec: leak_str(&meta.spec),
        state_names: names(&meta.states),
        state_units: units(&meta.states),
        input_names: names(&meta.inputs),
        input_units: units(&meta.inputs),
        param_names: names(&meta.params),
        param_units: units(&meta.params),
        output_names: names(&meta.outputs),
        output_units: units(&meta.outputs),
        x0: leak(&meta.x0),
        param_defaults: leak(&meta.param_defaults),
        jac_pattern: leak(&meta.jac_pattern),
        rhs: f.rhs,
        jacobian: f.jacobian,
        jacobian_sparse: f.jacobian_sparse,
        input_jacobian: f.input_jacobian,
        outputs: f.outputs,
        rhs_and_jacobian: f.rhs_and_jacobian,
        rhs_and_jacobian_sparse: f.rhs_and_jacobian_sparse,
        input_jac_pattern: leak(&meta.input_jac_pattern),
        output_jac_pattern: leak(&meta.output_jac_pattern),
        output_input_jac_pattern: leak(&meta.output_input_jac_pattern),
        output_jacobian: f.output_jacobian,
        output_input_jacobian: f.output_input_jacobian,
        validate_params: f.validate,
        param_jacobians: m.has_param_jacobians().then(|| ParamJacobians {
            pattern: leak(&meta.param_jac_pattern),
            output_pattern: leak(&meta.output_param_jac_pattern),
            param_jacobian: f.param_jacobian,
            output_param_jacobian: f.output_param_jacobian,
        }),
        lanes: None,
    }));
    made.push((key, info));
    Ok(info)
}
