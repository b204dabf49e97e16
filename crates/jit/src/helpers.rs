//! The functions the compiled code calls, as `extern "C"` symbols: symdyn's own maths
//! kernels (what build-time code inlines), the std maths the build-time code calls, and
//! the operations whose Rust semantics Cranelift has no one instruction for (`min`,
//! `max`, `signum`: IEEE minNum with a NaN operand yields the other one). Each is the
//! very function the build-time code runs, so the values agree bit for bit.

use symdyn_codegen::maths::{lanes4, scalar};

/// A helper: its symbol and its address, with one or two `f64` arguments.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Helper {
    /// `f(x) -> f64`
    Unary(&'static str),
    /// `f(x, y) -> f64`
    Binary(&'static str),
}

impl Helper {
    /// The symbol.
    pub(crate) fn name(self) -> &'static str {
        match self {
            Helper::Unary(n) | Helper::Binary(n) => n,
        }
    }
}

macro_rules! unary {
    ($($name:ident => $body:expr),* $(,)?) => {
        $(
            extern "C" fn $name(x: f64) -> f64 {
                let f: fn(f64) -> f64 = $body;
                f(x)
            }
        )*
        const UNARY: &[(&str, *const u8)] = &[$((stringify!($name), $name as *const u8)),*];
    };
}

macro_rules! binary {
    ($($name:ident => $body:expr),* $(,)?) => {
        $(
            extern "C" fn $name(x: f64, y: f64) -> f64 {
                let f: fn(f64, f64) -> f64 = $body;
                f(x, y)
            }
        )*
        const BINARY: &[(&str, *const u8)] = &[$((stringify!($name), $name as *const u8)),*];
    };
}

unary! {
    symdyn_jit_atan => scalar::atan,
    symdyn_jit_sin => scalar::sin,
    symdyn_jit_cos => scalar::cos,
    symdyn_jit_exp => scalar::exp,
    symdyn_jit_tanh => scalar::tanh,
    symdyn_jit_ln => scalar::ln,
    symdyn_jit_std_sin => f64::sin,
    symdyn_jit_std_cos => f64::cos,
    symdyn_jit_std_tan => f64::tan,
    symdyn_jit_std_asin => f64::asin,
    symdyn_jit_std_acos => f64::acos,
    symdyn_jit_std_atan => f64::atan,
    symdyn_jit_std_sinh => f64::sinh,
    symdyn_jit_std_cosh => f64::cosh,
    symdyn_jit_std_tanh => f64::tanh,
    symdyn_jit_std_exp => f64::exp,
    symdyn_jit_std_ln => f64::ln,
    symdyn_jit_std_log10 => f64::log10,
    symdyn_jit_std_cbrt => f64::cbrt,
    symdyn_jit_signum => f64::signum,
}

binary! {
    symdyn_jit_atan2 => scalar::atan2,
    symdyn_jit_std_atan2 => f64::atan2,
    symdyn_jit_std_powf => f64::powf,
    symdyn_jit_std_hypot => f64::hypot,
    symdyn_jit_min => f64::min,
    symdyn_jit_max => f64::max,
}

/// Linear interpolation in a table as the generated `symdyn_table` computes it: held
/// constant beyond the ends, NaN stays NaN.
///
/// # Safety
/// `xs`, `ys` point to `n >= 1` values and `ss` to `n - 1`.
pub(crate) unsafe extern "C" fn symdyn_jit_table(
    xs: *const f64,
    ys: *const f64,
    ss: *const f64,
    n: usize,
    v: f64,
) -> f64 {
    // SAFETY: the compiled code passes the arrays of one table of the model, which
    // lives as long as the code.
    let (xs, ys, ss) = unsafe {
        (
            core::slice::from_raw_parts(xs, n),
            core::slice::from_raw_parts(ys, n),
            core::slice::from_raw_parts(ss, n.saturating_sub(1)),
        )
    };
    // The generated code's test, word for word: NaN fails it too.
    #[allow(clippy::neg_cmp_op_on_partial_ord)]
    let below = !(v >= xs[0]);
    if below {
        return if v.is_nan() { v } else { ys[0] };
    }
    if v >= xs[n - 1] {
        return ys[n - 1];
    }
    let i = xs.partition_point(|&b| b <= v) - 1;
    ys[i] + (v - xs[i]) * ss[i]
}

/// The slope of a table at `v` as the generated `symdyn_table_slope` computes it.
///
/// # Safety
/// As [`symdyn_jit_table`] (`ys` is not read).
pub(crate) unsafe extern "C" fn symdyn_jit_table_slope(
    xs: *const f64,
    _ys: *const f64,
    ss: *const f64,
    n: usize,
    v: f64,
) -> f64 {
    // SAFETY: as in `symdyn_jit_table`.
    let (xs, ss) = unsafe {
        (
            core::slice::from_raw_parts(xs, n),
            core::slice::from_raw_parts(ss, n.saturating_sub(1)),
        )
    };
    if v.is_nan() {
        return v;
    }
    if !(v >= xs[0] && v < xs[n - 1]) {
        return 0.0;
    }
    ss[xs.partition_point(|&b| b <= v) - 1]
}

macro_rules! lanes {
    ($($name:ident => $f:path, $args:tt),* $(,)?) => {
        $(
            /// Four lanes of a kernel: the arguments at `inp` (four per operand), the
            /// results to `out`.
            ///
            /// # Safety
            /// `inp` points to `4 * args` values, `out` to four writable ones.
            unsafe extern "C" fn $name(inp: *const f64, out: *mut f64) {
                // SAFETY: the compiled code passes its stack slot of 12 values.
                let (inp, out) = unsafe {
                    (
                        core::slice::from_raw_parts(inp, 4 * $args),
                        &mut *out.cast::<[f64; 4]>(),
                    )
                };
                let a = |k: usize| -> [f64; 4] { core::array::from_fn(|i| inp[4 * k + i]) };
                *out = lanes!(@call $f, a, $args);
            }
        )*
        const LANES: &[(&str, *const u8)] = &[$((stringify!($name), $name as *const u8)),*];
    };
    (@call $f:path, $a:ident, 1) => { $f($a(0)) };
    (@call $f:path, $a:ident, 2) => { $f($a(0), $a(1)) };
}

lanes! {
    symdyn_jit_atan_x4 => lanes4::atan, 1,
    symdyn_jit_sin_x4 => lanes4::sin, 1,
    symdyn_jit_cos_x4 => lanes4::cos, 1,
    symdyn_jit_exp_x4 => lanes4::exp, 1,
    symdyn_jit_tanh_x4 => lanes4::tanh, 1,
    symdyn_jit_ln_x4 => lanes4::ln, 1,
    symdyn_jit_atan2_x4 => lanes4::atan2, 2,
}

/// The AVX2 forms of the four-lane helpers, compiled with AVX2 so that the kernel
/// inlines into them: what the symbol table holds where the CPU has AVX2.
#[cfg(target_arch = "x86_64")]
mod avx2 {
    use symdyn_codegen::maths::lanes4::avx2;

    macro_rules! avx2_lanes {
        ($($name:ident => $f:ident),* $(,)?) => {
            $(
                /// The AVX2 form of the helper of the same name.
                ///
                /// # Safety
                /// As that helper's; only where AVX and AVX2 are available.
                #[target_feature(enable = "avx,avx2")]
                pub(super) unsafe extern "C" fn $name(inp: *const f64, out: *mut f64) {
                    // SAFETY: the compiled code passes its stack slot of 12 values.
                    unsafe {
                        let x = *inp.cast::<[f64; 4]>();
                        *out.cast::<[f64; 4]>() = avx2::$f(x);
                    }
                }
            )*
            pub(super) const WIDE: &[(&str, *const u8)] =
                &[$((stringify!($name), $name as *const u8)),*];
        };
    }

    avx2_lanes! {
        symdyn_jit_atan_x4 => atan,
        symdyn_jit_sin_x4 => sin,
        symdyn_jit_cos_x4 => cos,
        symdyn_jit_exp_x4 => exp,
    }
}

/// The address the symbol table gives a four-lane helper: its AVX2 form where the CPU
/// has AVX2 and the helper has one.
fn lane_address(name: &'static str, portable: *const u8) -> *const u8 {
    #[cfg(target_arch = "x86_64")]
    if lanes4::wide() {
        if let Some(w) = avx2::WIDE.iter().find(|w| w.0 == name) {
            return w.1;
        }
    }
    portable
}

/// Whether `name` is a four-lane kernel (`(inp, out)` pointers).
pub(crate) fn is_lanes(name: &str) -> bool {
    LANES.iter().any(|l| l.0 == name)
}

/// Whether the helper `name` takes two `f64`s.
pub(crate) fn is_binary(name: &str) -> bool {
    BINARY.iter().any(|b| b.0 == name)
}

/// Zeroes `n` values at `out` (the structural zeros of a large dense matrix).
///
/// # Safety
/// `out` points to `n` writable values.
pub(crate) unsafe extern "C" fn symdyn_jit_zero(out: *mut f64, n: usize) {
    // SAFETY: the compiled code passes an output of the length the caller checked.
    unsafe { core::slice::from_raw_parts_mut(out, n) }.fill(0.0);
}

/// Every symbol with its address, for the JIT's symbol table.
pub(crate) fn symbols() -> impl Iterator<Item = (&'static str, *const u8)> {
    let lanes = LANES.iter().map(|&(n, a)| (n, lane_address(n, a)));
    UNARY.iter().chain(BINARY).copied().chain(lanes).chain([
        ("symdyn_jit_table", symdyn_jit_table as *const u8),
        (
            "symdyn_jit_table_slope",
            symdyn_jit_table_slope as *const u8,
        ),
        ("symdyn_jit_zero", symdyn_jit_zero as *const u8),
    ])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_symbol_is_distinct() {
        let names: Vec<&str> = symbols().map(|s| s.0).collect();
        let mut sorted = names.clone();
        sorted.sort_unstable();
        sorted.dedup();
        assert_eq!(sorted.len(), names.len());
    }
}
