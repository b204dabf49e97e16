//! The functions the compiled code calls, as `extern "C"` symbols: symdyn's own maths
//! kernels (what build-time code inlines), the std maths the build-time code calls, and
//! the operations whose Rust semantics Cranelift has no one instruction for (`min`,
//! `max`, `signum`: IEEE minNum with a NaN operand yields the other one). Each is the
//! very function the build-time code runs, so the values agree bit for bit.

use symdyn_codegen::maths::scalar;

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
    UNARY.iter().chain(BINARY).copied().chain([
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
