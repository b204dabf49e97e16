//! symdyn's inline maths kernels (`emit/kernels.rs`) as functions of this crate, so that
//! the interpreter computes what code emitted with [`crate::emit::EmitOptions::inline`]
//! computes, bit for bit: the oracle of the generated code keeps its own maths.

#![allow(dead_code, clippy::needless_range_loop)]

include!("emit/kernels.rs");

// What a generated file with std maths defines beside the kernels.
fn symdyn_sin_far(x: f64) -> f64 {
    x.sin()
}

fn symdyn_cos_far(x: f64) -> f64 {
    x.cos()
}

/// The kernels by name, for callers outside this crate (the run-time compiler calls
/// them): the same functions the interpreter and the inline emission use.
pub mod scalar {
    /// `x.atan()`
    #[inline]
    pub fn atan(x: f64) -> f64 {
        super::symdyn_atan(x)
    }
    /// `y.atan2(x)`
    #[inline]
    pub fn atan2(y: f64, x: f64) -> f64 {
        super::symdyn_atan2(y, x)
    }
    /// `x.sin()`
    #[inline]
    pub fn sin(x: f64) -> f64 {
        super::symdyn_sin(x)
    }
    /// `x.cos()`
    #[inline]
    pub fn cos(x: f64) -> f64 {
        super::symdyn_cos(x)
    }
    /// `x.exp()`
    #[inline]
    pub fn exp(x: f64) -> f64 {
        super::symdyn_exp(x)
    }
    /// `x.tanh()`
    #[inline]
    pub fn tanh(x: f64) -> f64 {
        super::symdyn_tanh(x)
    }
    /// `x.ln()`
    #[inline]
    pub fn ln(x: f64) -> f64 {
        super::symdyn_ln(x)
    }
}

/// The kernel of the std function `std` (one of `emit::lanes::KERNELS`) at `x` (and
/// `y`, the second operand of `atan2`); `None` for a function without a kernel.
pub fn kernel(std: &str, x: f64, y: f64) -> Option<f64> {
    Some(match std {
        "atan" => symdyn_atan(x),
        "atan2" => symdyn_atan2(x, y),
        "sin" => symdyn_sin(x),
        "cos" => symdyn_cos(x),
        "exp" => symdyn_exp(x),
        "tanh" => symdyn_tanh(x),
        "ln" => symdyn_ln(x),
        _ => return None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every kernel the emitter can call has a function here.
    #[test]
    fn every_kernel_is_here() {
        for k in crate::emit::lanes::KERNELS {
            assert!(kernel(k, 0.5, 0.25).is_some(), "{k}");
        }
        assert_eq!(kernel("sqrt", 4.0, 0.0), None);
    }
}
