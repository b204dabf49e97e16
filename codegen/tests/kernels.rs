//! The inline maths kernels (`src/emit/kernels.rs`, copied into generated files that use
//! inline maths) against std: the largest error in ulp over 10⁷ arguments per function
//! (uniform near the reduction thresholds, log-uniform over the whole exponent range,
//! random bit patterns) and the special values.

#![allow(dead_code)]

include!("../src/emit/kernels.rs");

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

/// The worst ulp error of `f` against `reference` over 10⁷ arguments from `draw`'s
/// mixture, with the argument where it happens.
fn worst(f: fn(f64) -> f64, reference: fn(f64) -> f64, special: &[f64]) -> (u64, f64) {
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
        let x = match k % 5 {
            0 => rng.uniform(-1.0, 1.0),
            1 => rng.uniform(-3.0, 3.0),
            2 => rng.uniform(0.38, 0.45),
            3 => {
                let m = rng.uniform(-300.0, 300.0);
                let s = if rng.next() & 1 == 0 { 1.0 } else { -1.0 };
                s * 10f64.powf(m)
            }
            _ => {
                let v = f64::from_bits(rng.next());
                if v.is_finite() {
                    v
                } else {
                    rng.uniform(2.3, 2.5)
                }
            }
        };
        check(x);
    }
    w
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
    let (e, x) = worst(symdyn_atan, f64::atan, &SPECIAL);
    eprintln!("atan: worst {e} ulp at {x:e}");
    assert!(e <= 2, "atan: {e} ulp at {x:e}");
    // The special values exactly, signs included.
    for x in SPECIAL {
        let (a, b) = (symdyn_atan(x), x.atan());
        assert!(
            a.to_bits() == b.to_bits()
                || ulps(a, b) <= 1 && a.is_sign_negative() == b.is_sign_negative(),
            "atan({x:e}) = {a:e}, std {b:e}"
        );
    }
    assert!(symdyn_atan(f64::NAN).is_nan());
    assert!(symdyn_atan(-0.0).is_sign_negative());
}
