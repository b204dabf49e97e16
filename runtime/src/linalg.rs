//! Jacobians (analytic or finite differences) and LU factorisations with partial
//! pivoting on fixed-size arrays: no allocation, any `N`.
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

/// An LU factorisation `P A = L U` with partial pivoting.
#[derive(Clone, Debug)]
pub(crate) struct Lu<T, const N: usize> {
    a: [[T; N]; N],
    piv: [usize; N],
}

impl<T: Scalar, const N: usize> Lu<T, N> {
    /// Factorises `a`; `None` when it is singular (or not finite).
    pub(crate) fn new(mut a: [[T; N]; N]) -> Option<Self> {
        let mut piv = [0; N];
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
                return None;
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
        Some(Lu { a, piv })
    }

    /// Solves `A x = b` in place.
    pub(crate) fn solve(&self, b: &mut [T; N]) {
        for k in 0..N {
            b.swap(k, self.piv[k]);
        }
        for i in 0..N {
            let mut s = b[i];
            for j in 0..i {
                s = s - self.a[i][j] * b[j];
            }
            b[i] = s;
        }
        for i in (0..N).rev() {
            let mut s = b[i];
            for j in i + 1..N {
                s = s - self.a[i][j] * b[j];
            }
            b[i] = s / self.a[i][i];
        }
    }
}

/// LU of `shift I - J`; `None` when singular.
pub(crate) fn lu_real<const N: usize>(
    jac: &[[f64; N]; N],
    shift: f64,
    stats: &mut Stats,
) -> Option<Lu<f64, N>> {
    stats.lu_decomps += 1;
    let mut m = [[0.0; N]; N];
    for i in 0..N {
        for j in 0..N {
            m[i][j] = if i == j { shift } else { 0.0 } - jac[i][j];
        }
    }
    Lu::new(m)
}

/// LU of `(a + i b) I - J`; `None` when singular.
pub(crate) fn lu_complex<const N: usize>(
    jac: &[[f64; N]; N],
    a: f64,
    b: f64,
    stats: &mut Stats,
) -> Option<Lu<Complex<f64>, N>> {
    stats.lu_decomps += 1;
    let mut m = [[Complex::<f64>::zero(); N]; N];
    for i in 0..N {
        for j in 0..N {
            let d = if i == j {
                Complex::new(a, b)
            } else {
                Complex::zero()
            };
            m[i][j] = d - Complex::from_real(jac[i][j]);
        }
    }
    Lu::new(m)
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
        let lu = Lu::new(a).unwrap();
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
        assert!(Lu::new([[1.0, 2.0], [2.0, 4.0]]).is_none());
    }
}
