//! Jacobians (analytic or finite differences) and LU factorisations with partial
//! pivoting on fixed-size arrays: no allocation per step, any `N`.
//!
//! The factorisation works within the matrix's band (found from its non-zeros when it
//! is filled): a chain of coupled bodies has a Jacobian of small bandwidth, and partial
//! pivoting keeps L within the lower band and U within the sum of both, so a 400-state
//! chain factors in O(N·kl·(kl+ku)) instead of O(N³). A dense matrix is one band.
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
    band: Band,
    valid: bool,
}

/// Lower and upper bandwidth: `a[i][j] = 0` for `i > j + lo` and for `j > i + up`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub(crate) struct Band {
    lo: usize,
    up: usize,
}

impl Band {
    /// The band of the non-zeros of `a`.
    fn of<T: Scalar, const N: usize>(a: &[[T; N]; N]) -> Band {
        let mut b = Band::default();
        for (i, row) in a.iter().enumerate() {
            // The outermost non-zeros of the row are all that can widen the band.
            if let Some(j) = row.iter().position(|v| v.mag() != 0.0) {
                b.lo = b.lo.max(i.saturating_sub(j));
            }
            if let Some(j) = row.iter().rposition(|v| v.mag() != 0.0) {
                b.up = b.up.max(j.saturating_sub(i));
            }
        }
        b
    }
}

impl<T: Scalar, const N: usize> Lu<T, N> {
    /// An empty (invalid) factorisation.
    pub(crate) fn empty() -> Self {
        Lu {
            a: Mat::filled(T::zero()),
            piv: [0; N],
            band: Band::default(),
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
        self.band = Band::of(&self.a);
        self.valid = factor_in_place(&mut self.a, &mut self.piv, self.band);
        self.valid
    }

    /// Solves `A x = b` in place.
    pub(crate) fn solve(&self, b: &mut [T; N]) {
        solve_in(&self.a, &self.piv, self.band, b);
    }
}

/// An LU factorisation held inline (by value, no heap), for small systems stepped without a
/// workspace; like [`Lu`] it works within the matrix's band
/// (`discrete`).
#[derive(Clone, Debug)]
pub(crate) struct InlineLu<T, const N: usize> {
    a: [[T; N]; N],
    piv: [usize; N],
    band: Band,
}

impl<T: Scalar, const N: usize> InlineLu<T, N> {
    /// Factorises `a`; `None` when it is singular (or not finite).
    pub(crate) fn new(mut a: [[T; N]; N]) -> Option<Self> {
        let mut piv = [0; N];
        let band = Band::of(&a);
        factor_in_place(&mut a, &mut piv, band).then_some(InlineLu { a, piv, band })
    }

    /// Solves `A x = b` in place.
    pub(crate) fn solve(&self, b: &mut [T; N]) {
        solve_in(&self.a, &self.piv, self.band, b);
    }
}

/// LU with partial pivoting in place for a matrix within `band` (U on and above the
/// diagonal; below it, step k's multipliers in column k, not permuted by later swaps,
/// as LAPACK's banded `gbtrf` keeps them: with later swaps applied, L would not stay in
/// the band); `false` when singular. Entries outside the band are zero and stay zero,
/// so they are neither searched nor updated: a row swap brings in a row at most `lo`
/// below, whose non-zeros reach at most `lo + up` right of the diagonal.
fn factor_in_place<T: Scalar, const N: usize>(
    a: &mut [[T; N]; N],
    piv: &mut [usize; N],
    band: Band,
) -> bool {
    let width = band.lo + band.up;
    for k in 0..N {
        let rows = (k + band.lo + 1).min(N);
        let cols = (k + width + 1).min(N);
        let mut p = k;
        let mut best = a[k][k].mag();
        for (i, row) in a.iter().enumerate().take(rows).skip(k + 1) {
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
        if p != k {
            let (top, bottom) = a.split_at_mut(p);
            top[k][k..cols].swap_with_slice(&mut bottom[0][k..cols]);
        }
        let pivot = a[k][k];
        for i in k + 1..rows {
            let l = a[i][k] / pivot;
            a[i][k] = l;
            for j in k + 1..cols {
                let u = a[k][j];
                a[i][j] = a[i][j] - l * u;
            }
        }
    }
    true
}

/// Solves `A x = b` in place with the factors of [`factor_in_place`].
fn solve_in<T: Scalar, const N: usize>(
    a: &[[T; N]; N],
    piv: &[usize; N],
    band: Band,
    b: &mut [T; N],
) {
    let width = band.lo + band.up;
    // Each step's swap, then its multipliers (rows k+1..=k+lo of column k).
    for k in 0..N {
        b.swap(k, piv[k]);
        let bk = b[k];
        for (i, row) in a
            .iter()
            .enumerate()
            .take((k + band.lo + 1).min(N))
            .skip(k + 1)
        {
            b[i] = b[i] - row[k] * bk;
        }
    }
    for i in (0..N).rev() {
        let mut s = b[i];
        for j in i + 1..(i + width + 1).min(N) {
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

    /// Banded matrices whose small diagonal forces a row swap at most steps (so L's
    /// multipliers would leave the band if they were permuted), against nalgebra's
    /// dense LU; the band is found, and the real and complex solves agree.
    #[test]
    fn banded_lu_with_pivoting_solves_against_nalgebra() {
        const N: usize = 24;
        let mut seed = 0x2545_f491_4f6c_dd1d_u64;
        let mut rand = move || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        for (lo, up) in [
            (0, 0),
            (1, 0),
            (0, 2),
            (1, 1),
            (2, 3),
            (3, 1),
            (5, 5),
            (N - 1, N - 1),
        ] {
            let mut a = [[0.0; N]; N];
            for (i, row) in a.iter_mut().enumerate() {
                for (j, v) in row.iter_mut().enumerate() {
                    if i <= j + lo && j <= i + up {
                        *v = if i == j { 1e-3 * rand() } else { rand() + 1.0 };
                    }
                }
            }
            let mut lu = Lu::empty();
            assert!(lu.factor(|i, j| a[i][j]), "{lo} {up}");
            assert_eq!(lu.band, Band { lo, up });
            let b: [f64; N] = core::array::from_fn(|_| rand());
            let mut x = b;
            lu.get().unwrap().solve(&mut x);
            let m = nalgebra::SMatrix::<f64, N, N>::from_fn(|i, j| a[i][j]);
            let want = m.lu().solve(&nalgebra::SVector::<f64, N>::from(b)).unwrap();
            for i in 0..N {
                assert!(
                    (x[i] - want[i]).abs() < 1e-9 * want.amax(),
                    "{lo} {up} x[{i}]"
                );
            }
            // The same matrix as complex (shifted by i): solves (A + iI) z = b.
            let mut c = Lu::<Complex<f64>, N>::empty();
            assert!(c.factor(|i, j| Complex::new(a[i][j], if i == j { 1.0 } else { 0.0 })));
            let mut z: [Complex<f64>; N] = core::array::from_fn(|i| Complex::from_real(b[i]));
            c.solve(&mut z);
            let mc = nalgebra::SMatrix::<Complex<f64>, N, N>::from_fn(|i, j| {
                Complex::new(a[i][j], if i == j { 1.0 } else { 0.0 })
            });
            let bz = nalgebra::SVector::<Complex<f64>, N>::from_fn(|i, _| Complex::from_real(b[i]));
            let want = mc.lu().solve(&bz).unwrap();
            for i in 0..N {
                assert!(
                    (z[i] - want[i]).norm() < 1e-9 * want.camax().max(1.0),
                    "{lo} {up} z[{i}]"
                );
            }
            let d = InlineLu::new(a).unwrap();
            let mut y = b;
            d.solve(&mut y);
            assert_eq!(x, y);
        }
    }
}
