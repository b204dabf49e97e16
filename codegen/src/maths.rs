//! symdyn's inline maths kernels (`emit/kernels.rs`) as functions of this crate, so that
//! the interpreter computes what code emitted with [`crate::emit::EmitOptions::inline`]
//! computes, bit for bit: the oracle of the generated code keeps its own maths.

#![allow(dead_code, clippy::needless_range_loop)]

include!("emit/kernels.rs");
include!("emit/kernels_avx2.rs");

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

/// The kernels over four lanes, each lane the scalar kernel's bits: the AVX2 forms
/// where the CPU has AVX2 (as the generated code's wide copy picks them), the scalar
/// lanes elsewhere. What the run-time compiler calls for a group of four calls.
pub mod lanes4 {
    /// The AVX2 forms themselves, for a caller compiled with AVX2 (they inline there).
    #[cfg(target_arch = "x86_64")]
    pub mod avx2 {
        macro_rules! avx2 {
            ($($name:ident => $wide:ident),*) => {$(
                #[doc = concat!("`", stringify!($name), "` of four lanes with AVX2.")]
                ///
                /// # Safety
                /// Only where AVX and AVX2 are available ([`super::wide`]).
                #[target_feature(enable = "avx,avx2")]
                #[inline]
                pub unsafe fn $name(x: [f64; 4]) -> [f64; 4] {
                    // SAFETY: this function's contract.
                    unsafe { super::super::$wide::<true>(x) }
                }
            )*};
        }
        avx2!(atan => symdyn_atan_wide, exp => symdyn_exp_wide, sin => symdyn_sin_wide, cos => symdyn_cos_wide);
    }

    /// Whether this CPU runs the AVX2 forms (asked once).
    pub fn wide() -> bool {
        #[cfg(target_arch = "x86_64")]
        {
            static HAS: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
            *HAS.get_or_init(|| {
                std::arch::is_x86_feature_detected!("avx")
                    && std::arch::is_x86_feature_detected!("avx2")
            })
        }
        #[cfg(not(target_arch = "x86_64"))]
        false
    }

    macro_rules! wide {
        ($($name:ident => $wide:ident),*) => {$(
            #[doc = concat!("`", stringify!($name), "` of four lanes.")]
            pub fn $name(x: [f64; 4]) -> [f64; 4] {
                if wide() {
                    // SAFETY: AVX and AVX2 are there (`wide`).
                    unsafe { super::$wide::<true>(x) }
                } else {
                    // SAFETY: `false` runs the scalar lanes, on any CPU.
                    unsafe { super::$wide::<false>(x) }
                }
            }
        )*};
    }
    wide!(atan => symdyn_atan_wide, exp => symdyn_exp_wide, sin => symdyn_sin_wide, cos => symdyn_cos_wide);

    /// `tanh` of four lanes (scalar lanes: its AVX2 form measured no faster).
    pub fn tanh(x: [f64; 4]) -> [f64; 4] {
        super::symdyn_tanh_lanes(x)
    }
    /// `ln` of four lanes.
    pub fn ln(x: [f64; 4]) -> [f64; 4] {
        super::symdyn_ln_lanes(x)
    }
    /// `y.atan2(x)` of four lanes.
    pub fn atan2(y: [f64; 4], x: [f64; 4]) -> [f64; 4] {
        super::symdyn_atan2_lanes(y, x)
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

    /// Each lane of the four-lane kernels is the scalar kernel's bits.
    #[test]
    fn four_lanes_are_four_scalar_calls() {
        let xs = [
            -3.7, -0.2, 0.0, 1e-9, 0.5, 1.3, 2.9, 40.0, -1e5, 7.25e-3, 0.9999, -2.5,
        ];
        for c in xs.chunks(4) {
            let x: [f64; 4] = c.try_into().unwrap();
            let bits = |v: [f64; 4]| v.map(f64::to_bits);
            let each = |f: fn(f64) -> f64| bits(x.map(f));
            assert_eq!(bits(lanes4::atan(x)), each(symdyn_atan));
            assert_eq!(bits(lanes4::exp(x)), each(symdyn_exp));
            assert_eq!(bits(lanes4::sin(x)), each(symdyn_sin));
            assert_eq!(bits(lanes4::cos(x)), each(symdyn_cos));
            assert_eq!(bits(lanes4::tanh(x)), each(symdyn_tanh));
            assert_eq!(
                bits(lanes4::ln(x.map(f64::abs))),
                bits(x.map(|v| symdyn_ln(v.abs())))
            );
            let y = x.map(|v| 0.3 - v);
            let pairs: [f64; 4] = core::array::from_fn(|i| symdyn_atan2(y[i], x[i]));
            assert_eq!(bits(lanes4::atan2(y, x)), bits(pairs));
        }
    }

    /// Every kernel the emitter can call has a function here.
    #[test]
    fn every_kernel_is_here() {
        for k in crate::emit::lanes::KERNELS {
            assert!(kernel(k, 0.5, 0.25).is_some(), "{k}");
        }
        assert_eq!(kernel("sqrt", 4.0, 0.0), None);
    }
}
