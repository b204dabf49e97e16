// symdyn's AVX2 lane kernels: four f64 lanes in one ymm register, the operations of the
// scalar lane kernels (emit/kernels.rs) in the same order, so the same bits (AVX2 without
// FMA rounds every operation as SSE2 does). LLVM packs the scalar lanes only in part
// inside a long model body; written with the intrinsics, a group is packed whole
// (vehicle14's rhs: atan -19 %, exp -4 %, sin and cos even or -2 %; tanh in this form
// measured even, so it keeps its scalar lanes). A kernel with a scalar fallback returns
// `None` for it, and its wrapper falls back: inside the AVX2 function the fallback made
// it too big to inline, and the call spilled the model's registers (sin and cos were
// then 12 % slower than their scalar lanes).
//
// Copied verbatim into generated files that have lane groups and the wide copy, beside
// emit/kernels.rs (included by codegen/tests/kernels.rs, which checks the bits). Only code
// that knows AVX2 is on calls a `symdyn_*_wide::<true>` (the wide copy of a function, or a
// build with AVX2 on); everywhere else the const `W` is false and the scalar lanes run.
// That contract is the type's, not a comment's: the kernels are `unsafe fn`s, and so are
// the generated bodies that take `W` and call them.

/// `atan` of four lanes: [`symdyn_atan_lanes`], with AVX2 when `W`.
///
/// # Safety
///
/// `W` only where AVX and AVX2 are available.
#[inline(always)]
unsafe fn symdyn_atan_wide<const W: bool>(x: [f64; 4]) -> [f64; 4] {
    #[cfg(target_arch = "x86_64")]
    if W {
        // SAFETY: `W` is true only where AVX and AVX2 are on (this fn's contract).
        return unsafe { symdyn_v4::atan(x) };
    }
    symdyn_atan_lanes(x)
}

/// `exp` of four lanes: [`symdyn_exp_lanes`], with AVX2 when `W`.
///
/// # Safety
///
/// `W` only where AVX and AVX2 are available.
#[inline(always)]
unsafe fn symdyn_exp_wide<const W: bool>(x: [f64; 4]) -> [f64; 4] {
    #[cfg(target_arch = "x86_64")]
    if W {
        // SAFETY: `W` is true only where AVX and AVX2 are on (this fn's contract).
        return unsafe { symdyn_v4::exp(x) };
    }
    symdyn_exp_lanes(x)
}

/// `sin` of four lanes: [`symdyn_sin_lanes`], with AVX2 when `W`.
///
/// # Safety
///
/// `W` only where AVX and AVX2 are available.
#[inline(always)]
unsafe fn symdyn_sin_wide<const W: bool>(x: [f64; 4]) -> [f64; 4] {
    #[cfg(target_arch = "x86_64")]
    if W {
        // SAFETY: `W` is true only where AVX and AVX2 are on (this fn's contract).
        if let Some(r) = unsafe { symdyn_v4::sin(x) } {
            return r;
        }
    }
    symdyn_sin_lanes(x)
}

/// `(sin, cos)` of four lanes: [`symdyn_sincos_lanes`], with AVX2 when `W`.
///
/// # Safety
///
/// `W` only where AVX and AVX2 are available.
#[inline(always)]
unsafe fn symdyn_sincos_wide<const W: bool>(x: [f64; 4]) -> ([f64; 4], [f64; 4]) {
    #[cfg(target_arch = "x86_64")]
    if W {
        // SAFETY: `W` is true only where AVX and AVX2 are on (this fn's contract).
        if let Some(r) = unsafe { symdyn_v4::sincos(x) } {
            return r;
        }
    }
    symdyn_sincos_lanes(x)
}

/// `cos` of four lanes: [`symdyn_cos_lanes`], with AVX2 when `W`.
///
/// # Safety
///
/// `W` only where AVX and AVX2 are available.
#[inline(always)]
unsafe fn symdyn_cos_wide<const W: bool>(x: [f64; 4]) -> [f64; 4] {
    #[cfg(target_arch = "x86_64")]
    if W {
        // SAFETY: `W` is true only where AVX and AVX2 are on (this fn's contract).
        if let Some(r) = unsafe { symdyn_v4::cos(x) } {
            return r;
        }
    }
    symdyn_cos_lanes(x)
}

// The lane helpers of packs (emit/lanes.rs): the arithmetic of isomorphic subgraphs,
// four lanes at once. Each lane has the bits of the scalar operation: IEEE `+ - * /` and
// `sqrt` are correctly rounded however they are packed, `-x` and `abs` are sign bits, and
// `min`/`max` are written lane by lane for LLVM to pack (its vector `maxnum` is the
// scalar one's lowering).

/// `a + b` of four lanes, with AVX2 when `W`.
///
/// # Safety
///
/// `W` only where AVX and AVX2 are available.
#[inline(always)]
unsafe fn symdyn_vadd_wide<const W: bool>(a: [f64; 4], b: [f64; 4]) -> [f64; 4] {
    #[cfg(target_arch = "x86_64")]
    if W {
        // SAFETY: `W` is true only where AVX and AVX2 are on (this fn's contract).
        return unsafe { symdyn_v4::lanes_add(a, b) };
    }
    [a[0] + b[0], a[1] + b[1], a[2] + b[2], a[3] + b[3]]
}

/// `a - b` of four lanes, with AVX2 when `W`.
///
/// # Safety
///
/// `W` only where AVX and AVX2 are available.
#[inline(always)]
unsafe fn symdyn_vsub_wide<const W: bool>(a: [f64; 4], b: [f64; 4]) -> [f64; 4] {
    #[cfg(target_arch = "x86_64")]
    if W {
        // SAFETY: `W` is true only where AVX and AVX2 are on (this fn's contract).
        return unsafe { symdyn_v4::lanes_sub(a, b) };
    }
    [a[0] - b[0], a[1] - b[1], a[2] - b[2], a[3] - b[3]]
}

/// `a * b` of four lanes, with AVX2 when `W`.
///
/// # Safety
///
/// `W` only where AVX and AVX2 are available.
#[inline(always)]
unsafe fn symdyn_vmul_wide<const W: bool>(a: [f64; 4], b: [f64; 4]) -> [f64; 4] {
    #[cfg(target_arch = "x86_64")]
    if W {
        // SAFETY: `W` is true only where AVX and AVX2 are on (this fn's contract).
        return unsafe { symdyn_v4::lanes_mul(a, b) };
    }
    [a[0] * b[0], a[1] * b[1], a[2] * b[2], a[3] * b[3]]
}

/// `a / b` of four lanes, with AVX2 when `W`.
///
/// # Safety
///
/// `W` only where AVX and AVX2 are available.
#[inline(always)]
unsafe fn symdyn_vdiv_wide<const W: bool>(a: [f64; 4], b: [f64; 4]) -> [f64; 4] {
    #[cfg(target_arch = "x86_64")]
    if W {
        // SAFETY: `W` is true only where AVX and AVX2 are on (this fn's contract).
        return unsafe { symdyn_v4::lanes_div(a, b) };
    }
    [a[0] / b[0], a[1] / b[1], a[2] / b[2], a[3] / b[3]]
}

/// `-a` of four lanes (the sign bits flipped), with AVX2 when `W`.
///
/// # Safety
///
/// `W` only where AVX and AVX2 are available.
#[inline(always)]
unsafe fn symdyn_vneg_wide<const W: bool>(a: [f64; 4]) -> [f64; 4] {
    #[cfg(target_arch = "x86_64")]
    if W {
        // SAFETY: `W` is true only where AVX and AVX2 are on (this fn's contract).
        return unsafe { symdyn_v4::lanes_neg(a) };
    }
    [-a[0], -a[1], -a[2], -a[3]]
}

/// `|a|` of four lanes (the sign bits cleared), with AVX2 when `W`.
///
/// # Safety
///
/// `W` only where AVX and AVX2 are available.
#[inline(always)]
unsafe fn symdyn_vabs_wide<const W: bool>(a: [f64; 4]) -> [f64; 4] {
    #[cfg(target_arch = "x86_64")]
    if W {
        // SAFETY: `W` is true only where AVX and AVX2 are on (this fn's contract).
        return unsafe { symdyn_v4::lanes_abs(a) };
    }
    [f64::abs(a[0]), f64::abs(a[1]), f64::abs(a[2]), f64::abs(a[3])]
}

/// `sqrt` of four lanes, with AVX2 when `W`, else `f` (the target's scalar `sqrt`, which
/// is correctly rounded as the AVX2 one is) lane by lane.
///
/// # Safety
///
/// `W` only where AVX and AVX2 are available.
#[inline(always)]
unsafe fn symdyn_vsqrt_wide<const W: bool>(a: [f64; 4], f: fn(f64) -> f64) -> [f64; 4] {
    #[cfg(target_arch = "x86_64")]
    if W {
        // SAFETY: `W` is true only where AVX and AVX2 are on (this fn's contract).
        return unsafe { symdyn_v4::lanes_sqrt(a) };
    }
    [f(a[0]), f(a[1]), f(a[2]), f(a[3])]
}

/// `min(a, b)` of four lanes, lane by lane (`W` only for a uniform call).
///
/// # Safety
///
/// None needed; `unsafe` as the other lane helpers.
#[inline(always)]
unsafe fn symdyn_vmin_wide<const W: bool>(a: [f64; 4], b: [f64; 4]) -> [f64; 4] {
    [
        f64::min(a[0], b[0]),
        f64::min(a[1], b[1]),
        f64::min(a[2], b[2]),
        f64::min(a[3], b[3]),
    ]
}

/// `max(a, b)` of four lanes, lane by lane (`W` only for a uniform call).
///
/// # Safety
///
/// None needed; `unsafe` as the other lane helpers.
#[inline(always)]
unsafe fn symdyn_vmax_wide<const W: bool>(a: [f64; 4], b: [f64; 4]) -> [f64; 4] {
    [
        f64::max(a[0], b[0]),
        f64::max(a[1], b[1]),
        f64::max(a[2], b[2]),
        f64::max(a[3], b[3]),
    ]
}

/// The comparison `P` (an AVX predicate: `_CMP_LT_OQ`, `_LE_OQ`, `_GT_OQ`, `_GE_OQ`,
/// `_EQ_OQ`, `_NEQ_UQ`) of four lanes as a mask (all bits set where true), with AVX2 when
/// `W`; ordered as Rust's `<` (false on NaN), unordered for `!=` (true on NaN).
///
/// # Safety
///
/// `W` only where AVX and AVX2 are available.
#[inline(always)]
unsafe fn symdyn_vcmp_wide<const W: bool, const P: i32>(a: [f64; 4], b: [f64; 4]) -> [f64; 4] {
    #[cfg(target_arch = "x86_64")]
    if W {
        // SAFETY: `W` is true only where AVX and AVX2 are on (this fn's contract).
        return unsafe { symdyn_v4::lanes_cmp::<P>(a, b) };
    }
    let f = |x: f64, y: f64| match P {
        0x11 => x < y,
        0x12 => x <= y,
        0x1e => x > y,
        0x1d => x >= y,
        0x00 => x == y,
        _ => x != y,
    };
    symdyn_vmask([f(a[0], b[0]), f(a[1], b[1]), f(a[2], b[2]), f(a[3], b[3])])
}

/// Four lanes' truth as a mask: all bits set where true.
#[inline(always)]
fn symdyn_vmask(c: [bool; 4]) -> [f64; 4] {
    c.map(|c| f64::from_bits(if c { u64::MAX } else { 0 }))
}

/// A mask's four lanes as truth.
#[inline(always)]
fn symdyn_vbools(m: [f64; 4]) -> [bool; 4] {
    m.map(|m| m.to_bits() != 0)
}

/// `if c { a } else { b }` of four lanes, `c` a mask: a blend of both arms (each lane
/// one arm's bits), with AVX2 when `W`.
///
/// # Safety
///
/// `W` only where AVX and AVX2 are available.
#[inline(always)]
unsafe fn symdyn_vsel_wide<const W: bool>(c: [f64; 4], a: [f64; 4], b: [f64; 4]) -> [f64; 4] {
    #[cfg(target_arch = "x86_64")]
    if W {
        // SAFETY: `W` is true only where AVX and AVX2 are on (this fn's contract).
        return unsafe { symdyn_v4::lanes_sel(c, a, b) };
    }
    let s = |l: usize| if c[l].to_bits() != 0 { a[l] } else { b[l] };
    [s(0), s(1), s(2), s(3)]
}

/// The four-lane kernels, on `__m256d`.
#[cfg(target_arch = "x86_64")]
#[allow(unused_unsafe, clippy::excessive_precision, clippy::approx_constant)]
mod symdyn_v4 {
    use core::arch::x86_64::*;

    /// Four copies of `k`.
    #[target_feature(enable = "avx,avx2")]
    #[inline]
    unsafe fn splat(k: f64) -> __m256d {
        unsafe { _mm256_set1_pd(k) }
    }

    /// `|x|` of each lane (the sign bit cleared).
    #[target_feature(enable = "avx,avx2")]
    #[inline]
    unsafe fn abs(x: __m256d) -> __m256d {
        unsafe { _mm256_andnot_pd(_mm256_set1_pd(-0.0), x) }
    }

    /// Whether every lane's |x| (`a`) is at most `limit`, on bits, as
    /// `symdyn_all_within`: NaN is above every limit.
    #[target_feature(enable = "avx,avx2")]
    #[inline]
    unsafe fn all_within(a: __m256d, limit: f64) -> bool {
        unsafe {
            let over = _mm256_cmpgt_epi64(
                _mm256_castpd_si256(a),
                _mm256_set1_epi64x(limit.to_bits() as i64),
            );
            _mm256_testz_si256(over, over) != 0
        }
    }

    /// `a + b`, `a - b`, `a * b`.
    #[target_feature(enable = "avx,avx2")]
    #[inline]
    unsafe fn add(a: __m256d, b: __m256d) -> __m256d {
        unsafe { _mm256_add_pd(a, b) }
    }
    #[target_feature(enable = "avx,avx2")]
    #[inline]
    unsafe fn sub(a: __m256d, b: __m256d) -> __m256d {
        unsafe { _mm256_sub_pd(a, b) }
    }
    #[target_feature(enable = "avx,avx2")]
    #[inline]
    unsafe fn mul(a: __m256d, b: __m256d) -> __m256d {
        unsafe { _mm256_mul_pd(a, b) }
    }

    /// `c0 + s * c1` of each lane: a pair of a polynomial's terms.
    #[target_feature(enable = "avx,avx2")]
    #[inline]
    unsafe fn lin(c0: f64, s: __m256d, c1: f64) -> __m256d {
        unsafe { add(splat(c0), mul(s, splat(c1))) }
    }

    /// `symdyn_atan_tail` of each lane.
    #[target_feature(enable = "avx,avx2")]
    #[inline]
    unsafe fn atan_tail(x: __m256d, r: __m256d, hi: __m256d, lo: __m256d) -> __m256d {
        unsafe {
            let s = mul(r, r);
            let s2 = mul(s, s);
            let s4 = mul(s2, s2);
            let p01 = lin(-0.3333333333333333, s, 0.1999999999999552);
            let p23 = lin(-0.14285714284666542, s, 0.11111111015256361);
            let p45 = lin(-0.09090904578123903, s, 0.07692183190826087);
            let p67 = lin(-0.06664511447381948, s, 0.0585814891280221);
            let p89 = lin(-0.0508544973794026, s, 0.03923165829558719);
            let p = add(
                add(p01, mul(s2, p23)),
                mul(
                    s4,
                    add(
                        add(p45, mul(s2, p67)),
                        mul(s4, add(p89, mul(s2, splat(-0.01917688711906226)))),
                    ),
                ),
            );
            let y = add(hi, add(r, add(mul(mul(r, s), p), lo)));
            _mm256_or_pd(y, _mm256_and_pd(x, splat(-0.0)))
        }
    }

    /// `symdyn_atan_lanes` of four lanes.
    #[target_feature(enable = "avx,avx2")]
    #[inline]
    pub(super) unsafe fn atan(x: [f64; 4]) -> [f64; 4] {
        unsafe {
            let v = load(x);
            let a = abs(v);
            let zero = _mm256_setzero_pd();
            let y = if all_within(a, 0.41421356237309503) {
                atan_tail(v, a, zero, zero)
            } else {
                // `symdyn_atan_lane`: m and b are 1 or 0, the selects are blends.
                let one = splat(1.0);
                let big = _mm256_cmp_pd::<_CMP_GT_OQ>(a, splat(2.414213562373095));
                let m = _mm256_and_pd(
                    _mm256_cmp_pd::<_CMP_GT_OQ>(a, splat(0.41421356237309503)),
                    one,
                );
                let b = _mm256_and_pd(big, one);
                let num = sel(big, splat(-1.0), sub(a, m));
                let den = sel(big, a, add(mul(m, a), one));
                let k = add(m, b);
                atan_tail(
                    v,
                    _mm256_div_pd(num, den),
                    mul(k, splat(0.7853981633974483)),
                    mul(k, splat(3.061616997868383e-17)),
                )
            };
            store(y)
        }
    }

    /// `symdyn_sel(c, a, b)` of each lane, `c` a compare mask.
    #[target_feature(enable = "avx,avx2")]
    #[inline]
    unsafe fn sel(c: __m256d, a: __m256d, b: __m256d) -> __m256d {
        unsafe { _mm256_blendv_pd(b, a, c) }
    }

    /// Loads and stores of four lanes.
    #[target_feature(enable = "avx,avx2")]
    #[inline]
    unsafe fn load(x: [f64; 4]) -> __m256d {
        unsafe { _mm256_loadu_pd(x.as_ptr()) }
    }
    #[target_feature(enable = "avx,avx2")]
    #[inline]
    unsafe fn store(v: __m256d) -> [f64; 4] {
        let mut out = [0.0; 4];
        unsafe { _mm256_storeu_pd(out.as_mut_ptr(), v) };
        out
    }

    /// The pack helpers' operations on four lanes.
    #[target_feature(enable = "avx,avx2")]
    #[inline]
    pub(super) unsafe fn lanes_add(a: [f64; 4], b: [f64; 4]) -> [f64; 4] {
        unsafe { store(add(load(a), load(b))) }
    }
    #[target_feature(enable = "avx,avx2")]
    #[inline]
    pub(super) unsafe fn lanes_sub(a: [f64; 4], b: [f64; 4]) -> [f64; 4] {
        unsafe { store(sub(load(a), load(b))) }
    }
    #[target_feature(enable = "avx,avx2")]
    #[inline]
    pub(super) unsafe fn lanes_mul(a: [f64; 4], b: [f64; 4]) -> [f64; 4] {
        unsafe { store(mul(load(a), load(b))) }
    }
    #[target_feature(enable = "avx,avx2")]
    #[inline]
    pub(super) unsafe fn lanes_div(a: [f64; 4], b: [f64; 4]) -> [f64; 4] {
        unsafe { store(_mm256_div_pd(load(a), load(b))) }
    }
    #[target_feature(enable = "avx,avx2")]
    #[inline]
    pub(super) unsafe fn lanes_neg(a: [f64; 4]) -> [f64; 4] {
        unsafe { store(_mm256_xor_pd(load(a), splat(-0.0))) }
    }
    #[target_feature(enable = "avx,avx2")]
    #[inline]
    pub(super) unsafe fn lanes_abs(a: [f64; 4]) -> [f64; 4] {
        unsafe { store(abs(load(a))) }
    }
    #[target_feature(enable = "avx,avx2")]
    #[inline]
    pub(super) unsafe fn lanes_sqrt(a: [f64; 4]) -> [f64; 4] {
        unsafe { store(_mm256_sqrt_pd(load(a))) }
    }

    #[target_feature(enable = "avx,avx2")]
    #[inline]
    pub(super) unsafe fn lanes_cmp<const P: i32>(a: [f64; 4], b: [f64; 4]) -> [f64; 4] {
        unsafe { store(_mm256_cmp_pd::<P>(load(a), load(b))) }
    }
    #[target_feature(enable = "avx,avx2")]
    #[inline]
    pub(super) unsafe fn lanes_sel(c: [f64; 4], a: [f64; 4], b: [f64; 4]) -> [f64; 4] {
        unsafe { store(sel(load(c), load(a), load(b))) }
    }

    /// `symdyn_round` of each lane.
    #[target_feature(enable = "avx,avx2")]
    #[inline]
    unsafe fn round(v: __m256d) -> __m256d {
        unsafe {
            let magic = splat(6755399441055744.0);
            sub(add(v, magic), magic)
        }
    }

    /// `symdyn_pow2` of each lane.
    #[target_feature(enable = "avx,avx2")]
    #[inline]
    unsafe fn pow2(k: __m256d) -> __m256d {
        unsafe {
            let b = _mm256_castpd_si256(add(k, splat(6755399441055744.0)));
            let e = _mm256_add_epi64(_mm256_slli_epi64::<52>(b), _mm256_set1_epi64x(1023 << 52));
            _mm256_castsi256_pd(e)
        }
    }

    /// `symdyn_exp` of each lane.
    #[target_feature(enable = "avx,avx2")]
    #[inline]
    unsafe fn exp_v(x: __m256d) -> __m256d {
        unsafe {
            // `f64::clamp`: below, then above, so NaN passes through.
            let lo = splat(-746.0);
            let hi = splat(710.0);
            let xc = sel(_mm256_cmp_pd::<_CMP_LT_OQ>(x, lo), lo, x);
            let xc = sel(_mm256_cmp_pd::<_CMP_GT_OQ>(xc, hi), hi, xc);
            let kf = round(mul(xc, splat(core::f64::consts::LOG2_E)));
            let r = sub(
                sub(xc, mul(kf, splat(0.6931471803691238))),
                mul(kf, splat(1.9082149292705877e-10)),
            );
            let r2 = mul(r, r);
            let r4 = mul(r2, r2);
            let e01 = lin(0.5, r, 0.16666666666666666);
            let e23 = lin(0.04166666666666668, r, 0.008333333333333333);
            let e45 = lin(0.0013888888888879004, r, 0.00019841269841263252);
            let e67 = lin(2.480158733663095e-05, r, 2.7557319247344507e-06);
            let e89 = lin(2.755726307730941e-07, r, 2.5052070959803662e-08);
            let e1011 = lin(2.091821231913398e-09, r, 1.6086677666787362e-10);
            let e = add(
                add(e01, mul(r2, e23)),
                mul(
                    r4,
                    add(add(e45, mul(r2, e67)), mul(r4, add(e89, mul(r2, e1011)))),
                ),
            );
            let y = add(splat(1.0), add(r, mul(r2, e)));
            let k1 = round(mul(kf, splat(0.5)));
            mul(mul(y, pow2(k1)), pow2(sub(kf, k1)))
        }
    }

    /// `symdyn_exp_lanes` of four lanes.
    #[target_feature(enable = "avx,avx2")]
    #[inline]
    pub(super) unsafe fn exp(x: [f64; 4]) -> [f64; 4] {
        unsafe { store(exp_v(load(x))) }
    }

    /// `-x` (the sign bit flipped).
    #[target_feature(enable = "avx,avx2")]
    #[inline]
    unsafe fn neg(x: __m256d) -> __m256d {
        unsafe { _mm256_xor_pd(x, splat(-0.0)) }
    }

    /// `symdyn_with_sign(x, sign)` of each lane.
    #[target_feature(enable = "avx,avx2")]
    #[inline]
    unsafe fn with_sign(x: __m256d, sign: __m256d) -> __m256d {
        unsafe { _mm256_or_pd(abs(x), _mm256_and_pd(sign, splat(-0.0))) }
    }

    /// `symdyn_sin_kernel` of each lane.
    #[target_feature(enable = "avx,avx2")]
    #[inline]
    unsafe fn sin_kernel(r: __m256d, tail: __m256d) -> __m256d {
        unsafe {
            let z = mul(r, r);
            let z2 = mul(z, z);
            let s01 = add(
                splat(-0.16666666666666666),
                mul(z, splat(0.008333333333333331)),
            );
            let s23 = add(
                splat(-0.00019841269841265065),
                mul(z, splat(2.7557319219339167e-06)),
            );
            let s45 = add(
                splat(-2.5052106232447578e-08),
                mul(z, splat(1.6058531618986147e-10)),
            );
            let s = add(
                add(s01, mul(z2, s23)),
                mul(
                    mul(z2, z2),
                    add(s45, mul(z2, splat(-7.586697117706918e-13))),
                ),
            );
            let one_minus = sub(splat(1.0), mul(splat(0.5), z));
            add(r, add(mul(mul(r, z), s), mul(tail, one_minus)))
        }
    }

    /// `symdyn_cos_kernel` of each lane.
    #[target_feature(enable = "avx,avx2")]
    #[inline]
    unsafe fn cos_kernel(r: __m256d, tail: __m256d) -> __m256d {
        unsafe {
            let z = mul(r, r);
            let z2 = mul(z, z);
            let c01 = add(
                splat(0.041666666666666664),
                mul(z, splat(-0.0013888888888888887)),
            );
            let c23 = add(
                splat(2.4801587301584645e-05),
                mul(z, splat(-2.7557319221402824e-07)),
            );
            let c45 = add(
                splat(2.087675579108042e-09),
                mul(z, splat(-1.1470460887609959e-11)),
            );
            let c = add(
                add(c01, mul(z2, c23)),
                mul(
                    mul(z2, z2),
                    add(c45, mul(z2, splat(4.7458719020432915e-14))),
                ),
            );
            let hz = mul(splat(0.5), z);
            let w = sub(splat(1.0), hz);
            add(
                w,
                add(sub(sub(splat(1.0), w), hz), sub(mul(z2, c), mul(r, tail))),
            )
        }
    }

    /// `symdyn_two_sum` of each lane.
    #[target_feature(enable = "avx,avx2")]
    #[inline]
    unsafe fn two_sum(x: __m256d, y: __m256d) -> (__m256d, __m256d) {
        unsafe {
            let s = add(x, y);
            let yy = sub(s, x);
            let e = add(sub(x, sub(s, yy)), sub(y, yy));
            (s, e)
        }
    }

    /// `symdyn_reduce_lane` of each lane: (r, tail) and the rounding's bits.
    #[target_feature(enable = "avx,avx2")]
    #[inline]
    unsafe fn reduce(x: __m256d) -> (__m256d, __m256d, __m256i) {
        unsafe {
            let magic = splat(6755399441055744.0);
            let m = add(mul(x, splat(core::f64::consts::FRAC_2_PI)), magic);
            let k = sub(m, magic);
            let t1 = sub(x, mul(k, splat(1.5707963267341256)));
            let (r, e1) = two_sum(t1, neg(mul(k, splat(6.077100506303966e-11))));
            let (r, e2) = two_sum(r, neg(mul(k, splat(2.0222662487111665e-21))));
            let e = sub(add(e1, e2), mul(k, splat(8.4784276603689e-32)));
            let s = add(r, e);
            let tail = sub(e, sub(s, r));
            (s, tail, _mm256_castpd_si256(m))
        }
    }

    /// `symdyn_quadrant(q, sin, cos)` of each lane.
    #[target_feature(enable = "avx,avx2")]
    #[inline]
    unsafe fn quadrant(q: __m256i, sin: __m256d, cos: __m256d) -> __m256d {
        unsafe {
            // Bit 0 of q into the sign bit picks cos (blendv reads the sign); bit 1
            // shifted there flips the sign.
            let odd = _mm256_castsi256_pd(_mm256_slli_epi64::<63>(q));
            let v = _mm256_blendv_pd(sin, cos, odd);
            let flip = _mm256_and_pd(_mm256_castsi256_pd(_mm256_slli_epi64::<62>(q)), splat(-0.0));
            _mm256_xor_pd(v, flip)
        }
    }

    /// `q + 1` of each lane (wrapping).
    #[target_feature(enable = "avx,avx2")]
    #[inline]
    unsafe fn next(q: __m256i) -> __m256i {
        unsafe { _mm256_add_epi64(q, _mm256_set1_epi64x(1)) }
    }

    /// `x == 0.0` of each lane, as a mask.
    #[target_feature(enable = "avx,avx2")]
    #[inline]
    unsafe fn is_zero(x: __m256d) -> __m256d {
        unsafe { _mm256_cmp_pd::<_CMP_EQ_OQ>(x, _mm256_setzero_pd()) }
    }

    /// `symdyn_sin_lanes` of four lanes; the huge, inf and NaN groups take the scalar
    /// lanes, as there.
    #[target_feature(enable = "avx,avx2")]
    #[inline]
    pub(super) unsafe fn sin(x: [f64; 4]) -> Option<[f64; 4]> {
        unsafe {
            let v = load(x);
            let a = abs(v);
            if all_within(a, core::f64::consts::FRAC_PI_4) {
                Some(store(with_sign(sin_kernel(a, _mm256_setzero_pd()), v)))
            } else if all_within(a, super::SYMDYN_TRIG_LIMIT) {
                let (r, tail, q) = reduce(v);
                let y = quadrant(q, sin_kernel(r, tail), cos_kernel(r, tail));
                Some(store(sel(is_zero(v), v, y)))
            } else {
                None
            }
        }
    }

    /// `symdyn_cos_lanes` of four lanes.
    #[target_feature(enable = "avx,avx2")]
    #[inline]
    pub(super) unsafe fn cos(x: [f64; 4]) -> Option<[f64; 4]> {
        unsafe {
            let v = load(x);
            let a = abs(v);
            if all_within(a, core::f64::consts::FRAC_PI_4) {
                Some(store(cos_kernel(v, _mm256_setzero_pd())))
            } else if all_within(a, super::SYMDYN_TRIG_LIMIT) {
                let (r, tail, q) = reduce(v);
                Some(store(quadrant(
                    next(q),
                    sin_kernel(r, tail),
                    cos_kernel(r, tail),
                )))
            } else {
                None
            }
        }
    }

    /// `symdyn_sincos_lanes` of four lanes.
    #[target_feature(enable = "avx,avx2")]
    #[inline]
    pub(super) unsafe fn sincos(x: [f64; 4]) -> Option<([f64; 4], [f64; 4])> {
        unsafe {
            let v = load(x);
            let a = abs(v);
            if all_within(a, core::f64::consts::FRAC_PI_4) {
                let zero = _mm256_setzero_pd();
                Some((
                    store(with_sign(sin_kernel(a, zero), v)),
                    store(cos_kernel(v, zero)),
                ))
            } else if all_within(a, super::SYMDYN_TRIG_LIMIT) {
                let (r, tail, q) = reduce(v);
                let (ps, pc) = (sin_kernel(r, tail), cos_kernel(r, tail));
                Some((
                    store(sel(is_zero(v), v, quadrant(q, ps, pc))),
                    store(quadrant(next(q), ps, pc)),
                ))
            } else {
                None
            }
        }
    }
}
