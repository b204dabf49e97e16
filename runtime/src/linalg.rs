//! Jacobians (analytic or finite differences) and LU factorisations with partial
//! pivoting on fixed-size arrays: no allocation per step, any `N`.
//!
//! nalgebra's `LU` needs typenum bounds (`Const<N>: DimMin<..>`) that cannot be stated
//! once for a generic `const N`, so the factorisation is written here over `[[T; N]; N]`,
//! for `f64` and for nalgebra's `Complex<f64>`.

#[cfg(not(feature = "std"))]
#[allow(unused_imports)]
use crate::float::Float as _;
use core::ops::{Add, Div, Mul, Sub};

use nalgebra::Complex;

use crate::{Stats, System};

/// An `N`×`N` workspace. With `std` it lives on the heap, allocated once when its
/// integrator is made: by value, a 400-state Radau5 (a real and a complex LU and a
/// Jacobian, 5 MB) overflows the stack. Without `std` (no allocator) it is held by value.
#[derive(Clone, Debug)]
pub(crate) struct Mat<T, const N: usize>(
    #[cfg(feature = "std")] std::boxed::Box<[[T; N]; N]>,
    #[cfg(not(feature = "std"))] [[T; N]; N],
);

impl<T: Copy, const N: usize> Mat<T, N> {
    /// Every entry `v`, built row by row (never a whole matrix on the stack).
    pub(crate) fn filled(v: T) -> Self {
        #[cfg(feature = "std")]
        {
            let rows: std::boxed::Box<[[T; N]]> = std::vec![[v; N]; N].into_boxed_slice();
            Mat(rows.try_into().unwrap_or_else(|_| unreachable!("N rows")))
        }
        #[cfg(not(feature = "std"))]
        {
            Mat([[v; N]; N])
        }
    }
}

impl<T, const N: usize> core::ops::Deref for Mat<T, N> {
    type Target = [[T; N]; N];
    fn deref(&self) -> &Self::Target {
        &self.0
    }
}

impl<T, const N: usize> core::ops::DerefMut for Mat<T, N> {
    fn deref_mut(&mut self) -> &mut Self::Target {
        &mut self.0
    }
}

/// Where the Jacobian of an implicit method comes from.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum JacobianSource {
    /// The system's own (generated) Jacobian; finite differences if it has none.
    #[default]
    Analytic,
    /// Forward finite differences of the right-hand side, always.
    FiniteDifference,
}

/// Writes `∂f/∂x` at `(t, x)` into `jac`, `f0 = f(t, x)` given.
pub(crate) fn jacobian<const N: usize, S: System<N>>(
    sys: &mut S,
    source: JacobianSource,
    t: f64,
    x: &[f64; N],
    f0: &[f64; N],
    jac: &mut [[f64; N]; N],
    stats: &mut Stats,
) {
    stats.jac_evals += 1;
    if source == JacobianSource::Analytic && sys.jacobian(t, x, jac) {
        return;
    }
    let mut xp = *x;
    let mut fp = [0.0; N];
    for j in 0..N {
        let delta = (f64::EPSILON * x[j].abs().max(1e-5)).sqrt();
        xp[j] = x[j] + delta;
        let d = xp[j] - x[j];
        sys.rhs(t, &xp, &mut fp);
        stats.rhs_evals += 1;
        for i in 0..N {
            jac[i][j] = (fp[i] - f0[i]) / d;
        }
        xp[j] = x[j];
    }
}

/// The scalars the factorisation works over.
pub(crate) trait Scalar:
    Copy + Add<Output = Self> + Sub<Output = Self> + Mul<Output = Self> + Div<Output = Self>
{
    fn zero() -> Self;
    fn from_real(v: f64) -> Self;
    /// Magnitude for pivoting.
    fn mag(self) -> f64;
}

impl Scalar for f64 {
    fn zero() -> Self {
        0.0
    }
    fn from_real(v: f64) -> Self {
        v
    }
    fn mag(self) -> f64 {
        self.abs()
    }
}

impl Scalar for Complex<f64> {
    fn zero() -> Self {
        Complex::new(0.0, 0.0)
    }
    fn from_real(v: f64) -> Self {
        Complex::new(v, 0.0)
    }
    fn mag(self) -> f64 {
        self.re.abs() + self.im.abs()
    }
}

/// An LU factorisation `P A = L U` with partial pivoting, in a workspace made once and
/// refactored in place; valid after a successful [`Lu::factor`] until invalidated.
#[derive(Clone, Debug)]
pub(crate) struct Lu<T, const N: usize> {
    a: Mat<T, N>,
    piv: [usize; N],
    valid: bool,
}

impl<T: Scalar, const N: usize> Lu<T, N> {
    /// An empty (invalid) factorisation.
    pub(crate) fn empty() -> Self {
        Lu {
            a: Mat::filled(T::zero()),
            piv: [0; N],
            valid: false,
        }
    }

    /// Forgets the factorisation.
    pub(crate) fn invalidate(&mut self) {
        self.valid = false;
    }

    /// The factorisation, if valid.
    pub(crate) fn get(&self) -> Option<&Self> {
        self.valid.then_some(self)
    }

    /// Factorises the matrix with entries `m(i, j)`; `false` (and invalid) when it is
    /// singular or not finite.
    pub(crate) fn factor(&mut self, m: impl Fn(usize, usize) -> T) -> bool {
        for (i, row) in self.a.iter_mut().enumerate() {
            for (j, v) in row.iter_mut().enumerate() {
                *v = m(i, j);
            }
        }
        self.valid = factor_in_place(&mut self.a, &mut self.piv);
        self.valid
    }

    /// Solves `A x = b` in place.
    pub(crate) fn solve(&self, b: &mut [T; N]) {
        solve_in(&self.a, &self.piv, b);
    }
}

/// An LU factorisation held by value, for small systems stepped without a workspace
/// (`discrete`).
#[derive(Clone, Debug)]
pub(crate) struct DenseLu<T, const N: usize> {
    a: [[T; N]; N],
    piv: [usize; N],
}

impl<T: Scalar, const N: usize> DenseLu<T, N> {
    /// Factorises `a`; `None` when it is singular (or not finite).
    pub(crate) fn new(mut a: [[T; N]; N]) -> Option<Self> {
        let mut piv = [0; N];
        factor_in_place(&mut a, &mut piv).then_some(DenseLu { a, piv })
    }

    /// Solves `A x = b` in place.
    pub(crate) fn solve(&self, b: &mut [T; N]) {
        solve_in(&self.a, &self.piv, b);
    }
}

/// `P A = L U` in place (L below the diagonal, U on and above); `false` when singular.
fn factor_in_place<T: Scalar, const N: usize>(a: &mut [[T; N]; N], piv: &mut [usize; N]) -> bool {
    for k in 0..N {
        let mut p = k;
        let mut best = a[k][k].mag();
        for (i, row) in a.iter().enumerate().skip(k + 1) {
            let m = row[k].mag();
            if m > best {
                best = m;
                p = i;
            }
        }
        if !(best > 0.0 && best.is_finite()) {
            return false;
        }
        piv[k] = p;
        a.swap(k, p);
        let pivot = a[k][k];
        for i in k + 1..N {
            let l = a[i][k] / pivot;
            a[i][k] = l;
            for j in k + 1..N {
                let u = a[k][j];
                a[i][j] = a[i][j] - l * u;
            }
        }
    }
    true
}

/// Solves `A x = b` in place with the factors of [`factor_in_place`].
fn solve_in<T: Scalar, const N: usize>(a: &[[T; N]; N], piv: &[usize; N], b: &mut [T; N]) {
    for k in 0..N {
        b.swap(k, piv[k]);
    }
    for i in 0..N {
        let mut s = b[i];
        for j in 0..i {
            s = s - a[i][j] * b[j];
        }
        b[i] = s;
    }
    for i in (0..N).rev() {
        let mut s = b[i];
        for j in i + 1..N {
            s = s - a[i][j] * b[j];
        }
        b[i] = s / a[i][i];
    }
}

/// Factorises `shift I - J` into `lu`; `false` when singular.
pub(crate) fn lu_real<const N: usize>(
    jac: &[[f64; N]; N],
    shift: f64,
    stats: &mut Stats,
    lu: &mut Lu<f64, N>,
) -> bool {
    stats.lu_decomps += 1;
    lu.factor(|i, j| if i == j { shift } else { 0.0 } - jac[i][j])
}

/// Factorises `(a + i b) I - J` into `lu`; `false` when singular.
pub(crate) fn lu_complex<const N: usize>(
    jac: &[[f64; N]; N],
    a: f64,
    b: f64,
    stats: &mut Stats,
    lu: &mut Lu<Complex<f64>, N>,
) -> bool {
    stats.lu_decomps += 1;
    lu.factor(|i, j| {
        let d = if i == j {
            Complex::new(a, b)
        } else {
            Complex::zero()
        };
        d - Complex::from_real(jac[i][j])
    })
}

/// Solves in place with a real LU.
pub(crate) fn solve<const N: usize>(lu: &Lu<f64, N>, b: &mut [f64; N]) {
    lu.solve(b);
}

/// Solves `(re + i im)` in place with a complex LU.
pub(crate) fn solve_complex<const N: usize>(
    lu: &Lu<Complex<f64>, N>,
    re: &mut [f64; N],
    im: &mut [f64; N],
) {
    let mut v = [Complex::<f64>::zero(); N];
    for i in 0..N {
        v[i] = Complex::new(re[i], im[i]);
    }
    lu.solve(&mut v);
    for i in 0..N {
        re[i] = v[i].re;
        im[i] = v[i].im;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lu_solves_against_nalgebra() {
        let a = [[2.0, 1.0, -1.0], [-3.0, -1.0, 2.0], [-2.0, 1.0, 2.0]];
        let mut lu = Lu::empty();
        assert!(lu.factor(|i, j| a[i][j]));
        let lu = lu.get().unwrap();
        let mut b = [8.0, -11.0, -3.0];
        lu.solve(&mut b);
        let m = nalgebra::Matrix3::from_fn(|i, j| a[i][j]);
        let x = m
            .lu()
            .solve(&nalgebra::Vector3::new(8.0, -11.0, -3.0))
            .unwrap();
        for i in 0..3 {
            assert!((b[i] - x[i]).abs() < 1e-12);
        }
        let mut singular = Lu::<f64, 2>::empty();
        assert!(!singular.factor(|i, j| [[1.0, 2.0], [2.0, 4.0]][i][j]));
        assert!(singular.get().is_none());
    }
}
