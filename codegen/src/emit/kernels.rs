// symdyn's inline maths kernels: plain f64 arithmetic (no calls, no tables), so LLVM can
// schedule them with the code around them. This file is compiled into symdyn-codegen
// (for its tests) and copied verbatim into generated files that use inline maths: it
// must depend on nothing but the language itself.

/// `atan(x)` within 2 ulp of the correctly rounded value (tested against std over 10⁷
/// arguments and the special values): NaN stays NaN, ±inf gives ±π/2, -0 gives -0.
///
/// One division and one polynomial, branch-free: |x| ≤ tan(π/8) is the polynomial's own
/// range; up to tan(3π/8) atan(a) = π/4 + atan((a-1)/(a+1)); above, π/2 + atan(-1/a).
/// The polynomial is atan(r) = r + r³ P(r²), P of degree 10 fitted (Chebyshev, 50
/// digits) on r² ∈ [0, tan²(π/8)] to 5e-18 relative; π/4 and π/2 are added in two parts.
#[inline(always)]
#[allow(clippy::excessive_precision, clippy::approx_constant)]
fn symdyn_atan(x: f64) -> f64 {
    const T1: f64 = 0.41421356237309503;
    const T3: f64 = 2.414213562373095;
    const PIO4_HI: f64 = 0.7853981633974483;
    const PIO4_LO: f64 = 3.061616997868383e-17;
    const PIO2_HI: f64 = 1.5707963267948966;
    const PIO2_LO: f64 = 6.123233995736766e-17;
    let a = f64::from_bits(x.to_bits() & !(1u64 << 63));
    let big = a > T3;
    let mid = a > T1;
    let num = if big {
        -1.0
    } else if mid {
        a - 1.0
    } else {
        a
    };
    let den = if big {
        a
    } else if mid {
        a + 1.0
    } else {
        1.0
    };
    let (hi, lo) = if big {
        (PIO2_HI, PIO2_LO)
    } else if mid {
        (PIO4_HI, PIO4_LO)
    } else {
        (0.0, 0.0)
    };
    let r = num / den;
    let s = r * r;
    // Estrin's scheme: four short chains instead of one of eleven (the latency of a
    // Horner chain is what the surrounding code would wait for).
    let s2 = s * s;
    let s4 = s2 * s2;
    let p01 = -0.3333333333333333 + s * 0.1999999999999552;
    let p23 = -0.14285714284666542 + s * 0.11111111015256361;
    let p45 = -0.09090904578123903 + s * 0.07692183190826087;
    let p67 = -0.06664511447381948 + s * 0.0585814891280221;
    let p89 = -0.0508544973794026 + s * 0.03923165829558719;
    let p = (p01 + s2 * p23) + s4 * ((p45 + s2 * p67) + s4 * (p89 + s2 * -0.01917688711906226));
    let y = hi + (r + (r * s * p + lo));
    // NaN (not above either threshold, so `a / 1`) propagates through; the sign of x,
    // including -0, goes back on.
    f64::from_bits(y.to_bits() | (x.to_bits() & (1u64 << 63)))
}
