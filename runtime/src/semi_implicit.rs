//! Semi-implicit (half-implicit, symplectic) Euler: the velocities first, then the
//! positions from the new velocities.
//!
//! The states split into positions `q` (the ones the system names in
//! [`System::positions`]; for a generated model, the states its spec marks
//! `#[position]`) and the rest, `v`:
//!
//! ```text
//! v⁺ = v + h f_v(t, q, v)
//! q⁺ = q + h f_q(t, q, v⁺)
//! ```
//!
//! First order, like explicit Euler, but for a mechanical system it keeps oscillations
//! from growing (symplectic for separable Hamiltonians) at the price of a second,
//! cheap evaluation: only the position rows, which are kinematics
//! ([`System::position_rhs`]; the generated `position_rhs` computes just those). It is
//! the scheme of the UW-SBEL Lower Fidelity Dynamic Models (their "half implicit"
//! solver), so a spec of their cars gives their numbers with it. With no positions it is
//! explicit Euler.

use crate::explicit::fixed_step;
use crate::{check_finite, Integrator, SimError, Stats, System};

/// Semi-implicit Euler with a fixed step.
#[derive(Clone, Debug)]
pub struct SemiImplicitEuler<const N: usize> {
    h: f64,
    k: [f64; N],
    kq: [f64; N],
    stats: Stats,
}

impl<const N: usize> SemiImplicitEuler<N> {
    /// The method with step `h` \[s\].
    pub fn new(h: f64) -> Self {
        SemiImplicitEuler {
            h,
            k: [0.0; N],
            kq: [0.0; N],
            stats: Stats::default(),
        }
    }

    /// `f(t, x)` at the start of the last step (what a half-implicit solver stores as its
    /// accelerations: models that lag an algebraic loop by a step read them here).
    pub fn derivative(&self) -> &[f64; N] {
        &self.k
    }

    /// Advances `x` from `t` by `h` (no checks: the raw map, for real-time loops).
    pub fn advance<S: System<N>>(&mut self, sys: &mut S, t: f64, x: &mut [f64; N], h: f64) {
        sys.rhs(t, x, &mut self.k);
        self.stats.rhs_evals += 1;
        let npos = sys.positions().len();
        // Every state a step, then the positions back to their old values: one loop the
        // compiler vectorizes, where a search of the positions per state ran each step
        // (the same bits: a position keeps its value exactly).
        let old = *x;
        for (xi, ki) in x.iter_mut().zip(&self.k) {
            *xi += h * ki;
        }
        for &i in sys.positions() {
            if let (Some(xi), Some(oi)) = (x.get_mut(i), old.get(i)) {
                *xi = *oi;
            }
        }
        // Stage by stage, lowest level first; each from the new values of the ones
        // before (its own positions still the old ones).
        let level = |sys: &S, k: usize| sys.position_levels().get(k).copied().unwrap_or(1);
        let mut done = 0u8;
        while let Some(l) = (0..npos).map(|k| level(sys, k)).filter(|&l| l > done).min() {
            if !sys.position_rhs(t, x, &mut self.kq) {
                sys.rhs(t, x, &mut self.kq);
                self.stats.rhs_evals += 1;
            }
            for k in 0..npos {
                if level(sys, k) == l {
                    let i = sys.positions()[k];
                    if let (Some(xi), Some(ki)) = (x.get_mut(i), self.kq.get(i)) {
                        *xi += h * ki;
                    }
                }
            }
            done = l;
        }
    }
}

impl<const N: usize> Integrator<N> for SemiImplicitEuler<N> {
    fn name(&self) -> &'static str {
        "semi-implicit-euler"
    }

    fn step<S: System<N>>(
        &mut self,
        sys: &mut S,
        t: &mut f64,
        x: &mut [f64; N],
        t_stop: f64,
    ) -> Result<(), SimError> {
        let Some((h, t1)) = fixed_step(*t, self.h, t_stop)? else {
            return Ok(());
        };
        let mut y = *x;
        self.advance(sys, *t, &mut y, h);
        check_finite(sys, t1, &y)?;
        self.stats.steps += 1;
        *x = y;
        *t = t1;
        Ok(())
    }

    fn reset(&mut self) {}

    fn stats(&self) -> Stats {
        self.stats
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `q' = v`, `v' = -ω² q`, `q` the position; with or without the cheap position rows.
    struct Oscillator {
        w2: f64,
        cheap: bool,
        full_calls: usize,
    }

    impl System<2> for Oscillator {
        fn rhs(&mut self, _t: f64, x: &[f64; 2], dx: &mut [f64; 2]) {
            self.full_calls += 1;
            dx[0] = x[1];
            dx[1] = -self.w2 * x[0];
        }

        fn positions(&self) -> &[usize] {
            &[0]
        }

        fn position_rhs(&mut self, _t: f64, x: &[f64; 2], dx: &mut [f64; 2]) -> bool {
            if self.cheap {
                dx[0] = x[1];
            }
            self.cheap
        }
    }

    #[test]
    fn the_map_is_velocities_then_positions() {
        for cheap in [true, false] {
            let (h, w2) = (0.1, 4.0);
            let mut sys = Oscillator {
                w2,
                cheap,
                full_calls: 0,
            };
            let mut m = SemiImplicitEuler::new(h);
            let (mut t, mut x) = (0.0, [1.0, 0.3]);
            // The closed form of the map: v⁺ = v - h ω² q, q⁺ = q + h v⁺.
            let (mut q, mut v) = (1.0_f64, 0.3_f64);
            // Its exact invariant: v² + ω² q² - h ω² q v.
            let inv = |q: f64, v: f64| v * v + w2 * q * q - h * w2 * q * v;
            let i0 = inv(q, v);
            for _ in 0..1000 {
                m.step(&mut sys, &mut t, &mut x, f64::INFINITY).unwrap();
                v -= h * w2 * q;
                q += h * v;
                assert_eq!(x, [q, v]);
            }
            assert!((inv(x[0], x[1]) - i0).abs() < 1e-12, "bounded, not growing");
            assert!((t - 100.0).abs() < 1e-9);
            assert_eq!(sys.full_calls, if cheap { 1000 } else { 2000 });
            assert_eq!(
                m.derivative()[1],
                -w2 * {
                    // f at the start of the last step: the position before it.
                    x[0] - h * x[1]
                }
            );
        }
    }

    /// `a' = 1` (a velocity), `b' = a` (stage 1), `c' = b` (stage 2): stage 2 sees the
    /// new `b`, stage 1 the new `a`.
    struct Chain;

    impl System<3> for Chain {
        fn rhs(&mut self, _t: f64, x: &[f64; 3], dx: &mut [f64; 3]) {
            *dx = [1.0, x[0], x[1]];
        }

        fn positions(&self) -> &[usize] {
            &[2, 1]
        }

        fn position_levels(&self) -> &[u8] {
            &[2, 1]
        }
    }

    #[test]
    fn stages_are_advanced_in_order_of_level() {
        let h = 0.5;
        let mut m = SemiImplicitEuler::new(h);
        let mut x = [1.0, 2.0, 3.0];
        m.advance(&mut Chain, 0.0, &mut x, h);
        let a = 1.0 + h;
        let b = 2.0 + h * a;
        let c = 3.0 + h * b;
        assert_eq!(x, [a, b, c]);
        assert_eq!(m.stats.rhs_evals, 3, "one full rhs and one per stage");
    }

    #[test]
    fn without_positions_it_is_explicit_euler() {
        struct Decay;
        impl System<1> for Decay {
            fn rhs(&mut self, _t: f64, x: &[f64; 1], dx: &mut [f64; 1]) {
                dx[0] = -2.0 * x[0];
            }
        }
        let mut m = SemiImplicitEuler::new(0.01);
        let (mut t, mut x) = (0.0, [1.0]);
        let mut want = 1.0_f64;
        for _ in 0..100 {
            m.step(&mut Decay, &mut t, &mut x, f64::INFINITY).unwrap();
            want += 0.01 * (-2.0 * want);
            assert_eq!(x[0], want);
        }
        assert!((t - 1.0).abs() < 1e-12);
    }
}
