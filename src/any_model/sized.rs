//! Any model, from the registry or compiled at run time, with its number of states as a
//! constant: what the runtime's integrators are generic over. The inputs and parameters
//! stay slices, so one instantiation per state count serves every model of that size,
//! and a spec file of its own size runs through the same code as the registry's.

use seq_macro::seq;
use symdyn_models::ModelInfo;
use symdyn_runtime::System;

/// The most states a model run through [`visit`] may have (one instantiation of the
/// tools per count up to it).
pub const MAX_STATES: usize = 64;

/// Code run on a model with its state count `N` as a constant.
pub trait StatesVisitor {
    /// What the visit returns.
    type Output;
    /// Called with the model; `info.n_states() == N`.
    fn visit<const N: usize>(self, info: &'static ModelInfo) -> Self::Output;
}

/// Runs `v` on `info` with its state count as a constant; an error for a model of more
/// than [`MAX_STATES`] states (or none).
pub fn visit<V: StatesVisitor>(info: &'static ModelInfo, v: V) -> Result<V::Output, String> {
    seq!(K in 1..=64 {
        match info.n_states() {
            #(K => Ok(v.visit::<K>(info)),)*
            n => Err(format!(
                "model `{}` has {n} states; this command takes models of 1 to {MAX_STATES}",
                info.name
            )),
        }
    })
}

/// A model's functions with its parameters and an input law bound: a [`System`], the
/// `ModelSystem` of a model whose inputs and parameters are slices. The law writes the
/// inputs at `(t, x)` into its buffer before every evaluation.
pub struct InfoSystem<const N: usize, I> {
    info: &'static ModelInfo,
    law: I,
    u: Vec<f64>,
    /// The parameters.
    pub p: Vec<f64>,
    names: &'static [&'static str; N],
}

/// Constant inputs as an input law.
pub fn constant<const N: usize>(u: Vec<f64>) -> impl FnMut(f64, &[f64; N], &mut [f64]) {
    move |_, _, out: &mut [f64]| out.copy_from_slice(&u)
}

impl<const N: usize, I: FnMut(f64, &[f64; N], &mut [f64])> InfoSystem<N, I> {
    /// `info` with the parameters `p` and the input law `law` bound; an error when a
    /// length is not the model's.
    pub fn new(info: &'static ModelInfo, p: Vec<f64>, law: I) -> Result<Self, String> {
        let names = info.state_names.try_into().map_err(|_| {
            format!(
                "model `{}` has {} states, not {N}",
                info.name,
                info.n_states()
            )
        })?;
        if p.len() != info.n_params() {
            return Err(format!(
                "model `{}` has {} parameters, not {}",
                info.name,
                info.n_params(),
                p.len()
            ));
        }
        Ok(InfoSystem {
            info,
            law,
            u: vec![0.0; info.n_inputs()],
            p,
            names,
        })
    }

    /// The inputs at `(t, x)`.
    pub fn input(&mut self, t: f64, x: &[f64; N]) -> &[f64] {
        (self.law)(t, x, &mut self.u);
        &self.u
    }
}

impl<const N: usize, I: FnMut(f64, &[f64; N], &mut [f64])> System<N> for InfoSystem<N, I> {
    fn rhs(&mut self, t: f64, x: &[f64; N], dx: &mut [f64; N]) {
        (self.law)(t, x, &mut self.u);
        // The lengths were checked in `new`: the call cannot fail.
        let _ = (self.info.rhs)(t, x, &self.u, &self.p, dx);
    }

    fn jacobian(&mut self, t: f64, x: &[f64; N], jac: &mut [[f64; N]; N]) -> bool {
        (self.law)(t, x, &mut self.u);
        let _ = (self.info.jacobian)(t, x, &self.u, &self.p, jac.as_flattened_mut());
        true
    }

    fn state_name(&self, i: usize) -> Option<&'static str> {
        self.names.get(i).copied()
    }
}
