//! The steering inputs of the standard procedures (`symdyn procedure`): the FMVSS 126
//! sine with dwell, the NHTSA fishhook (its countersteer timed by the roll rate), a
//! constant-radius steer for ISO 4138 (a PI on the yaw rate the circle needs) and a
//! random steer for ISO 7401's frequency response. Each is a `[steer]` kind of an
//! ordinary scenario.

use rand::{Rng, SeedableRng};
use serde::Deserialize;

use crate::error::KeyError;

/// `kind = "sine_with_dwell"`: FMVSS 126 S7.9 / UN R140 / GTR 8. `δ_A sin(2πf t)` up to
/// the second peak (¾ period), held at −δ_A for `dwell`, then the last quarter period
/// back to zero (the completion of steer at `T + dwell`); zero afterwards.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SineWithDwell {
    /// δ_A \[deg\]: positive steers left first (counter-clockwise), negative right.
    pub amplitude_deg: f64,
    /// Start of steer \[s\].
    #[serde(default = "one")]
    pub t_start: f64,
    /// Frequency \[Hz\] (0.7 in the regulation).
    #[serde(default = "f_swd")]
    pub frequency_hz: f64,
    /// Dwell \[s\] (0.5 in the regulation).
    #[serde(default = "dwell")]
    pub dwell: f64,
}

fn one() -> f64 {
    1.0
}
fn f_swd() -> f64 {
    0.7
}
fn dwell() -> f64 {
    0.5
}

impl SineWithDwell {
    /// The steering-wheel angle at `t` \[rad\].
    pub fn angle(&self, t: f64) -> f64 {
        let a = self.amplitude_deg.to_radians();
        let w = 2.0 * std::f64::consts::PI * self.frequency_hz;
        let period = 1.0 / self.frequency_hz;
        let s = t - self.t_start;
        if s < 0.0 {
            0.0
        } else if s <= 0.75 * period {
            a * (w * s).sin()
        } else if s <= 0.75 * period + self.dwell {
            -a
        } else if s <= period + self.dwell {
            a * (w * (s - self.dwell)).sin()
        } else {
            0.0
        }
    }

    /// The completion of steer: `t_start + T + dwell` \[s\].
    pub fn completion(&self) -> f64 {
        self.t_start + 1.0 / self.frequency_hz + self.dwell
    }

    /// Its keys.
    pub fn validate(&self) -> Result<(), KeyError> {
        finite(self.amplitude_deg, "steer.amplitude_deg")?;
        nonneg(self.t_start, "steer.t_start")?;
        positive(self.frequency_hz, "steer.frequency_hz")?;
        nonneg(self.dwell, "steer.dwell")
    }
}

/// `kind = "fishhook"`: NHTSA's fishhook with roll-rate feedback. The wheel turns at
/// `rate_deg_s` to `amplitude_deg`, holds until the roll rate has fallen to
/// `roll_rate_deg_s` (the first roll-angle peak), turns at the same rate to
/// −`amplitude_deg`, holds for `hold`, and returns to zero at the same rate.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Fishhook {
    /// The first steer's angle \[deg\] (positive: left first).
    pub amplitude_deg: f64,
    /// Steering rate \[deg/s\] (720 in the procedure).
    #[serde(default = "rate_fh")]
    pub rate_deg_s: f64,
    /// Start of steer \[s\].
    #[serde(default = "one")]
    pub t_start: f64,
    /// The roll rate \[deg/s\] at which the countersteer starts.
    #[serde(default = "roll_rate_fh")]
    pub roll_rate_deg_s: f64,
    /// Countersteer hold \[s\].
    #[serde(default = "hold_fh")]
    pub hold: f64,
}

fn rate_fh() -> f64 {
    720.0
}
fn roll_rate_fh() -> f64 {
    1.5
}
fn hold_fh() -> f64 {
    3.0
}

impl Fishhook {
    /// Its keys.
    pub fn validate(&self) -> Result<(), KeyError> {
        finite(self.amplitude_deg, "steer.amplitude_deg")?;
        positive(self.rate_deg_s, "steer.rate_deg_s")?;
        nonneg(self.t_start, "steer.t_start")?;
        nonneg(self.roll_rate_deg_s, "steer.roll_rate_deg_s")?;
        nonneg(self.hold, "steer.hold")
    }
}

/// `kind = "circle"`: driving on a circle of `radius_m` (ISO 4138, constant radius). The
/// steering wheel is the kinematic angle `i_s L / R` plus a PI on the error of the yaw
/// rate the circle needs at the current speed (`V / R`), so that in the steady state the
/// path's radius is `radius_m` whatever the car's understeer.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Circle {
    /// Radius \[m\].
    pub radius_m: f64,
    /// Turning left (`true`) or right.
    #[serde(default = "yes")]
    pub left: bool,
    /// Start of the turn \[s\].
    #[serde(default = "one")]
    pub t_start: f64,
    /// Proportional gain [rad of steering wheel per rad/s of yaw-rate error].
    #[serde(default = "kp_circle")]
    pub kp: f64,
    /// Integral gain [rad per rad/s s].
    #[serde(default = "ki_circle")]
    pub ki: f64,
    /// The steering wheel's limit \[deg\].
    #[serde(default = "max_circle")]
    pub max_deg: f64,
}

fn yes() -> bool {
    true
}
fn kp_circle() -> f64 {
    2.0
}
fn ki_circle() -> f64 {
    4.0
}
fn max_circle() -> f64 {
    720.0
}

impl Circle {
    /// Its keys.
    pub fn validate(&self) -> Result<(), KeyError> {
        positive(self.radius_m, "steer.radius_m")?;
        nonneg(self.t_start, "steer.t_start")?;
        nonneg(self.kp, "steer.kp")?;
        nonneg(self.ki, "steer.ki")?;
        positive(self.max_deg, "steer.max_deg")
    }
}

/// `kind = "ramp"`: the slowly increasing steer (NHTSA SIS): the wheel turns at
/// `rate_deg_s` from `t_start` until the lateral acceleration reaches `stop_g`, then
/// holds that angle.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Ramp {
    /// Steering rate \[deg/s\] (positive: left).
    pub rate_deg_s: f64,
    /// Start \[s\].
    #[serde(default = "one")]
    pub t_start: f64,
    /// The lateral acceleration \[g\] at which the angle is held.
    #[serde(default = "stop_ramp")]
    pub stop_g: f64,
}

fn stop_ramp() -> f64 {
    0.55
}

impl Ramp {
    /// Its keys.
    pub fn validate(&self) -> Result<(), KeyError> {
        finite(self.rate_deg_s, "steer.rate_deg_s")?;
        nonneg(self.t_start, "steer.t_start")?;
        positive(self.stop_g, "steer.stop_g")
    }
}

/// `kind = "random"`: a seeded random steer for a frequency response (ISO 7401 §12):
/// sines at every `1/duration_of_record` step of `[f_min_hz, f_max_hz]` with equal
/// amplitudes and uniform random phases, scaled to `rms_deg`; faded in and out over one
/// second each.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct RandomSteer {
    /// RMS steering-wheel angle \[deg\].
    pub rms_deg: f64,
    /// Lowest frequency \[Hz\].
    #[serde(default = "f_lo")]
    pub f_min_hz: f64,
    /// Highest frequency \[Hz\].
    #[serde(default = "f_hi")]
    pub f_max_hz: f64,
    /// Start \[s\].
    #[serde(default = "one")]
    pub t_start: f64,
    /// Length of the steer \[s\].
    pub length: f64,
    /// Seed of the phases.
    #[serde(default = "seed")]
    pub seed: u64,
}

fn f_lo() -> f64 {
    0.1
}
fn f_hi() -> f64 {
    4.0
}
fn seed() -> u64 {
    1
}

impl RandomSteer {
    /// Its keys.
    pub fn validate(&self) -> Result<(), KeyError> {
        positive(self.rms_deg, "steer.rms_deg")?;
        positive(self.f_min_hz, "steer.f_min_hz")?;
        if !(self.f_max_hz.is_finite() && self.f_max_hz > self.f_min_hz && self.f_max_hz <= 50.0) {
            return Err(KeyError::new(
                "steer.f_max_hz",
                format!(
                    "must be above steer.f_min_hz and at most 50 Hz, got {}",
                    self.f_max_hz
                ),
            ));
        }
        nonneg(self.t_start, "steer.t_start")?;
        if !(self.length.is_finite() && self.length >= 2.0 && self.length <= 3600.0) {
            return Err(KeyError::new(
                "steer.length",
                format!("must be 2..=3600 s, got {}", self.length),
            ));
        }
        let lines = (self.f_max_hz - self.f_min_hz) * self.length;
        if lines > 200_000.0 {
            return Err(KeyError::new(
                "steer.length",
                format!("gives {lines:.0} spectral lines; at most 200000"),
            ));
        }
        Ok(())
    }

    /// The frequencies \[Hz\] and phases of its sines, and their common amplitude \[rad\].
    pub fn lines(&self) -> (Vec<(f64, f64)>, f64) {
        let df = 1.0 / self.length;
        let k0 = (self.f_min_hz / df).ceil() as usize;
        let k1 = (self.f_max_hz / df).floor() as usize;
        let mut rng = rand::rngs::StdRng::seed_from_u64(self.seed);
        let lines: Vec<(f64, f64)> = (k0.max(1)..=k1)
            .map(|k| {
                (
                    k as f64 * df,
                    rng.gen_range(0.0..2.0 * std::f64::consts::PI),
                )
            })
            .collect();
        // Each sine of amplitude A has the mean square A²/2.
        let amp = self.rms_deg.to_radians() * (2.0 / lines.len().max(1) as f64).sqrt();
        (lines, amp)
    }
}

/// The precomputed random steer: its sines.
#[derive(Clone, Debug)]
pub struct RandomLaw {
    cfg: RandomSteer,
    lines: Vec<(f64, f64)>,
    amp: f64,
}

impl RandomLaw {
    /// The sines of `cfg`.
    pub fn new(cfg: &RandomSteer) -> Self {
        let (lines, amp) = cfg.lines();
        RandomLaw {
            cfg: cfg.clone(),
            lines,
            amp,
        }
    }

    /// The angle at `t` \[rad\].
    pub fn angle(&self, t: f64) -> f64 {
        let s = t - self.cfg.t_start;
        if s < 0.0 || s > self.cfg.length {
            return 0.0;
        }
        let fade = |u: f64| {
            if u >= 1.0 {
                1.0
            } else {
                0.5 * (1.0 - (std::f64::consts::PI * u).cos())
            }
        };
        let w = fade(s).min(fade(self.cfg.length - s));
        let sum: f64 = self
            .lines
            .iter()
            .map(|&(f, ph)| (2.0 * std::f64::consts::PI * f * s + ph).sin())
            .sum();
        w * self.amp * sum
    }
}

/// Where a fishhook is.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Phase {
    /// Before the steer, or turning to the first angle and holding it.
    Out,
    /// Countersteer from `t0`.
    Counter { t0: f64 },
}

/// A closed-loop steer's state, sampled every control period.
#[derive(Clone, Debug)]
pub enum SteerLaw {
    /// The fishhook and where it is.
    Fishhook(Fishhook, FishhookState),
    /// The circle's PI.
    Circle(Circle, f64),
    /// The ramp, and the angle it holds once it stopped.
    Ramp(Ramp, Option<f64>),
}

/// The fishhook's progress.
#[derive(Clone, Copy, Debug)]
pub struct FishhookState {
    phase: Phase,
}

/// What the closed-loop steers read of the car.
#[derive(Clone, Copy, Debug)]
pub struct Sensed {
    /// Roll rate \[rad/s\] (positive: right side down).
    pub roll_rate: f64,
    /// Yaw rate \[rad/s\].
    pub yaw_rate: f64,
    /// Speed over ground \[m/s\].
    pub speed: f64,
    /// Lateral acceleration \[m/s²\].
    pub a_y: f64,
}

impl SteerLaw {
    /// The law of a fishhook.
    pub fn fishhook(cfg: &Fishhook) -> Self {
        SteerLaw::Fishhook(cfg.clone(), FishhookState { phase: Phase::Out })
    }

    /// The law of a circle.
    pub fn circle(cfg: &Circle) -> Self {
        SteerLaw::Circle(cfg.clone(), 0.0)
    }

    /// The law of a ramp.
    pub fn ramp(cfg: &Ramp) -> Self {
        SteerLaw::Ramp(cfg.clone(), None)
    }

    /// The steering-wheel angle to hold from `t` \[rad\] (the car's wheelbase `l` and
    /// steering ratio `i_s`), one control period `dt`.
    pub fn sample(&mut self, t: f64, dt: f64, s: Sensed, l: f64, i_s: f64) -> f64 {
        match self {
            SteerLaw::Fishhook(c, st) => {
                let a = c.amplitude_deg.to_radians();
                let rate = c.rate_deg_s.to_radians();
                let sign = a.signum();
                let ramp_end = c.t_start + a.abs() / rate;
                if let Phase::Out = st.phase {
                    // The roll that follows a left steer is positive (right side down):
                    // the first roll peak is where its rate falls to the threshold.
                    if t > ramp_end && sign * s.roll_rate <= c.roll_rate_deg_s.to_radians() {
                        st.phase = Phase::Counter { t0: t };
                    }
                }
                match st.phase {
                    Phase::Out => {
                        let s = (t - c.t_start).max(0.0);
                        sign * (rate * s).min(a.abs())
                    }
                    Phase::Counter { t0 } => {
                        let s = t - t0;
                        let swing = 2.0 * a.abs() / rate;
                        if s <= swing {
                            a - sign * rate * s
                        } else if s <= swing + c.hold {
                            -a
                        } else {
                            let back = (s - swing - c.hold) * rate;
                            -a + sign * back.min(a.abs())
                        }
                    }
                }
            }
            SteerLaw::Ramp(c, held) => {
                if let Some(a) = held {
                    return *a;
                }
                let angle = c.rate_deg_s.to_radians() * (t - c.t_start).max(0.0);
                if s.a_y.abs() >= c.stop_g * 9.81 {
                    *held = Some(angle);
                }
                angle
            }
            SteerLaw::Circle(c, integral) => {
                if t < c.t_start {
                    return 0.0;
                }
                let dir = if c.left { 1.0 } else { -1.0 };
                let want = dir * s.speed / c.radius_m;
                let e = want - s.yaw_rate;
                let max = c.max_deg.to_radians();
                let base = dir * i_s * l / c.radius_m;
                let raw = base + c.kp * e + c.ki * (*integral + e * dt);
                // Anti-windup: the integral stops while the wheel is at its limit.
                if raw.abs() < max {
                    *integral += e * dt;
                }
                raw.clamp(-max, max)
            }
        }
    }
}

fn finite(v: f64, key: &str) -> Result<(), KeyError> {
    match v.is_finite() {
        true => Ok(()),
        false => Err(KeyError::new(key, format!("must be finite, got {v}"))),
    }
}

fn positive(v: f64, key: &str) -> Result<(), KeyError> {
    match v.is_finite() && v > 0.0 {
        true => Ok(()),
        false => Err(KeyError::new(key, format!("must be > 0, got {v}"))),
    }
}

fn nonneg(v: f64, key: &str) -> Result<(), KeyError> {
    match v.is_finite() && v >= 0.0 {
        true => Ok(()),
        false => Err(KeyError::new(key, format!("must be >= 0, got {v}"))),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sine_with_dwell_breakpoints() {
        let s = SineWithDwell {
            amplitude_deg: 100.0,
            t_start: 0.0,
            frequency_hz: 0.7,
            dwell: 0.5,
        };
        let a = 100f64.to_radians();
        assert!((s.angle(1.071429) + a).abs() < 1e-9 * a.max(1.0) + 1e-9);
        assert!((s.angle(1.571429) + a).abs() < 1e-9);
        assert!(s.angle(1.928571).abs() < 1e-5);
        assert!((s.completion() - 1.928_571_428_571_428_5).abs() < 1e-12);
    }
}
