//! The `f64` maths that `core` lacks, from `libm` when built without `std`. With `std` the
//! inherent methods win over these (so results are std's, bit for bit); without it the
//! same method calls resolve here.

/// `sqrt`, `powf`, `powi`, `exp`, `ln` on `f64` for `no_std`.
#[allow(dead_code)]
pub(crate) trait Float {
    fn sqrt(self) -> Self;
    fn powf(self, y: Self) -> Self;
    fn powi(self, n: i32) -> Self;
    fn exp(self) -> Self;
    fn ln(self) -> Self;
}

impl Float for f64 {
    fn sqrt(self) -> f64 {
        libm::sqrt(self)
    }
    fn powf(self, y: f64) -> f64 {
        libm::pow(self, y)
    }
    fn powi(self, n: i32) -> f64 {
        libm::pow(self, f64::from(n))
    }
    fn exp(self) -> f64 {
        libm::exp(self)
    }
    fn ln(self) -> f64 {
        libm::log(self)
    }
}
