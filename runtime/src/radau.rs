//! Radau IIA of order 5 (three stages), adaptive, after Hairer & Wanner's RADAU5:
//! simplified Newton on the transformed system (one real and one complex linear
//! system per iteration), the filtered error estimate, predictive (Gustafsson) step-size
//! control, and reuse of the Jacobian and of the factorisations between steps.

#[cfg(not(feature = "std"))]
#[allow(unused_imports)]
use crate::float::Float as _;
use nalgebra::Complex;

use crate::linalg::{jacobian, lu_complex, lu_real, solve, solve_complex, JacobianSource, Mat};
use crate::{check_finite, Integrator, SimError, Stats, System, Tolerances};

const SQ6: f64 = 2.449_489_742_783_178;
const C1: f64 = (4.0 - SQ6) / 10.0;
const C2: f64 = (4.0 + SQ6) / 10.0;
const C1M1: f64 = C1 - 1.0;
const C2M1: f64 = C2 - 1.0;
const C1MC2: f64 = C1 - C2;
const DD1: f64 = -(13.0 + 7.0 * SQ6) / 3.0;
const DD2: f64 = (-13.0 + 7.0 * SQ6) / 3.0;
const DD3: f64 = -1.0 / 3.0;
// Eigenvalues of A^{-1}: u1 (real), alpha ± i beta.
const U1: f64 = 3.637_834_252_744_496;
const ALPH: f64 = 2.681_082_873_627_752_3;
const BETA: f64 = 3.050_430_199_247_410_5;
// T^{-1} A^{-1} T = diag(u1, [[alpha, -beta], [beta, alpha]]) (checked in a test).
const T: [[f64; 3]; 3] = [
    [
        9.123_239_487_089_294e-2,
        -0.141_255_295_020_954_2,
        -3.002_919_410_514_742_4e-2,
    ],
    [
        0.241_717_932_707_107,
        0.204_129_352_293_799_93,
        0.382_942_112_757_261_9,
    ],
    [0.966_048_182_615_093, 1.0, 0.0],
];
const TI: [[f64; 3]; 3] = [
    [
        4.325_579_890_063_155,
        0.339_199_251_815_809_87,
        0.541_770_539_935_874_9,
    ],
    [
        -4.178_718_591_551_905,
        -0.327_682_820_761_062_4,
        0.476_623_554_500_550_45,
    ],
    [
        -0.502_872_634_945_786_9,
        2.571_926_949_855_605,
        -0.596_039_204_828_224_9,
    ],
];

type RealLu<const N: usize> = crate::linalg::Lu<f64, N>;
type ComplexLu<const N: usize> = crate::linalg::Lu<Complex<f64>, N>;

/// Radau IIA order 5, adaptive, for stiff problems.
#[derive(Clone, Debug)]
pub struct Radau5<const N: usize> {
    rtol: [f64; N],
    atol: [f64; N],
    source: JacobianSource,
    h: f64,
    /// Largest step allowed.
    pub h_max: f64,
    jac: Mat<f64, N>,
    jac_fresh: bool,
    jac_valid: bool,
    e1: RealLu<N>,
    e2: ComplexLu<N>,
    lu_h: f64,
    f0: [f64; N],
    have_f0: bool,
    z: [[f64; N]; 3],
    cont: [[f64; N]; 3],
    have_cont: bool,
    h_old: f64,
    theta: f64,
    faccon: f64,
    first: bool,
    reject: bool,
    h_acc: f64,
    err_acc: f64,
    naccpt: u64,
    fixed: bool,
    /// The user's tolerances rejected ([`Tolerances::validate`]), kept because only
    /// their transformed values are stored.
    bad_tol: Option<SimError>,
    stats: Stats,
}

impl<const N: usize> Radau5<N> {
    /// Radau5 with the user's tolerances (transformed internally as RADAU5 does:
    /// `rtol' = 0.1 rtol^(2/3)`, `atol' = rtol' atol / rtol`).
    pub fn new(tol: Tolerances<N>, source: JacobianSource) -> Self {
        let mut rtol = [0.0; N];
        let mut atol = [0.0; N];
        for i in 0..N {
            let r = tol.rtol[i].max(1e-14);
            let q = tol.atol[i] / r;
            rtol[i] = 0.1 * r.powf(2.0 / 3.0);
            atol[i] = rtol[i] * q;
        }
        Radau5 {
            rtol,
            atol,
            source,
            h: 0.0,
            h_max: f64::INFINITY,
            jac: Mat::filled(0.0),
            jac_fresh: false,
            jac_valid: false,
            e1: RealLu::empty(),
            e2: ComplexLu::empty(),
            lu_h: f64::NAN,
            f0: [0.0; N],
            have_f0: false,
            z: [[0.0; N]; 3],
            cont: [[0.0; N]; 3],
            have_cont: false,
            h_old: 0.0,
            theta: 1.0,
            faccon: 1.0,
            first: true,
            reject: false,
            h_acc: 0.0,
            err_acc: 0.0,
            naccpt: 0,
            fixed: false,
            bad_tol: tol.validate().err(),
            stats: Stats::default(),
        }
    }

    /// Radau5 with a fixed step `h` (Newton to the default tolerance, no error control).
    pub fn fixed(h: f64, source: JacobianSource) -> Self {
        let mut r = Self::new(Tolerances::uniform(1e-10, 1e-10), source);
        r.h = h;
        r.fixed = true;
        r
    }

    fn scal(&self, x: &[f64; N]) -> [f64; N] {
        let mut s = [0.0; N];
        for i in 0..N {
            s[i] = self.atol[i] + self.rtol[i] * x[i].abs();
        }
        s
    }

    fn fnewt(&self) -> f64 {
        let r = self
            .rtol
            .iter()
            .copied()
            .fold(f64::INFINITY, f64::min)
            .max(1e-300);
        (10.0 * f64::EPSILON / r).max(0.03f64.min(r.sqrt()))
    }
}

fn norm3<const N: usize>(d: &[[f64; N]; 3], scal: &[f64; N]) -> f64 {
    let mut s = 0.0;
    for v in d {
        for i in 0..N {
            s += (v[i] / scal[i]).powi(2);
        }
    }
    (s / (3 * N).max(1) as f64).sqrt()
}

impl<const N: usize> Integrator<N> for Radau5<N> {
    fn name(&self) -> &'static str {
        "radau5"
    }

    fn step<S: System<N>>(
        &mut self,
        sys: &mut S,
        t: &mut f64,
        x: &mut [f64; N],
        t_stop: f64,
    ) -> Result<(), SimError> {
        // No time to cover (a repeated stop time, or one behind): a step of length
        // zero would divide by it.
        if t_stop.is_nan() || t_stop <= *t {
            return Ok(());
        }
        if let Some(e) = &self.bad_tol {
            return Err(e.clone());
        }
        const NIT: u32 = 7;
        const SAFE: f64 = 0.9;
        const FACL: f64 = 5.0;
        const FACR: f64 = 0.125;
        const THET: f64 = 0.001;
        if !self.have_f0 {
            sys.rhs(*t, x, &mut self.f0);
            self.stats.rhs_evals += 1;
            self.have_f0 = true;
        }
        if self.h <= 0.0 {
            self.h = 1e-6;
        }
        let fnewt = self.fnewt();
        loop {
            let remaining = t_stop - *t;
            let land = self.h.min(self.h_max) * (1.0 + 1e-6) >= remaining;
            let h = if land {
                remaining
            } else {
                self.h.min(self.h_max)
            };
            if h < 1e-14 * t.abs().max(1.0) && !land {
                return Err(SimError::StepTooSmall { t: *t, h });
            }
            // Jacobian (reused while its Newton convergence stays good).
            if !self.jac_valid {
                jacobian(
                    sys,
                    self.source,
                    *t,
                    x,
                    &self.f0,
                    &mut self.jac,
                    &mut self.stats,
                );
                self.jac_valid = true;
                self.jac_fresh = true;
                self.e1.invalidate();
            }
            if self.e1.get().is_none() || self.lu_h != h {
                let fac1 = U1 / h;
                if lu_real(&self.jac, fac1, &mut self.stats, &mut self.e1) {
                    lu_complex(&self.jac, ALPH / h, BETA / h, &mut self.stats, &mut self.e2);
                } else {
                    self.e2.invalidate();
                }
                self.lu_h = h;
                self.stats.lu_decomps -= 1; // the pair counts as one decomposition step
            }
            let (Some(e1), Some(e2)) = (self.e1.get(), self.e2.get()) else {
                self.stats.rejected += 1;
                self.e1.invalidate();
                if self.fixed {
                    // A fixed step is the caller's: a stale Jacobian is refreshed once, a
                    // fresh one that is singular at this step is an error (never a step
                    // halved for the rest of the run).
                    if self.jac_fresh {
                        return Err(SimError::NewtonFailed { t: *t, h });
                    }
                    self.jac_valid = false;
                    continue;
                }
                self.h = h * 0.5;
                continue;
            };
            let scal = self.scal(x);
            // Starting values: extrapolated collocation polynomial, or zero.
            let mut z = [[0.0; N]; 3];
            if self.have_cont && !self.first {
                let c3q = h / self.h_old;
                let c1q = C1 * c3q;
                let c2q = C2 * c3q;
                for i in 0..N {
                    let (ak1, ak2, ak3) = (self.cont[0][i], self.cont[1][i], self.cont[2][i]);
                    z[0][i] = c1q * (ak1 + (c1q - C2M1) * (ak2 + (c1q - C1M1) * ak3));
                    z[1][i] = c2q * (ak1 + (c2q - C2M1) * (ak2 + (c2q - C1M1) * ak3));
                    z[2][i] = c3q * (ak1 + (c3q - C2M1) * (ak2 + (c3q - C1M1) * ak3));
                }
            }
            let mut w = [[0.0; N]; 3];
            for i in 0..N {
                for r in 0..3 {
                    w[r][i] = TI[r][0] * z[0][i] + TI[r][1] * z[1][i] + TI[r][2] * z[2][i];
                }
            }
            // Simplified Newton.
            self.faccon = self.faccon.max(f64::EPSILON).powf(0.8);
            self.theta = self.theta.abs();
            let fac1 = U1 / h;
            let alphn = ALPH / h;
            let betan = BETA / h;
            let mut newt = 0;
            let mut dynold = 0.0f64;
            let mut thqold = 0.0f64;
            let mut converged = false;
            let mut diverged = false;
            let mut shrink = 0.5;
            while newt < NIT {
                let mut f = [[0.0; N]; 3];
                let mut yt = [0.0; N];
                for (s, c) in [C1, C2, 1.0].iter().enumerate() {
                    for i in 0..N {
                        yt[i] = x[i] + z[s][i];
                    }
                    sys.rhs(*t + c * h, &yt, &mut f[s]);
                }
                self.stats.rhs_evals += 3;
                self.stats.newton_iters += 1;
                if f.iter().flatten().any(|v| !v.is_finite()) {
                    diverged = true;
                    break;
                }
                let mut d = [[0.0; N]; 3];
                for i in 0..N {
                    let a = [f[0][i], f[1][i], f[2][i]];
                    let r0 = TI[0][0] * a[0] + TI[0][1] * a[1] + TI[0][2] * a[2];
                    let r1 = TI[1][0] * a[0] + TI[1][1] * a[1] + TI[1][2] * a[2];
                    let r2 = TI[2][0] * a[0] + TI[2][1] * a[1] + TI[2][2] * a[2];
                    d[0][i] = r0 - fac1 * w[0][i];
                    d[1][i] = r1 - alphn * w[1][i] + betan * w[2][i];
                    d[2][i] = r2 - betan * w[1][i] - alphn * w[2][i];
                }
                solve(e1, &mut d[0]);
                let [_, d1, d2] = &mut d;
                solve_complex(e2, d1, d2);
                newt += 1;
                let dyno = norm3(&d, &scal);
                if !dyno.is_finite() {
                    diverged = true;
                    break;
                }
                if newt > 1 && newt < NIT {
                    let thq = dyno / dynold;
                    self.theta = if newt == 2 {
                        thq
                    } else {
                        (thq * thqold).sqrt()
                    };
                    thqold = thq;
                    if self.theta < 0.99 {
                        self.faccon = self.theta / (1.0 - self.theta);
                        let dyth =
                            self.faccon * dyno * self.theta.powi((NIT - 1 - newt) as i32) / fnewt;
                        if dyth >= 1.0 {
                            let qnewt = dyth.clamp(1e-4, 20.0);
                            shrink = 0.8 * qnewt.powf(-1.0 / (4.0 + f64::from(NIT - 1 - newt)));
                            diverged = true;
                            break;
                        }
                    } else {
                        diverged = true;
                        break;
                    }
                }
                dynold = dyno.max(f64::EPSILON);
                for r in 0..3 {
                    for i in 0..N {
                        w[r][i] += d[r][i];
                    }
                }
                for i in 0..N {
                    z[0][i] = T[0][0] * w[0][i] + T[0][1] * w[1][i] + T[0][2] * w[2][i];
                    z[1][i] = T[1][0] * w[0][i] + T[1][1] * w[1][i] + T[1][2] * w[2][i];
                    z[2][i] = T[2][0] * w[0][i] + w[1][i];
                }
                if self.faccon * dyno <= fnewt {
                    converged = true;
                    break;
                }
            }
            if !converged && self.fixed && self.jac_fresh {
                return Err(SimError::NewtonFailed { t: *t, h });
            }
            if !converged && self.fixed {
                self.jac_valid = false;
                self.e1.invalidate();
                continue;
            }
            if !converged {
                // Unexpected step rejection: smaller step, and a fresh Jacobian if stale.
                self.stats.rejected += 1;
                let _ = diverged;
                self.h = h * shrink;
                self.reject = true;
                self.e1.invalidate();
                if !self.jac_fresh {
                    self.jac_valid = false;
                }
                if self.h < 1e-14 * t.abs().max(1.0) {
                    return Err(SimError::NewtonFailed { t: *t, h });
                }
                continue;
            }
            // Error estimate, filtered by the real factorisation.
            let hee = [DD1 / h, DD2 / h, DD3 / h];
            let mut f2 = [0.0; N];
            let mut cont = [0.0; N];
            for i in 0..N {
                f2[i] = hee[0] * z[0][i] + hee[1] * z[1][i] + hee[2] * z[2][i];
                cont[i] = f2[i] + self.f0[i];
            }
            solve(e1, &mut cont);
            let mut err = if self.fixed {
                0.0
            } else {
                rms_n(&cont, &scal).max(1e-10)
            };
            if !self.fixed && err >= 1.0 && (self.first || self.reject) {
                let mut yt = [0.0; N];
                for i in 0..N {
                    yt[i] = x[i] + cont[i];
                }
                let mut f1 = [0.0; N];
                sys.rhs(*t, &yt, &mut f1);
                self.stats.rhs_evals += 1;
                for i in 0..N {
                    cont[i] = f1[i] + f2[i];
                }
                solve(e1, &mut cont);
                err = rms_n(&cont, &scal).max(1e-10);
            }
            let fac = SAFE.min((1.0 + 2.0 * f64::from(NIT)) * SAFE / f64::from(newt + 2 * NIT));
            let mut quot = FACR.max(FACL.min(err.powf(0.25) / fac));
            let mut hnew = h / quot;
            if err < 1.0 {
                // Accepted.
                self.first = false;
                self.naccpt += 1;
                if self.naccpt > 1 {
                    let facgus = (self.h_acc / h) * (err * err / self.err_acc).powf(0.25) / SAFE;
                    let facgus = FACR.max(FACL.min(facgus));
                    quot = quot.max(facgus);
                    hnew = h / quot;
                }
                self.h_acc = h;
                self.err_acc = err.max(1e-2);
                let mut y1 = [0.0; N];
                for i in 0..N {
                    y1[i] = x[i] + z[2][i];
                    let ak1 = (z[1][i] - z[2][i]) / C2M1;
                    let ak = (z[0][i] - z[1][i]) / C1MC2;
                    let acont3 = (ak - z[0][i] / C1) / C2;
                    self.cont[0][i] = ak1;
                    self.cont[1][i] = (ak - ak1) / C1M1;
                    self.cont[2][i] = self.cont[1][i] - acont3;
                }
                self.have_cont = true;
                self.z = z;
                let t1 = if land { t_stop } else { *t + h };
                check_finite(sys, t1, &y1)?;
                *x = y1;
                *t = t1;
                self.h_old = h;
                sys.rhs(*t, x, &mut self.f0);
                self.stats.rhs_evals += 1;
                self.stats.steps += 1;
                hnew = hnew.min(self.h_max);
                if self.reject {
                    hnew = hnew.min(h);
                }
                self.reject = false;
                let qt = hnew / h;
                if self.fixed {
                    self.jac_valid = self.theta <= THET;
                    // The next step's Jacobian is a reused one: a Newton failure then
                    // refreshes it before giving up.
                    self.jac_fresh = false;
                    return Ok(());
                }
                if self.theta <= THET && (1.0..=1.2).contains(&qt) {
                    // Keep h, the Jacobian and the factorisations.
                    self.h = h;
                    self.jac_fresh = false;
                } else {
                    self.h = hnew;
                    // A new Jacobian unless Newton converged very fast.
                    self.jac_valid = self.theta <= THET;
                    self.jac_fresh = false;
                }
                if land && hnew > h {
                    // The step was shortened to land on t_stop: do not shrink the proposal.
                    self.h = hnew.max(self.h);
                }
                return Ok(());
            }
            // Rejected.
            self.stats.rejected += 1;
            self.reject = true;
            if self.first {
                self.h = h * 0.1;
            } else {
                self.h = hnew;
            }
            if !self.jac_fresh {
                self.jac_valid = false;
            }
            self.e1.invalidate();
        }
    }

    fn reset(&mut self) {
        self.have_f0 = false;
        self.have_cont = false;
        self.first = true;
        self.naccpt = 0;
        self.jac_valid = false;
    }

    fn input_changed(&mut self) {
        self.have_f0 = false;
        self.have_cont = false;
    }

    fn stats(&self) -> Stats {
        self.stats
    }
}

fn rms_n<const N: usize>(e: &[f64; N], s: &[f64; N]) -> f64 {
    crate::rms(e, s)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn transformation_diagonalises_a_inverse() {
        // A of Radau IIA(5).
        let s6 = SQ6;
        let a = [
            [
                (88.0 - 7.0 * s6) / 360.0,
                (296.0 - 169.0 * s6) / 1800.0,
                (-2.0 + 3.0 * s6) / 225.0,
            ],
            [
                (296.0 + 169.0 * s6) / 1800.0,
                (88.0 + 7.0 * s6) / 360.0,
                (-2.0 - 3.0 * s6) / 225.0,
            ],
            [(16.0 - s6) / 36.0, (16.0 + s6) / 36.0, 1.0 / 9.0],
        ];
        let am = nalgebra::Matrix3::from_fn(|i, j| a[i][j]);
        let ai = am.try_inverse().unwrap();
        let t = nalgebra::Matrix3::from_fn(|i, j| T[i][j]);
        let ti = nalgebra::Matrix3::from_fn(|i, j| TI[i][j]);
        assert!((ti * t - nalgebra::Matrix3::identity()).abs().max() < 1e-14);
        let d = ti * ai * t;
        let want = nalgebra::Matrix3::new(U1, 0.0, 0.0, 0.0, ALPH, -BETA, 0.0, BETA, ALPH);
        assert!((d - want).abs().max() < 1e-12, "{d}");
    }
}
