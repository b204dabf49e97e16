//! Every integrator behind one type, picked by name at run time (CLI, scenario files),
//! still monomorphised over the system: `Integrator::step` is generic, so a trait
//! object cannot hold it; an enum can.

use crate::{
    BackwardEuler, Dopri5, Euler, Integrator, JacobianSource, Radau5, Rk4, Rosenbrock, Sdirk2,
    SimError, Stats, System, Tolerances,
};

/// The integrator names, as the CLI and scenario files spell them.
pub const METHODS: [&str; 7] = [
    "euler",
    "rk4",
    "dopri5",
    "backward-euler",
    "sdirk2",
    "rosenbrock",
    "radau5",
];

/// How to build an integrator: its name, a fixed step or tolerances, and where the
/// implicit methods get their Jacobian.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MethodSpec<'a> {
    /// One of [`METHODS`].
    pub name: &'a str,
    /// Fixed step [s]: required by euler, rk4, backward-euler; makes sdirk2, rosenbrock
    /// and radau5 fixed-step; not accepted by dopri5.
    pub dt: Option<f64>,
    /// Relative tolerance of the adaptive methods.
    pub rtol: f64,
    /// Absolute tolerance of the adaptive methods.
    pub atol: f64,
    /// Jacobian source of the implicit methods.
    pub jacobian: JacobianSource,
}

/// Any integrator of the runtime.
#[derive(Clone, Debug)]
#[allow(clippy::large_enum_variant)]
pub enum AnyIntegrator<const N: usize> {
    /// Explicit Euler.
    Euler(Euler<N>),
    /// Classic RK4.
    Rk4(Rk4<N>),
    /// Dormand–Prince 5(4).
    Dopri5(Dopri5<N>),
    /// Backward Euler.
    BackwardEuler(BackwardEuler<N>),
    /// L-stable SDIRK2.
    Sdirk2(Sdirk2<N>),
    /// ROS34PW2.
    Rosenbrock(Rosenbrock<N>),
    /// Radau IIA order 5.
    Radau5(Radau5<N>),
}

/// Whether the method takes a fixed step (`dt`) rather than tolerances.
pub fn needs_step(name: &str) -> bool {
    matches!(name, "euler" | "rk4" | "backward-euler")
}

impl MethodSpec<'_> {
    /// Checks the spec without building anything; the error names what is wrong and the
    /// valid choices.
    pub fn validate(&self) -> Result<(), String> {
        if !METHODS.contains(&self.name) {
            return Err(format!(
                "unknown integrator `{}`; valid: {}",
                self.name,
                METHODS.join(", ")
            ));
        }
        if let Some(dt) = self.dt {
            if !(dt.is_finite() && dt > 0.0) {
                return Err(format!(
                    "the step must be a positive number of seconds, got {dt}"
                ));
            }
            if self.name == "dopri5" {
                return Err("`dopri5` is adaptive: give tolerances, not a step".into());
            }
        } else if needs_step(self.name) {
            return Err(format!("`{}` takes a fixed step: give one", self.name));
        }
        if !(self.rtol > 0.0 && self.atol > 0.0) {
            return Err(format!(
                "tolerances must be positive, got rtol {} and atol {}",
                self.rtol, self.atol
            ));
        }
        Ok(())
    }
}

impl<const N: usize> AnyIntegrator<N> {
    /// Builds the method `spec` describes (after [`MethodSpec::validate`]).
    pub fn new(spec: &MethodSpec) -> Result<Self, String> {
        spec.validate()?;
        let tol = Tolerances::uniform(spec.rtol, spec.atol);
        let js = spec.jacobian;
        let dt = spec.dt.unwrap_or(0.0);
        let fixed = spec.dt.is_some();
        Ok(match spec.name {
            "euler" => AnyIntegrator::Euler(Euler::new(dt)),
            "rk4" => AnyIntegrator::Rk4(Rk4::with_step(dt)),
            "backward-euler" => AnyIntegrator::BackwardEuler(BackwardEuler::new(dt, js)),
            "dopri5" => AnyIntegrator::Dopri5(Dopri5::new(tol)),
            "sdirk2" if fixed => AnyIntegrator::Sdirk2(Sdirk2::fixed(dt, js)),
            "sdirk2" => AnyIntegrator::Sdirk2(Sdirk2::new(tol, js)),
            "rosenbrock" if fixed => AnyIntegrator::Rosenbrock(Rosenbrock::fixed(dt, js)),
            "rosenbrock" => AnyIntegrator::Rosenbrock(Rosenbrock::new(tol, js)),
            "radau5" if fixed => AnyIntegrator::Radau5(Radau5::fixed(dt, js)),
            _ => AnyIntegrator::Radau5(Radau5::new(tol, js)),
        })
    }
}

macro_rules! each {
    ($self:expr, $i:ident => $e:expr) => {
        match $self {
            AnyIntegrator::Euler($i) => $e,
            AnyIntegrator::Rk4($i) => $e,
            AnyIntegrator::Dopri5($i) => $e,
            AnyIntegrator::BackwardEuler($i) => $e,
            AnyIntegrator::Sdirk2($i) => $e,
            AnyIntegrator::Rosenbrock($i) => $e,
            AnyIntegrator::Radau5($i) => $e,
        }
    };
}

impl<const N: usize> Integrator<N> for AnyIntegrator<N> {
    fn name(&self) -> &'static str {
        each!(self, i => i.name())
    }

    fn step<S: System<N>>(
        &mut self,
        sys: &mut S,
        t: &mut f64,
        x: &mut [f64; N],
        t_stop: f64,
    ) -> Result<(), SimError> {
        each!(self, i => i.step(sys, t, x, t_stop))
    }

    fn reset(&mut self) {
        each!(self, i => i.reset())
    }

    fn stats(&self) -> Stats {
        each!(self, i => i.stats())
    }
}
