//! symdyn-models-core: the hand-written half of `symdyn-models`: the registry's types
//! ([`ModelInfo`], [`TypedModel`], [`LaneFns`], the shape errors) and the macros that
//! build a generated module's entry, re-exported there. A crate of its own so that clippy
//! lints it while the generated crate, twelve megabytes of emitted code, is skipped
//! (`#![allow(clippy::all)]` on a crate lets rustc drop those lint passes: 77 s -> 26 s
//! of `cargo clippy`).
//!
//! Invariants: no allocation, no panic, `no_std`; nothing here knows a model (the
//! macros take the generated module as an argument).

#![no_std]

/// A slice had the wrong length for the model.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ShapeError {
    /// Which argument (`"x"`, `"u"`, `"p"`, `"dx"`, ...).
    pub what: &'static str,
    /// The length the model needs.
    pub expected: usize,
    /// The length given.
    pub found: usize,
}

impl core::fmt::Display for ShapeError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(
            f,
            "`{}` has length {}, the model needs {}",
            self.what, self.found, self.expected
        )
    }
}

/// A parameter outside its spec's bounds (the registry's copy of each model's
/// `ParamError`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ParamBoundError {
    /// Its index in `param_names`.
    pub index: usize,
    /// Its name.
    pub name: &'static str,
    /// The value given.
    pub value: f64,
    /// The lower bound.
    pub lo: f64,
    /// The upper bound.
    pub hi: f64,
    /// Whether the lower bound itself is allowed.
    pub lo_closed: bool,
    /// Whether the upper bound itself is allowed.
    pub hi_closed: bool,
}

impl core::fmt::Display for ParamBoundError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(
            f,
            "parameter `{}` = {} is outside its bounds {}{}, {}{}",
            self.name,
            self.value,
            if self.lo_closed { "[" } else { "(" },
            self.lo,
            self.hi,
            if self.hi_closed { "]" } else { ")" }
        )
    }
}

/// `Params::validate` of a model, on parameters as a slice.
pub type ValidateFn = fn(&[f64]) -> Result<Option<ParamBoundError>, ShapeError>;

/// A model's function taking slices: `(t, x, u, p, out)`.
pub type SliceFn = fn(f64, &[f64], &[f64], &[f64], &mut [f64]) -> Result<(), ShapeError>;

/// A model's fused function taking slices: `(t, x, u, p, dx, jac)`.
pub type SliceFn2 =
    fn(f64, &[f64], &[f64], &[f64], &mut [f64], &mut [f64]) -> Result<(), ShapeError>;

/// A generated model, described at run time.
#[derive(Clone, Copy, Debug)]
pub struct ModelInfo {
    /// Model (and module) name.
    pub name: &'static str,
    /// Spec file, relative to `model-spec/`.
    pub spec: &'static str,
    /// State names.
    pub state_names: &'static [&'static str],
    /// State units.
    pub state_units: &'static [&'static str],
    /// Input names.
    pub input_names: &'static [&'static str],
    /// Input units.
    pub input_units: &'static [&'static str],
    /// Parameter names.
    pub param_names: &'static [&'static str],
    /// Parameter units.
    pub param_units: &'static [&'static str],
    /// Output names.
    pub output_names: &'static [&'static str],
    /// Output units.
    pub output_units: &'static [&'static str],
    /// Initial state.
    pub x0: &'static [f64],
    /// Default parameters.
    pub param_defaults: &'static [f64],
    /// Structural non-zeros of the state Jacobian.
    pub jac_pattern: &'static [(usize, usize)],
    /// `rhs`: out = dx (length N_STATES).
    pub rhs: SliceFn,
    /// `jacobian`: out = row-major N_STATES x N_STATES.
    pub jacobian: SliceFn,
    /// `jacobian_sparse`: out = values in `jac_pattern` order.
    pub jacobian_sparse: SliceFn,
    /// `input_jacobian`: out = row-major N_STATES x N_INPUTS.
    pub input_jacobian: SliceFn,
    /// `outputs`: out = y (length N_OUTPUTS).
    pub outputs: SliceFn,
    /// `rhs_and_jacobian`: dx, and the dense Jacobian row-major.
    pub rhs_and_jacobian: SliceFn2,
    /// `rhs_and_jacobian_sparse`: dx, and the values in `jac_pattern` order.
    pub rhs_and_jacobian_sparse: SliceFn2,
    /// Structural non-zeros of the input Jacobian.
    pub input_jac_pattern: &'static [(usize, usize)],
    /// Structural non-zeros of the output Jacobian ∂y/∂x.
    pub output_jac_pattern: &'static [(usize, usize)],
    /// Structural non-zeros of ∂y/∂u.
    pub output_input_jac_pattern: &'static [(usize, usize)],
    /// `output_jacobian`: out = row-major N_OUTPUTS x N_STATES.
    pub output_jacobian: SliceFn,
    /// `output_input_jacobian`: out = row-major N_OUTPUTS x N_INPUTS.
    pub output_input_jacobian: SliceFn,
    /// `Params::validate`: `Ok(None)` when every parameter is inside its bounds.
    pub validate_params: ValidateFn,
    /// The parameter Jacobians; `None` for a model generated without them
    /// (`CompileOptions::no_param_jacobians`).
    pub param_jacobians: Option<ParamJacobians>,
    /// The ensemble functions (`NAME::lanes`); `None` for a model generated without them.
    pub lanes: Option<LaneFns>,
}

/// A model's parameter Jacobians, for forward sensitivities.
#[derive(Clone, Copy, Debug)]
pub struct ParamJacobians {
    /// Structural non-zeros of ∂dx/∂p.
    pub pattern: &'static [(usize, usize)],
    /// Structural non-zeros of ∂y/∂p.
    pub output_pattern: &'static [(usize, usize)],
    /// `param_jacobian`: out = row-major N_STATES x N_PARAMS.
    pub param_jacobian: SliceFn,
    /// `output_param_jacobian`: out = row-major N_OUTPUTS x N_PARAMS.
    pub output_param_jacobian: SliceFn,
}

impl ModelInfo {
    /// Number of states.
    pub fn n_states(&self) -> usize {
        self.state_names.len()
    }
    /// Number of inputs.
    pub fn n_inputs(&self) -> usize {
        self.input_names.len()
    }
    /// Number of parameters.
    pub fn n_params(&self) -> usize {
        self.param_names.len()
    }
    /// Number of outputs.
    pub fn n_outputs(&self) -> usize {
        self.output_names.len()
    }
}

/// `rhs` with parameters as an array: `(t, x, u, p, dx)`.
pub type ArrayRhs<const N: usize, const M: usize, const P: usize> =
    fn(f64, &[f64; N], &[f64; M], &[f64; P], &mut [f64; N]);
/// `jacobian` with parameters as an array: `(t, x, u, p, jac)`.
pub type ArrayJac<const N: usize, const M: usize, const P: usize> =
    fn(f64, &[f64; N], &[f64; M], &[f64; P], &mut [[f64; N]; N]);

/// `input_jacobian` with parameters as an array: `(t, x, u, p, b)`.
pub type ArrayInputJac<const N: usize, const M: usize, const P: usize> =
    fn(f64, &[f64; N], &[f64; M], &[f64; P], &mut [[f64; M]; N]);

/// A model with its sizes as constants, for code that is generic over them (the
/// integrators of `symdyn-runtime` are): parameters travel as an array.
#[derive(Clone, Copy, Debug)]
pub struct TypedModel<const N: usize, const M: usize, const P: usize> {
    /// Names, units, and the slice-based functions.
    pub info: &'static ModelInfo,
    /// Initial state.
    pub x0: [f64; N],
    /// Default parameters.
    pub p0: [f64; P],
    /// `rhs` with parameters as an array.
    pub rhs: ArrayRhs<N, M, P>,
    /// `jacobian` with parameters as an array.
    pub jacobian: ArrayJac<N, M, P>,
    /// `input_jacobian` with parameters as an array.
    pub input_jacobian: ArrayInputJac<N, M, P>,
}

/// Code run on a model picked by name at run time, monomorphised for its sizes.
pub trait ModelVisitor {
    /// What the visit returns.
    type Output;
    /// Called with the model.
    fn visit<const N: usize, const M: usize, const P: usize>(
        self,
        model: TypedModel<N, M, P>,
    ) -> Self::Output;
}

#[doc(hidden)]
#[macro_export]
macro_rules! typed_model {
    ($m:ident, $info:expr) => {
        $crate::TypedModel::<{ $m::N_STATES }, { $m::N_INPUTS }, { $m::N_PARAMS }> {
            info: $info,
            x0: $m::X0,
            p0: $m::PARAM_DEFAULTS,
            rhs: |t, x, u, p, dx| $m::rhs(t, x, u, &$m::Params::from_array(p), dx),
            jacobian: |t, x, u, p, jac| $m::jacobian(t, x, u, &$m::Params::from_array(p), jac),
            input_jacobian: |t, x, u, p, b| {
                $m::input_jacobian(t, x, u, &$m::Params::from_array(p), b)
            },
        }
    };
}

#[doc(hidden)]
/// `s` (row-major, `R * C` values) as the `[[f64; C]; R]` the generated functions
/// write, without a copy: a tyre-record car has hundreds of parameters, too many for a
/// dense matrix on the stack.
pub fn matrix_mut<'s, const C: usize, const R: usize>(
    what: &'static str,
    s: &'s mut [f64],
) -> Result<&'s mut [[f64; C]; R], ShapeError> {
    if s.len() != R * C {
        return Err(ShapeError {
            what,
            expected: R * C,
            found: s.len(),
        });
    }
    // SAFETY: `[[f64; C]; R]` is `R * C` contiguous `f64`s with the alignment of `f64`,
    // and `s` holds exactly that many; the borrow is moved into the result.
    Ok(unsafe { &mut *s.as_mut_ptr().cast::<[[f64; C]; R]>() })
}

#[doc(hidden)]
pub fn shape<'s, const N: usize>(
    what: &'static str,
    s: &'s [f64],
) -> Result<&'s [f64; N], ShapeError> {
    s.try_into().map_err(|_| ShapeError {
        what,
        expected: N,
        found: s.len(),
    })
}

#[doc(hidden)]
pub fn shape_mut<'s, const N: usize>(
    what: &'static str,
    s: &'s mut [f64],
) -> Result<&'s mut [f64; N], ShapeError> {
    let found = s.len();
    s.try_into().map_err(|_| ShapeError {
        what,
        expected: N,
        found,
    })
}

/// One slice wrapper of a generated function: `call!(NAME::f, t, x, u, p, outs...)`
/// checks the lengths of `x`, `u` and `p` (the outputs are checked by the caller's
/// `shape_mut`/`matrix_mut`), builds `Params` and calls `f` with the outputs in place, so
/// a dense matrix is written straight into the caller's slice (the generated dense
/// functions zero-fill it first).
#[doc(hidden)]
#[macro_export]
macro_rules! call {
    ($m:ident :: $f:ident, $t:ident, $x:ident, $u:ident, $p:ident $(, $out:expr)+) => {{
        let params = $m::Params::from_array($crate::shape("p", $p)?);
        $m::$f(
            $t,
            $crate::shape("x", $x)?,
            $crate::shape("u", $u)?,
            &params
            $(, $out)+
        );
        Ok(())
    }};
}

/// Builds the [`ModelInfo`] of a generated module (also of a standalone file placed with
/// `#[path = "OUT.rs"] mod NAME;`): `model_info!(NAME, "spec.model")`.
#[macro_export]
macro_rules! model_info {
    ($m:ident, $spec:expr) => {
        $crate::model_info!(@with $m, $spec, Some($crate::param_jacobians!($m)), None)
    };
    ($m:ident, $spec:expr, lanes) => {
        $crate::model_info!(
            @with $m,
            $spec,
            Some($crate::param_jacobians!($m)),
            Some($crate::lane_fns!($m))
        )
    };
    ($m:ident, $spec:expr, no_param_jacobians) => {
        $crate::model_info!(@with $m, $spec, None, None)
    };
    (@with $m:ident, $spec:expr, $pj:expr, $lanes:expr) => {
        $crate::ModelInfo {
            name: stringify!($m),
            spec: $spec,
            state_names: &$m::STATE_NAMES,
            state_units: &$m::STATE_UNITS,
            input_names: &$m::INPUT_NAMES,
            input_units: &$m::INPUT_UNITS,
            param_names: &$m::PARAM_NAMES,
            param_units: &$m::PARAM_UNITS,
            output_names: &$m::OUTPUT_NAMES,
            output_units: &$m::OUTPUT_UNITS,
            x0: &$m::X0,
            param_defaults: &$m::PARAM_DEFAULTS,
            jac_pattern: &$m::JAC_PATTERN,
            rhs: |t, x, u, p, out| $crate::call!($m::rhs, t, x, u, p, $crate::shape_mut("dx", out)?),
            jacobian: |t, x, u, p, out| {
                const N: usize = $m::N_STATES;
                $crate::call!($m::jacobian, t, x, u, p, $crate::matrix_mut::<N, N>("jac", out)?)
            },
            jacobian_sparse: |t, x, u, p, out| {
                $crate::call!($m::jacobian_sparse, t, x, u, p, $crate::shape_mut("vals", out)?)
            },
            input_jacobian: |t, x, u, p, out| {
                const N: usize = $m::N_STATES;
                const M: usize = $m::N_INPUTS;
                $crate::call!($m::input_jacobian, t, x, u, p, $crate::matrix_mut::<M, N>("b", out)?)
            },
            outputs: |t, x, u, p, out| {
                $crate::call!($m::outputs, t, x, u, p, $crate::shape_mut("y", out)?)
            },
            rhs_and_jacobian: |t, x, u, p, dx, out| {
                const N: usize = $m::N_STATES;
                $crate::call!(
                    $m::rhs_and_jacobian,
                    t,
                    x,
                    u,
                    p,
                    $crate::shape_mut("dx", dx)?,
                    $crate::matrix_mut::<N, N>("jac", out)?
                )
            },
            validate_params: |p| {
                let p = $m::Params::from_array($crate::shape("p", p)?);
                Ok(p.validate().err().map(|e| $crate::ParamBoundError {
                    index: e.index,
                    name: e.name,
                    value: e.value,
                    lo: e.lo,
                    hi: e.hi,
                    lo_closed: e.lo_closed,
                    hi_closed: e.hi_closed,
                }))
            },
            input_jac_pattern: &$m::INPUT_JAC_PATTERN,
            output_jac_pattern: &$m::OUTPUT_JAC_PATTERN,
            output_input_jac_pattern: &$m::OUTPUT_INPUT_JAC_PATTERN,
            output_jacobian: |t, x, u, p, out| {
                const N: usize = $m::N_STATES;
                const NY: usize = $m::N_OUTPUTS;
                $crate::call!($m::output_jacobian, t, x, u, p, $crate::matrix_mut::<N, NY>("c", out)?)
            },
            output_input_jacobian: |t, x, u, p, out| {
                const M: usize = $m::N_INPUTS;
                const NY: usize = $m::N_OUTPUTS;
                $crate::call!(
                    $m::output_input_jacobian,
                    t,
                    x,
                    u,
                    p,
                    $crate::matrix_mut::<M, NY>("d", out)?
                )
            },
            param_jacobians: $pj,
            lanes: $lanes,
            rhs_and_jacobian_sparse: |t, x, u, p, dx, out| {
                $crate::call!(
                    $m::rhs_and_jacobian_sparse,
                    t,
                    x,
                    u,
                    p,
                    $crate::shape_mut("dx", dx)?,
                    $crate::shape_mut("vals", out)?
                )
            },
        }
    };
}

/// The inputs of one lane wrapper of module `NAME`, checked and laid out for its lane
/// functions: `let (t, x, u, p) = lane_inputs!(NAME, t, x, u, p);`.
#[doc(hidden)]
#[macro_export]
macro_rules! lane_inputs {
    ($m:ident, $t:ident, $x:ident, $u:ident, $p:ident) => {
        (
            $crate::shape::<{ $m::lanes::LANES }>("t", $t)?,
            $crate::soa::<{ $m::lanes::LANES }, { $m::N_STATES }>("x", $x)?,
            $crate::soa::<{ $m::lanes::LANES }, { $m::N_INPUTS }>("u", $u)?,
            $crate::lane_params("p", $p, $m::Params::from_array)?,
        )
    };
}

/// The [`LaneFns`] of a module generated with its ensemble functions: `lane_fns!(NAME)`.
#[doc(hidden)]
#[macro_export]
macro_rules! lane_fns {
    ($m:ident) => {
        $crate::LaneFns {
            lanes: $m::lanes::LANES,
            rhs: |t, x, u, p, dx| {
                const W: usize = $m::lanes::LANES;
                let (t, x, u, p) = $crate::lane_inputs!($m, t, x, u, p);
                let mut out = [[0.0; W]; $m::N_STATES];
                $m::lanes::rhs(t, &x, &u, &p, &mut out);
                $crate::soa_out("dx", &out, dx)
            },
            outputs: |t, x, u, p, y| {
                const W: usize = $m::lanes::LANES;
                let (t, x, u, p) = $crate::lane_inputs!($m, t, x, u, p);
                let mut out = [[0.0; W]; $m::N_OUTPUTS];
                $m::lanes::outputs(t, &x, &u, &p, &mut out);
                $crate::soa_out("y", &out, y)
            },
            rhs_and_jacobian_sparse: |t, x, u, p, dx, vals| {
                const W: usize = $m::lanes::LANES;
                let (t, x, u, p) = $crate::lane_inputs!($m, t, x, u, p);
                let mut d = [[0.0; W]; $m::N_STATES];
                let mut v = [[0.0; W]; $m::JAC_NNZ];
                $m::lanes::rhs_and_jacobian_sparse(t, &x, &u, &p, &mut d, &mut v);
                $crate::soa_out("dx", &d, dx)?;
                $crate::soa_out("vals", &v, vals)
            },
        }
    };
}

/// A model's ensemble functions on slices (structure of arrays: entry `i` of lane `l`
/// at `i * lanes + l`; the parameters lane by lane, lane `l`'s at `l * n_params..`).
#[derive(Clone, Copy, Debug)]
pub struct LaneFns {
    /// Points per call.
    pub lanes: usize,
    /// `lanes::rhs`: `(t, x, u, p, dx)`, `t` one time per lane.
    pub rhs: LaneSliceFn,
    /// `lanes::outputs`: `(t, x, u, p, y)`.
    pub outputs: LaneSliceFn,
    /// `lanes::rhs_and_jacobian_sparse`: `(t, x, u, p, dx, vals)`, `vals` in
    /// `jac_pattern` order, lanes innermost.
    pub rhs_and_jacobian_sparse: LaneSliceFn2,
}

/// An ensemble function on slices: `(t, x, u, p, out)`, `t` one time per lane.
pub type LaneSliceFn = fn(&[f64], &[f64], &[f64], &[f64], &mut [f64]) -> Result<(), ShapeError>;

/// An ensemble function with two outputs on slices.
pub type LaneSliceFn2 =
    fn(&[f64], &[f64], &[f64], &[f64], &mut [f64], &mut [f64]) -> Result<(), ShapeError>;

#[doc(hidden)]
/// `s` (`N * W` values, lanes innermost) as `[[f64; W]; N]`.
pub fn soa<const W: usize, const N: usize>(
    what: &'static str,
    s: &[f64],
) -> Result<[[f64; W]; N], ShapeError> {
    if s.len() != N * W {
        return Err(ShapeError {
            what,
            expected: N * W,
            found: s.len(),
        });
    }
    Ok(core::array::from_fn(|i| {
        core::array::from_fn(|l| s[i * W + l])
    }))
}

#[doc(hidden)]
/// Writes `a` into `out` (lanes innermost).
pub fn soa_out<const W: usize, const N: usize>(
    what: &'static str,
    a: &[[f64; W]; N],
    out: &mut [f64],
) -> Result<(), ShapeError> {
    if out.len() != N * W {
        return Err(ShapeError {
            what,
            expected: N * W,
            found: out.len(),
        });
    }
    for (o, v) in out.iter_mut().zip(a.iter().flatten()) {
        *o = *v;
    }
    Ok(())
}

#[doc(hidden)]
/// `W` parameter sets from `s` (lane by lane, `P` each).
pub fn lane_params<T, const W: usize, const P: usize>(
    what: &'static str,
    s: &[f64],
    from: fn(&[f64; P]) -> T,
) -> Result<[T; W], ShapeError> {
    if s.len() != W * P {
        return Err(ShapeError {
            what,
            expected: W * P,
            found: s.len(),
        });
    }
    Ok(core::array::from_fn(|l| {
        let a: &[f64; P] = s[l * P..(l + 1) * P]
            .try_into()
            .unwrap_or_else(|_| unreachable!("P values"));
        from(a)
    }))
}

/// The [`ParamJacobians`] of a generated module: `param_jacobians!(NAME)`.
#[doc(hidden)]
#[macro_export]
macro_rules! param_jacobians {
    ($m:ident) => {
        $crate::ParamJacobians {
            pattern: &$m::PARAM_JAC_PATTERN,
            output_pattern: &$m::OUTPUT_PARAM_JAC_PATTERN,
            param_jacobian: |t, x, u, p, out| {
                const N: usize = $m::N_STATES;
                const P: usize = $m::N_PARAMS;
                $crate::call!(
                    $m::param_jacobian,
                    t,
                    x,
                    u,
                    p,
                    $crate::matrix_mut::<P, N>("s", out)?
                )
            },
            output_param_jacobian: |t, x, u, p, out| {
                const NY: usize = $m::N_OUTPUTS;
                const P: usize = $m::N_PARAMS;
                $crate::call!(
                    $m::output_param_jacobian,
                    t,
                    x,
                    u,
                    p,
                    $crate::matrix_mut::<P, NY>("e", out)?
                )
            },
        }
    };
}
