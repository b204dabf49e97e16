//! The signal processing of the procedures: zero-phase Butterworth filters (NHTSA's
//! "12-pole": a 6th-order filter run forward and backward), interpolation and
//! integration on a sampled record, the linear regression, Welch's cross-spectra
//! (realfft) and the ISO 2631-1 frequency weightings applied in the frequency domain.

use realfft::num_complex::Complex;
use realfft::RealFftPlanner;

/// One second-order section: `b0 + b1 z⁻¹ + b2 z⁻²` over `1 + a1 z⁻¹ + a2 z⁻²`.
#[derive(Clone, Copy, Debug)]
struct Biquad {
    b: [f64; 3],
    a: [f64; 2],
}

/// A digital low-pass Butterworth filter of even `order` with cutoff `fc` \[Hz\] at the
/// sample rate `fs` \[Hz\]: the analogue prototype's pole pairs, each by the bilinear
/// transform with the cutoff prewarped, as second-order sections.
#[derive(Clone, Debug)]
pub struct Butterworth {
    sections: Vec<Biquad>,
}

impl Butterworth {
    /// The filter; `order` is rounded up to an even number, `fc` must lie below `fs/2`.
    pub fn low_pass(order: usize, fc: f64, fs: f64) -> Result<Butterworth, String> {
        if !(fc > 0.0 && fc < 0.5 * fs) {
            return Err(format!(
                "a {fc} Hz cutoff needs a sample rate above {} Hz, got {fs}",
                2.0 * fc
            ));
        }
        let pairs = order.div_ceil(2).max(1);
        let n = 2 * pairs;
        let k = (std::f64::consts::PI * fc / fs).tan();
        let sections = (0..pairs)
            .map(|i| {
                // The pole pair at angle θ of the unit-circle prototype: s² + 2 sin(θ)... in
                // the normalised form s² + q s + 1 with q = 2 sin((2i+1)π/(2n)).
                let q = 2.0 * ((2 * i + 1) as f64 * std::f64::consts::PI / (2 * n) as f64).sin();
                let norm = 1.0 + q * k + k * k;
                Biquad {
                    b: [k * k / norm, 2.0 * k * k / norm, k * k / norm],
                    a: [2.0 * (k * k - 1.0) / norm, (1.0 - q * k + k * k) / norm],
                }
            })
            .collect();
        Ok(Butterworth { sections })
    }

    /// `x` filtered once forward, the sections' states starting at the steady state of
    /// the first sample (no start-up transient on an offset signal).
    fn forward(&self, x: &[f64]) -> Vec<f64> {
        let mut y = x.to_vec();
        for s in &self.sections {
            let Some(&x0) = y.first() else {
                return y;
            };
            // Direct form II transposed, its two states at the DC steady state of x0.
            let gain = (s.b[0] + s.b[1] + s.b[2]) / (1.0 + s.a[0] + s.a[1]);
            let y0 = gain * x0;
            let mut z1 = y0 - s.b[0] * x0;
            let mut z2 = s.b[2] * x0 - s.a[1] * y0;
            for v in y.iter_mut() {
                let xin = *v;
                let out = s.b[0] * xin + z1;
                z1 = s.b[1] * xin - s.a[0] * out + z2;
                z2 = s.b[2] * xin - s.a[1] * out;
                *v = out;
            }
        }
        y
    }

    /// `x` filtered forward and backward: no phase shift, the magnitude squared.
    pub fn filtfilt(&self, x: &[f64]) -> Vec<f64> {
        let mut y = self.forward(x);
        y.reverse();
        let mut y = self.forward(&y);
        y.reverse();
        y
    }
}

/// The value of the sampled signal `(t, v)` at `at` (linear; the end values outside).
pub fn interp(t: &[f64], v: &[f64], at: f64) -> f64 {
    match t.iter().position(|&ti| ti >= at) {
        None => *v.last().unwrap_or(&f64::NAN),
        Some(0) => v[0],
        Some(i) => {
            let f = (at - t[i - 1]) / (t[i] - t[i - 1]);
            v[i - 1] + f * (v[i] - v[i - 1])
        }
    }
}

/// The first time from `from` on at which `v` reaches `level` going the way `rising`
/// says, interpolated between samples.
pub fn crossing(t: &[f64], v: &[f64], level: f64, rising: bool, from: f64) -> Option<f64> {
    let s = if rising { 1.0 } else { -1.0 };
    (1..t.len()).find_map(|i| {
        if t[i] < from {
            return None;
        }
        let (a, b) = (s * (v[i - 1] - level), s * (v[i] - level));
        if a < 0.0 && b >= 0.0 {
            Some(t[i - 1] + (t[i] - t[i - 1]) * (-a) / (b - a))
        } else {
            None
        }
    })
}

/// `∫∫ v` from `t0` (with value and rate zero there) evaluated at `t1`, by the
/// trapezoidal rule on the samples, the ends interpolated.
pub fn double_integral(t: &[f64], v: &[f64], t0: f64, t1: f64) -> f64 {
    let mut pts: Vec<(f64, f64)> = vec![(t0, interp(t, v, t0))];
    pts.extend(
        t.iter()
            .zip(v)
            .filter(|(ti, _)| **ti > t0 && **ti < t1)
            .map(|(a, b)| (*a, *b)),
    );
    pts.push((t1, interp(t, v, t1)));
    let (mut vel, mut pos) = (0.0, 0.0);
    for w in pts.windows(2) {
        let h = w[1].0 - w[0].0;
        let v_next = vel + 0.5 * h * (w[0].1 + w[1].1);
        // The velocity is linear... quadratic within a step: its exact integral for a
        // linearly varying acceleration.
        pos += h * vel + h * h * (w[0].1 / 3.0 + w[1].1 / 6.0);
        vel = v_next;
    }
    pos
}

/// The least-squares line `y = a + b x`: `(a, b)`; `None` with fewer than two distinct x.
pub fn regression(x: &[f64], y: &[f64]) -> Option<(f64, f64)> {
    let n = x.len() as f64;
    if x.len() < 2 {
        return None;
    }
    let mx = x.iter().sum::<f64>() / n;
    let my = y.iter().sum::<f64>() / n;
    let sxx: f64 = x.iter().map(|v| (v - mx) * (v - mx)).sum();
    let sxy: f64 = x.iter().zip(y).map(|(a, b)| (a - mx) * (b - my)).sum();
    if sxx <= 0.0 {
        return None;
    }
    let b = sxy / sxx;
    Some((my - b * mx, b))
}

/// Welch's estimate of a frequency response from `x` to `y` sampled at `fs`: segments of
/// `nseg` samples, Hann windowed, overlapping by half, their mean (cross-)spectra.
#[derive(Clone, Debug)]
pub struct Spectra {
    /// Frequencies \[Hz\].
    pub f: Vec<f64>,
    /// `G_xx`, one-sided [unit²/Hz].
    pub gxx: Vec<f64>,
    /// `G_yy`.
    pub gyy: Vec<f64>,
    /// `G_xy`.
    pub gxy: Vec<Complex<f64>>,
}

impl Spectra {
    /// The spectra; `None` when the record is shorter than one segment.
    pub fn welch(x: &[f64], y: &[f64], fs: f64, nseg: usize) -> Option<Spectra> {
        let n = x.len().min(y.len());
        if n < nseg || nseg < 8 {
            return None;
        }
        let hop = nseg / 2;
        let w: Vec<f64> = (0..nseg)
            .map(|i| 0.5 - 0.5 * (2.0 * std::f64::consts::PI * i as f64 / nseg as f64).cos())
            .collect();
        let u: f64 = w.iter().map(|v| v * v).sum();
        let mut planner = RealFftPlanner::<f64>::new();
        let fft = planner.plan_fft_forward(nseg);
        let bins = nseg / 2 + 1;
        let (mut gxx, mut gyy) = (vec![0.0; bins], vec![0.0; bins]);
        let mut gxy = vec![Complex::new(0.0, 0.0); bins];
        let mut count = 0usize;
        let mut start = 0;
        while start + nseg <= n {
            let seg = |s: &[f64]| {
                let mean = s[start..start + nseg].iter().sum::<f64>() / nseg as f64;
                let mut buf: Vec<f64> = (0..nseg).map(|i| (s[start + i] - mean) * w[i]).collect();
                let mut out = fft.make_output_vec();
                // The buffers are the plan's own lengths.
                let _ = fft.process(&mut buf, &mut out);
                out
            };
            let (fx, fy) = (seg(x), seg(y));
            for k in 0..bins {
                gxx[k] += fx[k].norm_sqr();
                gyy[k] += fy[k].norm_sqr();
                gxy[k] += fx[k].conj() * fy[k];
            }
            count += 1;
            start += hop;
        }
        // One-sided densities: 2 / (fs U) per segment, the mean over segments.
        let scale = 2.0 / (fs * u * count as f64);
        for k in 0..bins {
            gxx[k] *= scale;
            gyy[k] *= scale;
            gxy[k] *= scale;
        }
        let f = (0..bins).map(|k| k as f64 * fs / nseg as f64).collect();
        Some(Spectra { f, gxx, gyy, gxy })
    }

    /// `H = G_xy / G_xx` at bin `k`.
    pub fn response(&self, k: usize) -> Complex<f64> {
        self.gxy[k] / self.gxx[k]
    }

    /// The coherence `|G_xy|² / (G_xx G_yy)` at bin `k`.
    pub fn coherence(&self, k: usize) -> f64 {
        self.gxy[k].norm_sqr() / (self.gxx[k] * self.gyy[k])
    }
}

/// The one-sided PSD of `x` sampled at spacing `dx` (Welch, Hann, half overlap, segments
/// of `nseg`): `(frequencies, density)`.
pub fn psd(x: &[f64], dx: f64, nseg: usize) -> Option<(Vec<f64>, Vec<f64>)> {
    let s = Spectra::welch(x, x, 1.0 / dx, nseg)?;
    Some((s.f, s.gxx))
}

/// An ISO 2631-1 frequency weighting (Annex A), its corner frequencies \[Hz\] and
/// quality factors; `None` for the factor a weighting does not have.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Weighting {
    /// Name (Wk, Wd, We).
    pub name: &'static str,
    f1: f64,
    f2: f64,
    f3: f64,
    f4: f64,
    q4: f64,
    /// `(f5, q5, f6, q6)` of the upward step.
    step: Option<(f64, f64, f64, f64)>,
}

/// Wk: vertical acceleration at the seat.
pub const WK: Weighting = Weighting {
    name: "Wk",
    f1: 0.4,
    f2: 100.0,
    f3: 12.5,
    f4: 12.5,
    q4: 0.63,
    step: Some((2.37, 0.91, 3.35, 0.91)),
};
/// Wd: horizontal acceleration at the seat.
pub const WD: Weighting = Weighting {
    name: "Wd",
    f1: 0.4,
    f2: 100.0,
    f3: 2.0,
    f4: 2.0,
    q4: 0.63,
    step: None,
};

impl Weighting {
    /// `W(j 2π f)`: band limiting (high and low pass), acceleration–velocity transition and
    /// the upward step.
    pub fn at(&self, f: f64) -> Complex<f64> {
        let s = Complex::new(0.0, 2.0 * std::f64::consts::PI * f);
        let w = |fi: f64| 2.0 * std::f64::consts::PI * fi;
        let one = Complex::new(1.0, 0.0);
        let sq2 = std::f64::consts::SQRT_2;
        if f == 0.0 {
            return Complex::new(0.0, 0.0);
        }
        let hh = one / (one + sq2 * w(self.f1) / s + (w(self.f1) / s).powi(2));
        let hl = one / (one + sq2 * s / w(self.f2) + (s / w(self.f2)).powi(2));
        let ht =
            (one + s / w(self.f3)) / (one + s / (self.q4 * w(self.f4)) + (s / w(self.f4)).powi(2));
        let hs = match self.step {
            None => one,
            Some((f5, q5, f6, q6)) => {
                (one + s / (q5 * w(f5)) + (s / w(f5)).powi(2))
                    / (one + s / (q6 * w(f6)) + (s / w(f6)).powi(2))
                    * (w(f5) / w(f6)).powi(2)
            }
        };
        hh * hl * ht * hs
    }

    /// `a` (sampled at `fs`) weighted: its FFT (zero-padded to twice its length, so the
    /// weighting's response does not wrap around) times `W(j2πf)`, transformed back.
    pub fn apply(&self, a: &[f64], fs: f64) -> Vec<f64> {
        let n = (2 * a.len()).max(2);
        let n = n + (n % 2);
        let mut planner = RealFftPlanner::<f64>::new();
        let fwd = planner.plan_fft_forward(n);
        let inv = planner.plan_fft_inverse(n);
        let mut buf = vec![0.0; n];
        buf[..a.len()].copy_from_slice(a);
        let mut spec = fwd.make_output_vec();
        let _ = fwd.process(&mut buf, &mut spec);
        for (k, c) in spec.iter_mut().enumerate() {
            *c *= self.at(k as f64 * fs / n as f64);
        }
        // The Nyquist bin must be real for the inverse transform.
        if let Some(last) = spec.last_mut() {
            last.im = 0.0;
        }
        let mut out = inv.make_output_vec();
        let _ = inv.process(&mut spec, &mut out);
        out.truncate(a.len());
        for v in out.iter_mut() {
            *v /= n as f64;
        }
        out
    }
}

/// The comfort band of ISO 2631-1 (Annex C) of a weighted RMS or total value [m/s²].
pub fn comfort(a: f64) -> &'static str {
    match a {
        a if a < 0.315 => "not uncomfortable",
        a if a < 0.63 => "a little uncomfortable",
        a if a < 1.0 => "fairly uncomfortable",
        a if a < 1.6 => "uncomfortable",
        a if a < 2.5 => "very uncomfortable",
        _ => "extremely uncomfortable",
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn filtfilt_halves_at_the_cutoff_and_keeps_phase() {
        let fs = 200.0;
        let f = Butterworth::low_pass(6, 6.0, fs).unwrap();
        for (freq, want) in [(6.0, 0.5), (1.0, 1.0), (30.0, 0.0)] {
            let x: Vec<f64> = (0..4000)
                .map(|i| (2.0 * std::f64::consts::PI * freq * i as f64 / fs).sin())
                .collect();
            let y = f.filtfilt(&x);
            // Amplitude and zero phase in the middle of the record: y ≈ want·x.
            let mid = 1000..3000;
            let num: f64 = mid.clone().map(|i| x[i] * y[i]).sum();
            let den: f64 = mid.clone().map(|i| x[i] * x[i]).sum();
            let g = num / den;
            assert!((g - want).abs() < 2e-3, "{freq} Hz: {g}");
            let res: f64 = mid.map(|i| (y[i] - g * x[i]).powi(2)).sum::<f64>() / den;
            assert!(res < 1e-5, "{freq} Hz: phase residual {res}");
        }
    }

    #[test]
    fn double_integral_of_a_constant() {
        let t: Vec<f64> = (0..1000).map(|i| i as f64 * 0.005).collect();
        let v = vec![3.0; t.len()];
        let y = double_integral(&t, &v, 0.7123, 0.7123 + 1.07);
        assert!((y - 3.0 * 1.07 * 1.07 / 2.0).abs() < 1e-12, "{y}");
    }
}
