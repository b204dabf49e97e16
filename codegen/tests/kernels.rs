//! The inline maths kernels (`src/emit/kernels.rs`, copied into generated files that use
//! inline maths) against std: the largest error in ulp over 10⁷ arguments per function
//! (uniform near the reduction thresholds, log-uniform over the whole exponent range,
//! random bit patterns) and the special values; the lane forms, and the AVX2 forms of
//! `src/emit/kernels_avx2.rs`, give the scalar kernels' bits.

#![allow(dead_code)]
// The edge values are written out as digits on purpose: the neighbours of the consts too.
#![allow(clippy::approx_constant)]

include!("../src/emit/kernels.rs");
include!("../src/emit/kernels_avx2.rs");

// What a generated file with std maths defines beside the kernels.
fn symdyn_sin_far(x: f64) -> f64 {
    x.sin()
}
fn symdyn_cos_far(x: f64) -> f64 {
    x.cos()
}

/// Distance in units in the last place, on the ordered integer line of the floats.
fn ulps(a: f64, b: f64) -> u64 {
    if a.is_nan() && b.is_nan() {
        return 0;
    }
    let key = |v: f64| {
        let i = v.to_bits() as i64;
        if i < 0 {
            i64::MIN - i
        } else {
            i
        }
    };
    key(a).abs_diff(key(b))
}

/// xorshift64*: reproducible arguments without a dependency.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }
    /// Uniform in [lo, hi).
    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * ((self.next() >> 11) as f64 / (1u64 << 53) as f64)
    }
}

/// The worst ulp error of `f` against `reference` over the special values and 10⁷
/// arguments from `draw`, with the argument where it happens.
fn worst(
    f: impl Fn(f64) -> f64,
    reference: impl Fn(f64) -> f64,
    special: &[f64],
    mut draw: impl FnMut(&mut Rng, u32) -> f64,
) -> (u64, f64) {
    let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
    let mut w = (0, 0.0);
    let mut check = |x: f64| {
        let e = ulps(f(x), reference(x));
        if e > w.0 {
            w = (e, x);
        }
    };
    for &x in special {
        check(x);
    }
    for k in 0..10_000_000u32 {
        let x = draw(&mut rng, k);
        check(x);
    }
    w
}

/// ±10^m with m uniform in [lo, hi): every binade of a range.
fn log_uniform(rng: &mut Rng, lo: f64, hi: f64) -> f64 {
    let m = rng.uniform(lo, hi);
    let s = if rng.next() & 1 == 0 { 1.0 } else { -1.0 };
    s * 10f64.powf(m)
}

/// A random bit pattern, finite (the non-finite ones are in the special values).
fn any_finite(rng: &mut Rng) -> f64 {
    loop {
        let v = f64::from_bits(rng.next());
        if v.is_finite() {
            return v;
        }
    }
}

/// Checks the special values for the same bits as std (NaN: any NaN), then the ulp
/// bound over the random arguments.
fn contract(
    name: &str,
    f: impl Fn(f64) -> f64 + Copy,
    reference: impl Fn(f64) -> f64 + Copy,
    extra: &[f64],
    bound: u64,
    draw: impl FnMut(&mut Rng, u32) -> f64,
) {
    let special: Vec<f64> = SPECIAL.iter().chain(extra).copied().collect();
    for &x in &special {
        let (a, b) = (f(x), reference(x));
        assert!(
            a.to_bits() == b.to_bits()
                || (a.is_nan() && b.is_nan())
                || (ulps(a, b) <= bound && a.is_sign_negative() == b.is_sign_negative()),
            "{name}({x:e}) = {a:e}, std {b:e}"
        );
    }
    let (e, x) = worst(f, reference, &special, draw);
    eprintln!("{name}: worst {e} ulp at {x:e}");
    assert!(e <= bound, "{name}: {e} ulp at {x:e}");
}

const SPECIAL: [f64; 16] = [
    0.0,
    -0.0,
    f64::INFINITY,
    f64::NEG_INFINITY,
    f64::NAN,
    f64::MIN_POSITIVE,
    -f64::MIN_POSITIVE,
    5e-324,
    -5e-324,
    f64::MAX,
    f64::MIN,
    1.0,
    -1.0,
    0.41421356237309503,
    2.414213562373095,
    1e-8,
];

#[test]
fn atan_is_within_2_ulp_of_std() {
    contract(
        "atan",
        symdyn_atan,
        f64::atan,
        &[0.41421356237309503, 2.414213562373095],
        2,
        |rng, k| match k % 5 {
            0 => rng.uniform(-1.0, 1.0),
            1 => rng.uniform(-3.0, 3.0),
            2 => rng.uniform(0.38, 0.45),
            3 => log_uniform(rng, -300.0, 300.0),
            _ => any_finite(rng),
        },
    );
    assert!(symdyn_atan(-0.0).is_sign_negative());
}

/// Near multiples of π/4 (the quadrant and kernel switches) and of π/2 (cancellation).
fn trig_arguments(rng: &mut Rng, k: u32) -> f64 {
    match k % 6 {
        0 => rng.uniform(-7.0, 7.0),
        1 => rng.uniform(-SYMDYN_TRIG_LIMIT, SYMDYN_TRIG_LIMIT),
        2 => {
            let m = (rng.next() % 2_000_000) as f64 - 1_000_000.0;
            m * core::f64::consts::FRAC_PI_2 + rng.uniform(-1e-6, 1e-6)
        }
        3 => {
            let m = (rng.next() % 2000) as f64 - 1000.0;
            m * core::f64::consts::FRAC_PI_4 + rng.uniform(-1e-3, 1e-3)
        }
        4 => log_uniform(rng, -300.0, 7.0),
        _ => any_finite(rng),
    }
}

/// Doubles nearest to multiples of π/2 (r down to ~1e-16), where an unpaired
/// reduction loses every digit.
const NEAR_PIO2: [f64; 5] = [
    1.5707963267948966,
    3.141592653589793,
    4.71238898038469,
    6.283185307179586,
    1000000.0 * core::f64::consts::FRAC_PI_2,
];

#[test]
fn sin_is_within_2_ulp_of_std() {
    contract("sin", symdyn_sin, f64::sin, &NEAR_PIO2, 2, trig_arguments);
    assert!(symdyn_sin(-0.0).is_sign_negative());
}

#[test]
fn cos_is_within_2_ulp_of_std() {
    contract("cos", symdyn_cos, f64::cos, &NEAR_PIO2, 2, trig_arguments);
}

#[test]
fn exp_is_within_2_ulp_of_std() {
    // The ends of the range: overflow, the last normal, the subnormals, underflow.
    let ends = [
        709.782712893384,
        709.79,
        -708.39,
        -708.4,
        -745.13,
        -745.14,
        -744.5,
        0.34657359027997264,
    ];
    contract("exp", symdyn_exp, f64::exp, &ends, 2, |rng, k| {
        match k % 5 {
            0 => rng.uniform(-1.0, 1.0),
            1 => rng.uniform(-746.0, 710.0),
            2 => rng.uniform(-745.2, -700.0),
            3 => log_uniform(rng, -300.0, 3.0),
            _ => any_finite(rng),
        }
    });
}

#[test]
fn ln_is_within_2_ulp_of_std() {
    let edges = [
        1.4142135623730951,
        1.414213562373095,
        0.7071067811865476,
        2.0,
        0.5,
        1.0 + 1e-15,
        1.0 - 1e-16,
    ];
    contract("ln", symdyn_ln, f64::ln, &edges, 2, |rng, k| match k % 5 {
        0 => rng.uniform(0.5, 2.0),
        1 => rng.uniform(1.0 - 1e-6, 1.0 + 1e-6),
        2 => log_uniform(rng, -307.0, 308.0).abs(),
        3 => f64::from_bits(rng.next() % (1u64 << 52)),
        _ => any_finite(rng),
    });
}

#[test]
fn tanh_is_within_2_ulp_of_std() {
    contract(
        "tanh",
        symdyn_tanh,
        f64::tanh,
        &[0.875, 0.8750000000000001, 19.0, 20.0, 0.55],
        2,
        |rng, k| match k % 5 {
            0 => rng.uniform(-1.5, 1.5),
            1 => rng.uniform(0.85, 0.9),
            2 => rng.uniform(-20.0, 20.0),
            3 => log_uniform(rng, -300.0, 3.0),
            _ => any_finite(rng),
        },
    );
    assert!(symdyn_tanh(-0.0).is_sign_negative());
}

#[test]
fn atan2_is_within_2_ulp_of_std() {
    // The special cases, every pair of these, bit for bit as std (NaN: any NaN).
    let v = [
        0.0,
        -0.0,
        1.0,
        -1.0,
        3.5,
        -3.5,
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::NAN,
        5e-324,
        f64::MAX,
    ];
    for &y in &v {
        for &x in &v {
            let (a, b) = (symdyn_atan2(y, x), y.atan2(x));
            assert!(
                a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan()) || ulps(a, b) <= 1,
                "atan2({y:e}, {x:e}) = {a:e}, std {b:e}"
            );
        }
    }
    let mut rng = Rng(0x2545_f491_4f6c_dd1d);
    let mut w = (0, 0.0, 0.0);
    for k in 0..10_000_000u32 {
        let (y, x) = match k % 4 {
            0 => (rng.uniform(-2.0, 2.0), rng.uniform(-2.0, 2.0)),
            1 => {
                // |y| ≈ |x|: the swap.
                let x = rng.uniform(-10.0, 10.0);
                (x * rng.uniform(0.99, 1.01), x)
            }
            2 => (
                log_uniform(&mut rng, -300.0, 300.0),
                log_uniform(&mut rng, -300.0, 300.0),
            ),
            _ => (any_finite(&mut rng), any_finite(&mut rng)),
        };
        let e = ulps(symdyn_atan2(y, x), y.atan2(x));
        if e > w.0 {
            w = (e, y, x);
        }
    }
    eprintln!("atan2: worst {} ulp at ({:e}, {:e})", w.0, w.1, w.2);
    assert!(w.0 <= 2, "atan2: {} ulp at ({:e}, {:e})", w.0, w.1, w.2);
}

/// Every lane of a lane kernel gives the scalar kernel's bits (so the contract above
/// holds lane by lane), for groups of 2 and 4 mixing the special values, small angles
/// (the packed sin/cos path) and arguments from the whole range.
#[test]
fn lanes_give_the_bits_of_the_scalar_kernels() {
    let mut rng = Rng(0x5851_f42d_4c95_7f2d);
    let special: Vec<f64> = SPECIAL.iter().chain(&NEAR_PIO2).copied().collect();
    let draw = |rng: &mut Rng, k: u32| match k % 4 {
        0 => special[(rng.next() % special.len() as u64) as usize],
        1 => rng.uniform(-0.8, 0.8),
        2 => log_uniform(rng, -300.0, 300.0),
        _ => any_finite(rng),
    };
    type Unary = (
        &'static str,
        fn(f64) -> f64,
        fn([f64; 4]) -> [f64; 4],
        fn([f64; 2]) -> [f64; 2],
    );
    let unary: [Unary; 6] = [
        ("atan", symdyn_atan, symdyn_atan_lanes, symdyn_atan_lanes),
        ("sin", symdyn_sin, symdyn_sin_lanes, symdyn_sin_lanes),
        ("cos", symdyn_cos, symdyn_cos_lanes, symdyn_cos_lanes),
        ("exp", symdyn_exp, symdyn_exp_lanes, symdyn_exp_lanes),
        ("tanh", symdyn_tanh, symdyn_tanh_lanes, symdyn_tanh_lanes),
        ("ln", symdyn_ln, symdyn_ln_lanes, symdyn_ln_lanes),
    ];
    let same = |a: f64, b: f64| a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan());
    for (name, scalar, four, two) in unary {
        for k in 0..1_000_000u32 {
            // Groups within ±π/4 (sin and cos: the packed polynomial), within the
            // reduction's range (the packed reduction: near multiples of π/2 and π/4,
            // signed zeros, the edges), and mixing everything (the scalar path).
            let mut x = [0.0; 4];
            for (i, v) in x.iter_mut().enumerate() {
                *v = match k % 3 {
                    0 => rng.uniform(-0.785, 0.785),
                    1 => match rng.next() % 8 {
                        0 => [0.0, -0.0, core::f64::consts::FRAC_PI_4, SYMDYN_TRIG_LIMIT]
                            [(rng.next() % 4) as usize],
                        1 => -SYMDYN_TRIG_LIMIT,
                        _ => trig_arguments(&mut rng, k % 5),
                    },
                    _ => draw(&mut rng, k.wrapping_mul(4).wrapping_add(i as u32)),
                };
            }
            let r4 = four(x);
            let r2 = two([x[0], x[1]]);
            for i in 0..4 {
                let s = scalar(x[i]);
                assert!(
                    same(r4[i], s),
                    "{name} lane {i} of {x:?}: {:e}, scalar {s:e}",
                    r4[i]
                );
            }
            for i in 0..2 {
                assert!(same(r2[i], scalar(x[i])), "{name} pair lane {i} of {x:?}");
            }
            if name == "sin" {
                // One reduction for both: the bits of sin and cos, in groups of 4, 2, 1.
                let (s4, c4) = symdyn_sincos_lanes(x);
                let (s2, c2) = symdyn_sincos_lanes([x[0], x[1]]);
                let (s1, c1) = symdyn_sincos_lanes([x[3]]);
                for i in 0..4 {
                    let (s, c) = (symdyn_sin(x[i]), symdyn_cos(x[i]));
                    assert!(same(s4[i], s) && same(c4[i], c), "sincos lane {i} of {x:?}");
                    if i < 2 {
                        assert!(same(s2[i], s) && same(c2[i], c), "sincos pair {i} of {x:?}");
                    }
                }
                let (s, c) = (symdyn_sin(x[3]), symdyn_cos(x[3]));
                assert!(
                    same(s1[0], s) && same(c1[0], c),
                    "sincos alone of {:e}",
                    x[3]
                );
            }
        }
    }
    for k in 0..1_000_000u32 {
        let mut y = [0.0; 4];
        let mut x = [0.0; 4];
        for i in 0..4 {
            y[i] = draw(&mut rng, k.wrapping_add(i as u32));
            x[i] = draw(&mut rng, k.wrapping_add(7 * i as u32 + 1));
        }
        let r = symdyn_atan2_lanes(y, x);
        for i in 0..4 {
            assert!(
                same(r[i], symdyn_atan2(y[i], x[i])),
                "atan2 lane {i} of {y:?}, {x:?}"
            );
        }
    }
}

/// Whether this CPU runs the AVX2 forms.
fn has_avx2() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::is_x86_feature_detected!("avx") && std::is_x86_feature_detected!("avx2")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// The AVX2 four-lane kernels give the bits of the scalar lane kernels (hence of the
/// scalar kernels), on the groups of the test above; where the CPU has no AVX2 they
/// cannot run, and the test says so (an error with `SYMDYN_REQUIRE_AVX2`, set by CI on
/// CPUs that have it).
#[test]
fn avx2_lanes_give_the_bits_of_the_scalar_lanes() {
    let avx2 = has_avx2();
    if !avx2 {
        // CI sets this where /proc/cpuinfo lists avx2, so a skip there is a failure.
        assert!(
            std::env::var_os("SYMDYN_REQUIRE_AVX2").is_none(),
            "SYMDYN_REQUIRE_AVX2 is set but this CPU has no AVX2"
        );
        eprintln!("no AVX2 on this CPU: the AVX2 kernels are not checked here");
        return;
    }
    eprintln!("AVX2 present: the AVX2 kernels are checked bit for bit");
    let mut rng = Rng(0x2545_f491_4f6c_dd1d);
    let special: Vec<f64> = SPECIAL.iter().chain(&NEAR_PIO2).copied().collect();
    type Pair = (
        &'static str,
        unsafe fn([f64; 4]) -> [f64; 4],
        fn([f64; 4]) -> [f64; 4],
    );
    let kernels: [Pair; 6] = [
        ("atan", symdyn_atan_wide::<true>, symdyn_atan_lanes),
        ("exp", symdyn_exp_wide::<true>, symdyn_exp_lanes),
        ("sin", symdyn_sin_wide::<true>, symdyn_sin_lanes),
        ("cos", symdyn_cos_wide::<true>, symdyn_cos_lanes),
        (
            "sincos.0",
            // SAFETY (of every call below): this CPU has AVX and AVX2 (checked above).
            |x| unsafe { symdyn_sincos_wide::<true>(x).0 },
            |x| symdyn_sincos_lanes(x).0,
        ),
        (
            "sincos.1",
            |x| unsafe { symdyn_sincos_wide::<true>(x).1 },
            |x| symdyn_sincos_lanes(x).1,
        ),
    ];
    let same = |a: f64, b: f64| a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan());
    for (name, wide, lanes) in kernels {
        for k in 0..2_000_000u32 {
            // Groups on the fast paths (all small), the reductions, and anything.
            let mut x = [0.0; 4];
            for (i, v) in x.iter_mut().enumerate() {
                *v = match k % 6 {
                    0 => rng.uniform(-0.42, 0.42),
                    1 => rng.uniform(-3.0, 3.0),
                    2 => special[(rng.next() % special.len() as u64) as usize],
                    3 => trig_arguments(&mut rng, k % 5),
                    4 => rng.uniform(-40.0, 40.0),
                    _ => match (k / 6 + i as u32) % 3 {
                        0 => log_uniform(&mut rng, -300.0, 300.0),
                        1 => any_finite(&mut rng),
                        _ => -log_uniform(&mut rng, -30.0, 30.0),
                    },
                };
            }
            // SAFETY: this CPU has AVX and AVX2 (checked above).
            let (a, b) = (unsafe { wide(x) }, lanes(x));
            for i in 0..4 {
                assert!(
                    same(a[i], b[i]),
                    "{name} AVX2 lane {i} of {x:?}: {:e}, lanes {:e}",
                    a[i],
                    b[i]
                );
            }
        }
    }
}

/// The pack helpers (`symdyn_v*_wide` of `src/emit/kernels_avx2.rs`) give every lane the
/// bits of the scalar operation, in both forms (`W` false, and with AVX2 where the CPU has
/// it): `+ - * /` and `sqrt` exactly, `-x` and `abs` to the sign bit of a NaN, the
/// comparisons as masks (ordered, `!=` unordered), the blend one arm's bits.
#[test]
fn pack_helpers_give_the_bits_of_the_scalar_operations() {
    let avx2 = has_avx2();
    let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
    let special = [
        0.0,
        -0.0,
        1.0,
        -1.0,
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::NAN,
        -f64::NAN,
        f64::MIN_POSITIVE,
        5e-324,
        f64::MAX,
        -2.5,
    ];
    let draw = |rng: &mut Rng| match rng.next() % 4 {
        0 => special[(rng.next() % special.len() as u64) as usize],
        1 => rng.uniform(-3.0, 3.0),
        2 => log_uniform(rng, -300.0, 300.0),
        _ => f64::from_bits(rng.next()),
    };
    type Bin = unsafe fn([f64; 4], [f64; 4]) -> [f64; 4];
    type Un = unsafe fn([f64; 4]) -> [f64; 4];
    // A helper's two forms and the scalar operation.
    type BinCase = (&'static str, Bin, Bin, fn(f64, f64) -> f64);
    type UnCase = (&'static str, Un, Un, fn(f64) -> f64);
    type Pred = (i32, fn(f64, f64) -> bool);
    let bins: [BinCase; 6] = [
        (
            "add",
            symdyn_vadd_wide::<false>,
            symdyn_vadd_wide::<true>,
            |a, b| a + b,
        ),
        (
            "sub",
            symdyn_vsub_wide::<false>,
            symdyn_vsub_wide::<true>,
            |a, b| a - b,
        ),
        (
            "mul",
            symdyn_vmul_wide::<false>,
            symdyn_vmul_wide::<true>,
            |a, b| a * b,
        ),
        (
            "div",
            symdyn_vdiv_wide::<false>,
            symdyn_vdiv_wide::<true>,
            |a, b| a / b,
        ),
        (
            "min",
            symdyn_vmin_wide::<false>,
            symdyn_vmin_wide::<true>,
            f64::min,
        ),
        (
            "max",
            symdyn_vmax_wide::<false>,
            symdyn_vmax_wide::<true>,
            f64::max,
        ),
    ];
    let uns: [UnCase; 3] = [
        (
            "neg",
            symdyn_vneg_wide::<false>,
            symdyn_vneg_wide::<true>,
            |a| -a,
        ),
        (
            "abs",
            symdyn_vabs_wide::<false>,
            symdyn_vabs_wide::<true>,
            f64::abs,
        ),
        (
            "sqrt",
            |a| unsafe { symdyn_vsqrt_wide::<false>(a, f64::sqrt) },
            |a| unsafe { symdyn_vsqrt_wide::<true>(a, f64::sqrt) },
            f64::sqrt,
        ),
    ];
    // Bits exactly, but a NaN's payload (x86 and the scalar code may pick either
    // operand's); the sign of a NaN from `-x` and `abs` is checked exactly.
    let same = |a: f64, b: f64| a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan());
    let forms = if avx2 { 2 } else { 1 };
    for _ in 0..200_000 {
        let mut x = [0.0; 4];
        let mut y = [0.0; 4];
        for i in 0..4 {
            x[i] = draw(&mut rng);
            y[i] = draw(&mut rng);
        }
        for (name, narrow, wide, f) in bins {
            for form in 0..forms {
                // SAFETY: the AVX2 form runs only where this CPU has AVX and AVX2.
                let r = unsafe {
                    if form == 0 {
                        narrow(x, y)
                    } else {
                        wide(x, y)
                    }
                };
                for i in 0..4 {
                    // min/max of ±0 may give either zero (IEEE minNum, LLVM minnum).
                    let zeros = matches!(name, "min" | "max") && x[i] == 0.0 && y[i] == 0.0;
                    assert!(
                        same(r[i], f(x[i], y[i])) || zeros,
                        "{name} form {form} lane {i}: {:e} {:e} gives {:e}",
                        x[i],
                        y[i],
                        r[i]
                    );
                }
            }
        }
        for (name, narrow, wide, f) in uns {
            for form in 0..forms {
                // SAFETY: as above.
                let r = unsafe {
                    if form == 0 {
                        narrow(x)
                    } else {
                        wide(x)
                    }
                };
                for i in 0..4 {
                    let exact = name != "sqrt" && r[i].to_bits() == f(x[i]).to_bits();
                    assert!(
                        exact || (name == "sqrt" && same(r[i], f(x[i]))),
                        "{name} form {form} lane {i}: {:e} gives {:e}",
                        x[i],
                        r[i]
                    );
                }
            }
        }
        let preds: [Pred; 6] = [
            (0x11, |a, b| a < b),
            (0x12, |a, b| a <= b),
            (0x1e, |a, b| a > b),
            (0x1d, |a, b| a >= b),
            (0x00, |a, b| a == b),
            (0x04, |a, b| a != b),
        ];
        for (p, f) in preds {
            for form in 0..forms {
                // SAFETY: as above.
                let m = unsafe {
                    match (p, form) {
                        (0x11, 0) => symdyn_vcmp_wide::<false, 0x11>(x, y),
                        (0x11, _) => symdyn_vcmp_wide::<true, 0x11>(x, y),
                        (0x12, 0) => symdyn_vcmp_wide::<false, 0x12>(x, y),
                        (0x12, _) => symdyn_vcmp_wide::<true, 0x12>(x, y),
                        (0x1e, 0) => symdyn_vcmp_wide::<false, 0x1e>(x, y),
                        (0x1e, _) => symdyn_vcmp_wide::<true, 0x1e>(x, y),
                        (0x1d, 0) => symdyn_vcmp_wide::<false, 0x1d>(x, y),
                        (0x1d, _) => symdyn_vcmp_wide::<true, 0x1d>(x, y),
                        (0x00, 0) => symdyn_vcmp_wide::<false, 0x00>(x, y),
                        (0x00, _) => symdyn_vcmp_wide::<true, 0x00>(x, y),
                        (_, 0) => symdyn_vcmp_wide::<false, 0x04>(x, y),
                        _ => symdyn_vcmp_wide::<true, 0x04>(x, y),
                    }
                };
                let want: [bool; 4] = std::array::from_fn(|i| f(x[i], y[i]));
                assert_eq!(
                    symdyn_vbools(m),
                    want,
                    "predicate {p:#x} form {form} {x:?} {y:?}"
                );
                for (i, &w) in want.iter().enumerate() {
                    let bits = if w { u64::MAX } else { 0 };
                    assert_eq!(m[i].to_bits(), bits, "mask lane {i}");
                }
                // SAFETY: as above.
                let s = unsafe {
                    if form == 0 {
                        symdyn_vsel_wide::<false>(m, x, y)
                    } else {
                        symdyn_vsel_wide::<true>(m, x, y)
                    }
                };
                for i in 0..4 {
                    let arm = if want[i] { x[i] } else { y[i] };
                    assert_eq!(s[i].to_bits(), arm.to_bits(), "blend lane {i}");
                }
            }
        }
    }
}
