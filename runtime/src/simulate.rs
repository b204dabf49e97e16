//! The `simulate` driver: output every step, on a fixed grid or at given times; stops and
//! restarts at event times (discontinuities of the inputs); a step-count limit.

#[cfg(not(feature = "std"))]
#[allow(unused_imports)]
use crate::float::Float as _;
use crate::{Integrator, SimError, Stats, System};

/// When `observe` is called.
#[derive(Clone, Copy, Debug)]
pub enum Output<'a> {
    /// After every accepted step.
    EveryStep,
    /// At `t0 + k dt` (steps land on these times exactly).
    Grid(f64),
    /// At these times (finite and strictly increasing, else [`SimError::Unordered`]).
    Times(&'a [f64]),
}

/// Integrates `sys` from `(t0, x)` to `t_end`, calling `observe(t, x)` at `t0` and at the
/// output times. At every time in `events` (strictly increasing) the integrator lands exactly and
/// restarts without history. Stops with [`SimError::MaxSteps`] after `max_steps` steps.
/// Allocates nothing.
#[allow(clippy::too_many_arguments)]
pub fn simulate<const N: usize, S, I, O>(
    integ: &mut I,
    sys: &mut S,
    t0: f64,
    x: &mut [f64; N],
    t_end: f64,
    output: Output,
    events: &[f64],
    max_steps: u64,
    mut observe: O,
) -> Result<Stats, SimError>
where
    S: System<N>,
    I: Integrator<N>,
    O: FnMut(f64, &[f64; N]),
{
    if !(t_end.is_finite() && t0.is_finite() && t_end >= t0) {
        return Err(SimError::BadStep { h: t_end - t0 });
    }
    if let Output::Grid(dt) = output {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(SimError::BadStep { h: dt });
        }
    }
    check_increasing("output time", output_times(output))?;
    check_increasing("event", events)?;
    let start = integ.stats();
    let mut t = t0;
    observe(t, x);
    let mut k_grid: u64 = 1;
    let mut k_times = 0;
    let mut k_event = 0;
    while k_event < events.len() && events[k_event] <= t0 {
        k_event += 1;
    }
    while k_times < output_times(output).len() && output_times(output)[k_times] <= t0 {
        k_times += 1;
    }
    while t < t_end {
        let next_out = match output {
            Output::EveryStep => t_end,
            Output::Grid(dt) => (t0 + k_grid as f64 * dt).min(t_end),
            Output::Times(ts) => ts.get(k_times).copied().unwrap_or(t_end).min(t_end),
        };
        let next_event = events.get(k_event).copied().unwrap_or(t_end).min(t_end);
        let stop = next_out.min(next_event);
        integ.step(sys, &mut t, x, stop)?;
        let s = integ.stats();
        if s.steps - start.steps > max_steps {
            return Err(SimError::MaxSteps {
                t,
                steps: max_steps,
            });
        }
        let at_out = t >= next_out;
        match output {
            Output::EveryStep => observe(t, x),
            Output::Grid(_) if at_out => {
                observe(t, x);
                k_grid += 1;
            }
            Output::Times(_) if at_out => {
                observe(t, x);
                k_times += 1;
            }
            _ => {}
        }
        if t >= next_event && next_event < t_end {
            integ.reset();
            k_event += 1;
        }
    }
    let s = integ.stats();
    Ok(Stats {
        steps: s.steps - start.steps,
        rejected: s.rejected - start.rejected,
        rhs_evals: s.rhs_evals - start.rhs_evals,
        jac_evals: s.jac_evals - start.jac_evals,
        lu_decomps: s.lu_decomps - start.lu_decomps,
        newton_iters: s.newton_iters - start.newton_iters,
    })
}

/// Rejects a list that is not finite and strictly increasing: a repeated time would ask
/// the integrator for a step of length zero, an earlier one for a step backwards.
fn check_increasing(what: &'static str, ts: &[f64]) -> Result<(), SimError> {
    for (index, &t) in ts.iter().enumerate() {
        let after_previous = index == 0 || t > ts[index - 1];
        if !(t.is_finite() && after_previous) {
            return Err(SimError::Unordered { what, index, t });
        }
    }
    Ok(())
}

fn output_times<'a>(o: Output<'a>) -> &'a [f64] {
    match o {
        Output::Times(ts) => ts,
        _ => &[],
    }
}
