// symdyn's inline maths kernels: plain f64 arithmetic (no calls, no tables), so LLVM can
// schedule them with the code around them. This file is copied verbatim into generated
// files that use inline maths (and included by codegen/tests/kernels.rs): it must depend
// on nothing but the language itself, and on two functions its includer defines,
// `symdyn_sin_far` and `symdyn_cos_far`, which are the platform's sin and cos for
// arguments beyond SYMDYN_TRIG_LIMIT.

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
    // The common case of a model (slip angles, tyre curves near the origin): no
    // division, whose latency the chain of a tyre force would wait for. Same bits: the
    // general path divides by 1.
    if a <= T1 {
        return symdyn_atan_tail(x, a, 0.0, 0.0);
    }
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
    symdyn_atan_tail(x, num / den, hi, lo)
}

/// `hi + atan(r)` with the sign of `x` put back: the polynomial of [`symdyn_atan`], shared
/// with its lane form.
#[inline(always)]
#[allow(clippy::excessive_precision)]
fn symdyn_atan_tail(x: f64, r: f64, hi: f64, lo: f64) -> f64 {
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

/// `x + y` as an unevaluated pair (Knuth's TwoSum: `s + e` equals `x + y` exactly).
#[inline(always)]
fn symdyn_two_sum(x: f64, y: f64) -> (f64, f64) {
    let s = x + y;
    let yy = s - x;
    let e = (x - (s - yy)) + (y - yy);
    (s, e)
}

/// `x` with the sign bit of `sign` (ORed onto |x|; `core` has no `copysign` before 1.85's
/// float methods, and bits work on every toolchain).
#[inline(always)]
fn symdyn_with_sign(x: f64, sign: f64) -> f64 {
    let a = x.to_bits() & !(1u64 << 63);
    f64::from_bits(a | (sign.to_bits() & (1u64 << 63)))
}

/// Round to the nearest integer (ties to even) for |v| < 2⁵¹: adding and removing
/// 1.5·2⁵² leaves no fraction bits.
#[inline(always)]
fn symdyn_round(v: f64) -> f64 {
    const MAGIC: f64 = 6755399441055744.0;
    (v + MAGIC) - MAGIC
}

/// `if c { a } else { b }` on bits: a select that stays a select (and/andnot/or on
/// SSE2) when LLVM packs the lanes of a kernel, where an `if` on floats may become a
/// branch.
#[inline(always)]
fn symdyn_sel(c: bool, a: f64, b: f64) -> f64 {
    let m = (c as u64).wrapping_neg();
    f64::from_bits((a.to_bits() & m) | (b.to_bits() & !m))
}

/// 2ᵏ for an integer-valued `k` with −1022 ≤ k ≤ 1023, from bits: `k + 1.5·2⁵²` holds k
/// in two's complement in its low mantissa bits, so no float-to-integer conversion
/// (which SSE2 has no packed form of for 64 bits) is needed.
#[inline(always)]
fn symdyn_pow2(k: f64) -> f64 {
    const MAGIC: f64 = 6755399441055744.0;
    let b = (k + MAGIC).to_bits();
    f64::from_bits((b << 52).wrapping_add(1023u64 << 52))
}

/// Above this |x| the sine and cosine call the platform's functions (`symdyn_sin_far`,
/// `symdyn_cos_far`, defined beside these kernels by the emitter): a reduction by π/2 in
/// three 33-bit parts is exact only while the quotient has at most 20 bits.
const SYMDYN_TRIG_LIMIT: f64 = 1647099.3291652855;

/// x − k·π/2 as a pair `(r, tail)` with |r| ≤ π/4, and the quadrant k mod 4.
///
/// π/2 is split into three 33-bit parts (each k·Pᵢ exact for k < 2²⁰) and a fourth,
/// and the differences are summed with TwoSum, so the pair is right to ~2⁻¹⁰⁰ of x even
/// where x nearly is a multiple of π/2 (the closest double below the limit leaves
/// r ≈ 1e-16, whose ulp is 1e-32).
#[inline(always)]
fn symdyn_reduce_pio2(x: f64) -> (f64, f64, i64) {
    const P1: f64 = 1.5707963267341256;
    const P2: f64 = 6.077100506303966e-11;
    const P3: f64 = 2.0222662487111665e-21;
    const P4: f64 = 8.4784276603689e-32;
    let k = symdyn_round(x * core::f64::consts::FRAC_2_PI);
    let t1 = x - k * P1;
    let (r, e1) = symdyn_two_sum(t1, -(k * P2));
    let (r, e2) = symdyn_two_sum(r, -(k * P3));
    let e = (e1 + e2) - k * P4;
    let s = r + e;
    let tail = e - (s - r);
    (s, tail, k as i64)
}

/// sin(r + tail) for |r| ≤ π/4: r + r³S(r²), S of degree 6 fitted to 7e-20 relative;
/// the tail enters through its first-order term tail·cos r ≈ tail·(1 − r²/2).
#[inline(always)]
#[allow(clippy::excessive_precision)]
fn symdyn_sin_kernel(r: f64, tail: f64) -> f64 {
    let z = r * r;
    let z2 = z * z;
    let s01 = -0.16666666666666666 + z * 0.008333333333333331;
    let s23 = -0.00019841269841265065 + z * 2.7557319219339167e-06;
    let s45 = -2.5052106232447578e-08 + z * 1.6058531618986147e-10;
    let s = (s01 + z2 * s23) + (z2 * z2) * (s45 + z2 * -7.586697117706918e-13);
    r + (r * z * s + tail * (1.0 - 0.5 * z))
}

/// cos(r + tail) for |r| ≤ π/4: 1 − r²/2 + r⁴C(r²), C of degree 6 fitted to 2e-20
/// relative; 1 − r²/2 is rounded once and its error carried (as fdlibm's
/// `__kernel_cos` does), so the result is within one rounding of the sum.
#[inline(always)]
#[allow(clippy::excessive_precision)]
fn symdyn_cos_kernel(r: f64, tail: f64) -> f64 {
    let z = r * r;
    let z2 = z * z;
    let c01 = 0.041666666666666664 + z * -0.0013888888888888887;
    let c23 = 2.4801587301584645e-05 + z * -2.7557319221402824e-07;
    let c45 = 2.087675579108042e-09 + z * -1.1470460887609959e-11;
    let c = (c01 + z2 * c23) + (z2 * z2) * (c45 + z2 * 4.7458719020432915e-14);
    let hz = 0.5 * z;
    let w = 1.0 - hz;
    w + (((1.0 - w) - hz) + (z2 * c - r * tail))
}

/// `sin(x)` within 2 ulp of the correctly rounded value for |x| ≤ 2²⁰·π/2 (tested
/// against std over 10⁷ arguments); beyond that and for ±inf, `symdyn_sin_far(x)`.
/// NaN stays NaN and ±0 keeps its sign.
#[inline(always)]
fn symdyn_sin(x: f64) -> f64 {
    let a = f64::from_bits(x.to_bits() & !(1u64 << 63));
    // The angles of a model (steer, pitch, roll, slip) are mostly within ±π/4, where
    // the polynomial needs no reduction: a predicted branch saves its ~20 operations.
    if a <= core::f64::consts::FRAC_PI_4 {
        // On |x| and signed after, so sin(-0) = -0.
        return symdyn_with_sign(symdyn_sin_kernel(a, 0.0), x);
    }
    if a > SYMDYN_TRIG_LIMIT {
        return symdyn_sin_far(x);
    }
    let (r, tail, q) = symdyn_reduce_pio2(x);
    // One polynomial or the other, not both and a select: arguments from a model's
    // trajectory stay in one quadrant for long, so the branch is predicted.
    let v = if q & 1 == 0 {
        symdyn_sin_kernel(r, tail)
    } else {
        symdyn_cos_kernel(r, tail)
    };
    if q & 2 == 0 {
        v
    } else {
        -v
    }
}

/// `cos(x)` within 2 ulp of the correctly rounded value for |x| ≤ 2²⁰·π/2 (tested
/// against std over 10⁷ arguments); beyond that and for ±inf, `symdyn_cos_far(x)`.
/// NaN stays NaN.
#[inline(always)]
fn symdyn_cos(x: f64) -> f64 {
    let a = f64::from_bits(x.to_bits() & !(1u64 << 63));
    // The angles of a model (steer, pitch, roll, slip) are mostly within ±π/4, where
    // the polynomial needs no reduction: a predicted branch saves its ~20 operations.
    if a <= core::f64::consts::FRAC_PI_4 {
        return symdyn_cos_kernel(x, 0.0);
    }
    if a > SYMDYN_TRIG_LIMIT {
        return symdyn_cos_far(x);
    }
    let (r, tail, q) = symdyn_reduce_pio2(x);
    let v = if q & 1 == 0 {
        symdyn_cos_kernel(r, tail)
    } else {
        symdyn_sin_kernel(r, tail)
    };
    if (q + 1) & 2 == 0 {
        v
    } else {
        -v
    }
}

/// `exp(x)` within 2 ulp of the correctly rounded value (tested against std over 10⁷
/// arguments), subnormal results included; overflow gives +inf, x < −745.2 gives 0,
/// NaN stays NaN. Branch-free.
///
/// x = k·ln 2 + r with |r| ≤ ln 2/2 (ln 2 in a 32-bit and a second part, so k·L1 is
/// exact); eʳ = 1 + r + r²E(r), E of degree 11 fitted to 4e-20 relative; 2ᵏ is applied
/// as 2^⌊k/2⌋·2^(k−⌊k/2⌋) so that both factors are normal for every k from −1076 to 1024
/// and only the last product rounds.
#[inline(always)]
#[allow(clippy::excessive_precision)]
fn symdyn_exp(x: f64) -> f64 {
    const L1: f64 = 0.6931471803691238;
    const L2: f64 = 1.9082149292705877e-10;
    // Clamped so k stays within 11 bits; `clamp` passes NaN through.
    let xc = x.clamp(-746.0, 710.0);
    let kf = symdyn_round(xc * core::f64::consts::LOG2_E);
    let r = (xc - kf * L1) - kf * L2;
    let r2 = r * r;
    let r4 = r2 * r2;
    let e01 = 0.5 + r * 0.16666666666666666;
    let e23 = 0.04166666666666668 + r * 0.008333333333333333;
    let e45 = 0.0013888888888879004 + r * 0.00019841269841263252;
    let e67 = 2.480158733663095e-05 + r * 2.7557319247344507e-06;
    let e89 = 2.755726307730941e-07 + r * 2.5052070959803662e-08;
    let e1011 = 2.091821231913398e-09 + r * 1.6086677666787362e-10;
    let e = (e01 + r2 * e23) + r4 * ((e45 + r2 * e67) + r4 * (e89 + r2 * e1011));
    let y = 1.0 + (r + r2 * e);
    // Both halves of k are within −538..512 (ties of k/2 round either way), and y·2^k1 is
    // exact, so only the last product rounds; a NaN y stays NaN whatever its k.
    let k1 = symdyn_round(kf * 0.5);
    y * symdyn_pow2(k1) * symdyn_pow2(kf - k1)
}

/// `ln(x)` within 2 ulp of the correctly rounded value (tested against std over 10⁷
/// arguments), subnormal arguments included; ln 0 = −inf, ln of a negative number or
/// NaN is NaN, ln inf = inf.
///
/// x = 2ᵉ·m with m ∈ [√½, √2), f = m − 1 (exact), s = f/(2 + f):
/// ln(1 + f) = f − (f²/2 − s(f²/2 + R)) with R = 2s²/3 + 2s⁴/5 + … fitted (degree 7 in s²
/// on [0, 0.0295], 3e-18 relative), fdlibm's arrangement; e·ln 2 in two parts.
#[inline(always)]
#[allow(clippy::excessive_precision)]
fn symdyn_ln(x: f64) -> f64 {
    const LN2_HI: f64 = 0.6931471803691238;
    const LN2_LO: f64 = 1.9082149292705877e-10;
    const TWO54: f64 = 18014398509481984.0;
    const TWO52: f64 = 4503599627370496.0;
    let sub = x < f64::MIN_POSITIVE;
    let xs = symdyn_sel(sub, x * TWO54, x);
    let bits = xs.to_bits();
    // The biased exponent as a float, OR-ed into the mantissa of 2⁵² (no integer
    // conversion, so the lanes pack).
    let eb = f64::from_bits(((bits >> 52) & 0x7ff) | TWO52.to_bits()) - TWO52;
    let m = f64::from_bits((bits & ((1u64 << 52) - 1)) | (1023u64 << 52));
    let big = m > core::f64::consts::SQRT_2;
    let m = symdyn_sel(big, m * 0.5, m);
    let ef = eb - symdyn_sel(sub, 1077.0, 1023.0) + symdyn_sel(big, 1.0, 0.0);
    let f = m - 1.0;
    let s = f / (2.0 + f);
    let z = s * s;
    let z2 = z * z;
    let z4 = z2 * z2;
    let r01 = 0.6666666666666666 + z * 0.40000000000000885;
    let r23 = 0.28571428570799784 + z * 0.22222222392581045;
    let r45 = 0.18181795547521137 + z * 0.15386244737621665;
    let r67 = 0.13268638369266825 + z * 0.13088034850927555;
    let rr = z * ((r01 + z2 * r23) + z4 * (r45 + z2 * r67));
    let hfsq = 0.5 * f * f;
    let y = ef * LN2_HI - ((hfsq - (s * (hfsq + rr) + ef * LN2_LO)) - f);
    let y = symdyn_sel(x == f64::INFINITY, x, y);
    symdyn_sel(
        x > 0.0,
        y,
        symdyn_sel(x == 0.0, f64::NEG_INFINITY, f64::NAN),
    )
}

/// `tanh(x)` within 2 ulp of the correctly rounded value (tested against std over 10⁷
/// arguments); ±inf gives ±1, NaN stays NaN, ±0 keeps its sign.
///
/// |x| ≤ 0.875: x + x³T(x²), T of degree 14 fitted to 5e-18 relative; above,
/// 1 − 2/(e^{2|x|} + 1), where the quotient is at most 0.3 of the result, so the
/// rounding of the exponential counts at most a third.
#[inline(always)]
#[allow(clippy::excessive_precision)]
fn symdyn_tanh(x: f64) -> f64 {
    let a = f64::from_bits(x.to_bits() & !(1u64 << 63));
    let z = a * a;
    let z2 = z * z;
    let z4 = z2 * z2;
    let z8 = z4 * z4;
    let t01 = -0.3333333333333333 + z * 0.13333333333333228;
    let t23 = -0.053968253968150824 + z * 0.021869488532160076;
    let t45 = -0.00886323544861719 + z * 0.003592127037088968;
    let t67 = -0.0014558263309485413 + z * 0.0005899826658036132;
    let t89 = -0.0002389519301249939 + z * 9.640640221692903e-05;
    let t1011 = -3.820653633317692e-05 + z * 1.4261086694241563e-05;
    let t1213 = -4.5755399255996345e-06 + z * 1.070360309846551e-06;
    let t = ((t01 + z2 * t23) + z4 * (t45 + z2 * t67))
        + z8 * ((t89 + z2 * t1011) + z4 * (t1213 + z2 * -1.3037928719242213e-07));
    let small = a + a * (z * t);
    let big = 1.0 - 2.0 / (symdyn_exp(a + a) + 1.0);
    // NaN fails `a <= 0.875` and comes out of the exponential as NaN.
    symdyn_with_sign(if a <= 0.875 { small } else { big }, x)
}

/// `atan2(y, x)` within 2 ulp of the correctly rounded value (tested against std over
/// 10⁷ argument pairs) with std's special cases: signed zeros (atan2(±0, −0) = ±π),
/// infinities (atan2(±inf, ±inf) = ±π/4 or ±3π/4), NaN in either gives NaN.
///
/// atan of the smaller magnitude over the larger (so q ∈ [0, 1]), then C + ±atan q with
/// C ∈ {0, π/2, π} added in two parts.
#[inline(always)]
#[allow(clippy::excessive_precision, clippy::approx_constant)]
fn symdyn_atan2(y: f64, x: f64) -> f64 {
    const PIO2_HI: f64 = 1.5707963267948966;
    const PIO2_LO: f64 = 6.123233995736766e-17;
    const PI_HI: f64 = 3.141592653589793;
    const PI_LO: f64 = 1.2246467991473532e-16;
    let ay = f64::from_bits(y.to_bits() & !(1u64 << 63));
    let ax = f64::from_bits(x.to_bits() & !(1u64 << 63));
    let swap = ay > ax;
    let num = symdyn_sel(swap, ax, ay);
    let den = symdyn_sel(swap, ay, ax);
    // Equal magnitudes: inf/inf and 0/0 are NaN, but their angles are π/4 and 0.
    let q = symdyn_sel(num == den, symdyn_sel(den == 0.0, 0.0, 1.0), num / den);
    let t = symdyn_atan_lane(q);
    let west = x.to_bits() >> 63 == 1;
    let hi = symdyn_sel(swap, PIO2_HI, symdyn_sel(west, PI_HI, 0.0));
    let lo = symdyn_sel(swap, PIO2_LO, symdyn_sel(west, PI_LO, 0.0));
    let t = symdyn_sel(swap != west, -t, t);
    symdyn_with_sign(hi + (lo + t), y)
}

// Lane kernels: one function over `[f64; N]` for a group of independent calls that the
// emitter packs together (`EmitOptions::lanes`; the four corners' tyres). Each lane gives
// the bits of the scalar kernel (tested), so the accuracy contract is the same; the
// scalar kernels above are written with `symdyn_sel` and float-coded integers where that
// costs a scalar call nothing, so LLVM's SLP vectorizer packs the lanes into SSE2's
// two-wide registers on a default x86-64 target.

/// `f` of each lane, as a loop: `array::map` goes through `try_map`, which LLVM leaves
/// out of line once `f` is a whole kernel, and then nothing is packed.
#[inline(always)]
fn symdyn_each<const N: usize>(x: [f64; N], f: impl Fn(f64) -> f64) -> [f64; N] {
    let mut r = [0.0; N];
    for i in 0..N {
        r[i] = f(x[i]);
    }
    r
}

/// [`symdyn_atan`] with selects instead of branches (what its lanes need; the scalar form
/// keeps the branches, which are predicted where a model's arguments stay in a range).
#[inline(always)]
#[allow(clippy::approx_constant)]
fn symdyn_atan_lane(x: f64) -> f64 {
    const T1: f64 = 0.41421356237309503;
    const T3: f64 = 2.414213562373095;
    const PIO4_HI: f64 = 0.7853981633974483;
    const PIO4_LO: f64 = 3.061616997868383e-17;
    let a = f64::from_bits(x.to_bits() & !(1u64 << 63));
    let big = a > T3;
    // 1 above tan(π/8), else 0: below tan(3π/8) `a - m` is a - 1 or a, `m·a + 1` is
    // a + 1 or 1 (NaN only where a is NaN, whose quotient is NaN either way), and m + b
    // counts the quarters of π/2 (π/2 = 2·(π/4) exactly, in both parts): the bits of the
    // scalar kernel's three-way choice with two selects instead of eight.
    let m = symdyn_sel(a > T1, 1.0, 0.0);
    let b = symdyn_sel(big, 1.0, 0.0);
    let num = symdyn_sel(big, -1.0, a - m);
    let den = symdyn_sel(big, a, m * a + 1.0);
    let k = m + b;
    symdyn_atan_tail(x, num / den, k * PIO4_HI, k * PIO4_LO)
}

/// `atan` of each lane; a group within ±tan(π/8) skips the division (as the scalar
/// kernel does).
#[inline(always)]
fn symdyn_atan_lanes<const N: usize>(x: [f64; N]) -> [f64; N] {
    if symdyn_all_within(&x, 0.41421356237309503) {
        symdyn_each(x, |v| {
            let a = f64::from_bits(v.to_bits() & !(1u64 << 63));
            symdyn_atan_tail(v, a, 0.0, 0.0)
        })
    } else {
        symdyn_each(x, symdyn_atan_lane)
    }
}

/// `atan2` of each pair of lanes.
#[inline(always)]
fn symdyn_atan2_lanes<const N: usize>(y: [f64; N], x: [f64; N]) -> [f64; N] {
    let mut r = [0.0; N];
    for i in 0..N {
        r[i] = symdyn_atan2(y[i], x[i]);
    }
    r
}

/// `exp` of each lane.
#[inline(always)]
fn symdyn_exp_lanes<const N: usize>(x: [f64; N]) -> [f64; N] {
    symdyn_each(x, symdyn_exp)
}

/// `tanh` of each lane; a group beyond ±20 (saturated smoothing functions) is ±1
/// without the exponential, the kernel's own value there.
#[inline(always)]
fn symdyn_tanh_lanes<const N: usize>(x: [f64; N]) -> [f64; N] {
    let mut saturated = true;
    for v in &x {
        saturated &= f64::from_bits(v.to_bits() & !(1u64 << 63)) > 20.0;
    }
    if saturated {
        symdyn_each(x, |v| symdyn_with_sign(1.0, v))
    } else {
        symdyn_each(x, symdyn_tanh)
    }
}

/// `ln` of each lane.
#[inline(always)]
fn symdyn_ln_lanes<const N: usize>(x: [f64; N]) -> [f64; N] {
    symdyn_each(x, symdyn_ln)
}

/// sin (`cos` false) or cos (`cos` true) of x for |x| ≤ SYMDYN_TRIG_LIMIT, branch-free:
/// the reduction of [`symdyn_reduce_pio2`] with the quadrant read from the rounding's
/// bits, both polynomials, and the quadrant's one selected; the scalar kernels' bits
/// (their fast path is this with k = 0, since x·2/π rounds to 0 for every |x| ≤ π/4)
/// except that sin(-0) gives +0, which the caller puts right.
#[inline(always)]
fn symdyn_sincos_lane(x: f64, cos: bool) -> f64 {
    let (s, tail, q) = symdyn_reduce_lane(x);
    symdyn_quadrant(
        q.wrapping_add(cos as u64),
        symdyn_sin_kernel(s, tail),
        symdyn_cos_kernel(s, tail),
    )
}

/// The reduction of [`symdyn_reduce_pio2`] without a branch or a conversion: the pair
/// (r, tail) and the bits of the rounding, whose low bits are k mod 4 (two's complement).
#[inline(always)]
fn symdyn_reduce_lane(x: f64) -> (f64, f64, u64) {
    const MAGIC: f64 = 6755399441055744.0;
    const P1: f64 = 1.5707963267341256;
    const P2: f64 = 6.077100506303966e-11;
    const P3: f64 = 2.0222662487111665e-21;
    const P4: f64 = 8.4784276603689e-32;
    let m = x * core::f64::consts::FRAC_2_PI + MAGIC;
    let k = m - MAGIC;
    let t1 = x - k * P1;
    let (r, e1) = symdyn_two_sum(t1, -(k * P2));
    let (r, e2) = symdyn_two_sum(r, -(k * P3));
    let e = (e1 + e2) - k * P4;
    let s = r + e;
    let tail = e - (s - r);
    (s, tail, m.to_bits())
}

/// sin of quadrant `q` (mod 4) from the two polynomials at the reduced argument; cos(x)
/// is sin of the next quadrant.
#[inline(always)]
fn symdyn_quadrant(q: u64, sin: f64, cos: f64) -> f64 {
    let v = symdyn_sel(q & 1 == 0, sin, cos);
    f64::from_bits(v.to_bits() ^ ((q & 2) << 62))
}

/// `(sin x, cos x)` of each lane, with the bits of [`symdyn_sin_lanes`] and
/// [`symdyn_cos_lanes`] but one reduction and one evaluation of each polynomial for
/// both: what the derivative of a `sin` (a tyre's `sin(C atan(..))`) costs beside it.
#[inline(always)]
fn symdyn_sincos_lanes<const N: usize>(x: [f64; N]) -> ([f64; N], [f64; N]) {
    let (mut s, mut c) = (x, x);
    if symdyn_all_within(&x, core::f64::consts::FRAC_PI_4) {
        for i in 0..N {
            let a = f64::from_bits(x[i].to_bits() & !(1u64 << 63));
            s[i] = symdyn_with_sign(symdyn_sin_kernel(a, 0.0), x[i]);
            c[i] = symdyn_cos_kernel(x[i], 0.0);
        }
    } else if symdyn_all_within(&x, SYMDYN_TRIG_LIMIT) {
        for i in 0..N {
            let (r, tail, q) = symdyn_reduce_lane(x[i]);
            let (ps, pc) = (symdyn_sin_kernel(r, tail), symdyn_cos_kernel(r, tail));
            s[i] = symdyn_sel(x[i] == 0.0, x[i], symdyn_quadrant(q, ps, pc));
            c[i] = symdyn_quadrant(q.wrapping_add(1), ps, pc);
        }
    } else {
        for i in 0..N {
            s[i] = symdyn_sin(x[i]);
            c[i] = symdyn_cos(x[i]);
        }
    }
    (s, c)
}

/// Whether every lane is within ±`limit`.
#[inline(always)]
fn symdyn_all_within<const N: usize>(x: &[f64; N], limit: f64) -> bool {
    // On bits: for a float without its sign the bits order as the values do, and NaN's
    // are above inf's, so the largest |x| decides, NaN included, with one compare.
    let mut largest = 0u64;
    for v in x {
        largest = largest.max(v.to_bits() & !(1u64 << 63));
    }
    largest <= limit.to_bits()
}

/// `sin` of each lane, on one of three paths chosen for the whole group (a model's angles
/// keep to one for long, so the branch is predicted): within ±π/4 the packed polynomial,
/// within the reduction's range the packed reduction and both polynomials, else (huge,
/// inf, NaN) the scalar kernel per lane.
#[inline(always)]
fn symdyn_sin_lanes<const N: usize>(x: [f64; N]) -> [f64; N] {
    if symdyn_all_within(&x, core::f64::consts::FRAC_PI_4) {
        symdyn_each(x, |v| {
            let a = f64::from_bits(v.to_bits() & !(1u64 << 63));
            symdyn_with_sign(symdyn_sin_kernel(a, 0.0), v)
        })
    } else if symdyn_all_within(&x, SYMDYN_TRIG_LIMIT) {
        symdyn_each(x, |v| symdyn_sel(v == 0.0, v, symdyn_sincos_lane(v, false)))
    } else {
        symdyn_each(x, symdyn_sin)
    }
}

/// `cos` of each lane, as [`symdyn_sin_lanes`].
#[inline(always)]
fn symdyn_cos_lanes<const N: usize>(x: [f64; N]) -> [f64; N] {
    if symdyn_all_within(&x, core::f64::consts::FRAC_PI_4) {
        symdyn_each(x, |v| symdyn_cos_kernel(v, 0.0))
    } else if symdyn_all_within(&x, SYMDYN_TRIG_LIMIT) {
        symdyn_each(x, |v| symdyn_sincos_lane(v, true))
    } else {
        symdyn_each(x, symdyn_cos)
    }
}
