//! ISO 8608 road profiles: the class's displacement PSD `Gd(n) = Gd(n₀)(n/n₀)^-2`
//! (n₀ = 0.1 cycles/m), synthesized as a sum of cosines with seeded random phases on a
//! fine grid, one independent track per side, and the surface the wheels meet (a road's
//! heights under the four wheels, which a scenario's car reads at every evaluation).

use std::sync::Arc;

use rand::{Rng, SeedableRng};

/// The reference spatial frequency n₀ [cycles/m].
pub const N0: f64 = 0.1;
/// The classes, A to H, with the geometric mean of each class's Gd(n₀) \[m³\]
/// (ISO 8608 Table; the value a class means here).
pub const CLASSES: [(char, f64); 8] = [
    ('A', 16e-6),
    ('B', 64e-6),
    ('C', 256e-6),
    ('D', 1024e-6),
    ('E', 4096e-6),
    ('F', 16384e-6),
    ('G', 65536e-6),
    ('H', 262144e-6),
];

/// The geometric-mean Gd(n₀) \[m³\] of class `c` (A..H, either case).
pub fn class_value(c: &str) -> Result<f64, String> {
    let mut chars = c.trim().chars();
    match (chars.next().map(|c| c.to_ascii_uppercase()), chars.next()) {
        (Some(k), None) => CLASSES
            .iter()
            .find(|(n, _)| *n == k)
            .map(|(_, g)| *g)
            .ok_or_else(|| format!("road class `{c}` is not one of A..H")),
        _ => Err(format!("road class `{c}` is not one of A..H")),
    }
}

/// The class's displacement PSD at `n` \[m³\] (one-sided, per cycles/m).
pub fn psd(gd0: f64, n: f64) -> f64 {
    gd0 * (n / N0).powi(-2)
}

/// The analytic RMS height \[m\] of a class's profile over `[n1, n2]` (w = 2):
/// `σ² = Gd(n₀) n₀² (1/n₁ − 1/n₂)`.
pub fn rms(gd0: f64, n1: f64, n2: f64) -> f64 {
    (gd0 * N0 * N0 * (1.0 / n1 - 1.0 / n2)).sqrt()
}

/// The band `[n1, n2]` as a profile of length `length` covers it: its first and last
/// spectral lines (multiples of `Δn = 1/length`), each standing for `Δn` around it.
pub fn covered(n1: f64, n2: f64, length: f64) -> (f64, f64) {
    let dn = 1.0 / length;
    let k0 = (n1 / dn).ceil().max(1.0);
    let k1 = (n2 / dn).floor();
    ((k0 - 0.5) * dn, (k1 + 0.5) * dn)
}

/// One synthesized track: heights on a grid of `dx` from 0, periodic over its length.
#[derive(Clone, Debug)]
pub struct Track {
    /// Grid step \[m\].
    pub dx: f64,
    /// Heights \[m\].
    pub z: Vec<f64>,
}

impl Track {
    /// `Σ A_i cos(2π n_i x + φ_i)` at `n_i = i / L` in `[n1, n2]`, `A_i = sqrt(2 Gd(n_i) Δn)`,
    /// `φ_i` uniform on [0, 2π) from `seed`: the profile of length `length` (rounded up to
    /// a whole number of steps `dx`), by an inverse real FFT.
    pub fn synthesize(gd0: f64, n1: f64, n2: f64, length: f64, dx: f64, seed: u64) -> Track {
        let m = ((length / dx).ceil() as usize).max(16);
        let m = m + (m % 2);
        let len = m as f64 * dx;
        let dn = 1.0 / len;
        let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
        let mut planner = realfft::RealFftPlanner::<f64>::new();
        let c2r = planner.plan_fft_inverse(m);
        let mut spec = c2r.make_input_vec();
        for (k, bin) in spec.iter_mut().enumerate() {
            let n = k as f64 * dn;
            // Every phase is drawn, used or not, so a band's phases do not depend on n1.
            let phase: f64 = rng.gen_range(0.0..2.0 * std::f64::consts::PI);
            if k == 0 || k == m / 2 || n < n1 || n > n2 {
                continue;
            }
            let a = (2.0 * psd(gd0, n) * dn).sqrt();
            // x_j = Σ_k X_k e^{2πi jk/m}: a cosine of amplitude a is X_k = (a/2) e^{iφ}
            // with its conjugate bin implied.
            *bin = realfft::num_complex::Complex::from_polar(0.5 * a, phase);
        }
        let mut z = c2r.make_output_vec();
        // The lengths are the planner's own.
        let _ = c2r.process(&mut spec, &mut z);
        Track { dx, z }
    }

    /// The height at `s` \[m\] (linear between grid points, periodic).
    pub fn at(&self, s: f64) -> f64 {
        let m = self.z.len();
        let u = (s / self.dx).rem_euclid(m as f64);
        let i = (u.floor() as usize).min(m - 1);
        let f = u - i as f64;
        self.z[i] * (1.0 - f) + self.z[(i + 1) % m] * f
    }

    /// Its length \[m\].
    pub fn length(&self) -> f64 {
        self.z.len() as f64 * self.dx
    }
}

/// The two tracks of an ISO 8608 road and where it starts.
#[derive(Clone, Debug)]
pub struct Profile {
    /// Left track.
    pub left: Track,
    /// Right track.
    pub right: Track,
    /// Lead-in \[m\]: the height fades in over this distance from the road's start.
    pub fade: f64,
}

/// The road under the wheels of one car.
#[derive(Clone, Debug)]
pub enum Surface {
    /// A half-cosine bump across the road (both tracks alike).
    Bump {
        /// Height \[m\].
        height: f64,
        /// Length \[m\].
        length: f64,
        /// Where it starts, in the ground frame \[m\].
        x0: f64,
    },
    /// An ISO 8608 profile; `x0` the ground position of its start.
    Profile(Arc<Profile>, f64),
}

impl Surface {
    /// The heights \[m\] under the wheels fl, fr, rl, rr at ground positions `xs`
    /// (the car drives along +x; the left wheels on the left track).
    pub fn heights(&self, xs: [f64; 4]) -> [f64; 4] {
        match self {
            Surface::Bump { height, length, x0 } => xs.map(|x| {
                let s = (x - x0) / length;
                if (0.0..=1.0).contains(&s) {
                    0.5 * height * (1.0 - (2.0 * std::f64::consts::PI * s).cos())
                } else {
                    0.0
                }
            }),
            Surface::Profile(p, x0) => {
                let h = |x: f64, t: &Track| {
                    let s = x - x0;
                    if s <= 0.0 {
                        return 0.0;
                    }
                    let w = if s >= p.fade {
                        1.0
                    } else {
                        0.5 * (1.0 - (std::f64::consts::PI * s / p.fade).cos())
                    };
                    w * t.at(s)
                };
                [
                    h(xs[0], &p.left),
                    h(xs[1], &p.right),
                    h(xs[2], &p.left),
                    h(xs[3], &p.right),
                ]
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn classes_and_rms() {
        assert_eq!(class_value("c").unwrap(), 256e-6);
        assert!(class_value("I").is_err());
        assert!(class_value("AB").is_err());
        // The synthesized RMS is the analytic one (the amplitudes are deterministic).
        let (n1, n2) = (0.011, 2.83);
        let t = Track::synthesize(256e-6, n1, n2, 2000.0, 0.02, 3);
        let ms = t.z.iter().map(|z| z * z).sum::<f64>() / t.z.len() as f64;
        let (lo, hi) = covered(n1, n2, t.length());
        let want = rms(256e-6, lo, hi);
        assert!(
            (ms.sqrt() / want - 1.0).abs() < 0.01,
            "{} vs {want}",
            ms.sqrt()
        );
    }
}
