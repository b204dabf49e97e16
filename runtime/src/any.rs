//! Every integrator behind one type, picked at run time (CLI, scenario files), still
//! monomorphised over the system: `Integrator::step` is generic, so a trait object
//! cannot hold it; an enum can. [`Method`] is the one place where methods are named.

#[cfg(not(feature = "std"))]
#[allow(unused_imports)]
use crate::float::Float as _;
use crate::SemiImplicitEuler;
use core::fmt;
#[cfg(feature = "std")]
use core::str::FromStr;

use crate::{
    BackwardEuler, Dopri5, Euler, Integrator, JacobianSource, LocalError, Radau5, Rk4, Rosenbrock,
    Sdirk2, SimError, Stats, System, Tolerances,
};

/// An integration method of the runtime.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Method {
    /// Explicit Euler (fixed step).
    Euler,
    /// Classic fourth-order Runge–Kutta (fixed step).
    Rk4,
    /// Dormand–Prince 5(4) (adaptive).
    Dopri5,
    /// Backward Euler with Newton (fixed step).
    BackwardEuler,
    /// L-stable SDIRK2 (adaptive or fixed).
    Sdirk2,
    /// Rosenbrock ROS34PW2 (adaptive or fixed).
    Rosenbrock,
    /// Radau IIA order 5 (adaptive or fixed).
    Radau5,
    /// Semi-implicit Euler (fixed step): velocities, then the positions
    /// ([`crate::System::positions`]) from the new velocities.
    SemiImplicitEuler,
}

impl Method {
    /// Every method, in the order the CLI lists them.
    pub const ALL: [Method; 8] = [
        Method::Euler,
        Method::Rk4,
        Method::Dopri5,
        Method::BackwardEuler,
        Method::Sdirk2,
        Method::Rosenbrock,
        Method::Radau5,
        Method::SemiImplicitEuler,
    ];

    /// The method's name as users spell it (`backward-euler`).
    pub const fn name(self) -> &'static str {
        match self {
            Method::Euler => "euler",
            Method::Rk4 => "rk4",
            Method::Dopri5 => "dopri5",
            Method::BackwardEuler => "backward-euler",
            Method::Sdirk2 => "sdirk2",
            Method::Rosenbrock => "rosenbrock",
            Method::Radau5 => "radau5",
            Method::SemiImplicitEuler => "semi-implicit-euler",
        }
    }

    /// Whether the method only takes a fixed step (no error control).
    pub const fn needs_step(self) -> bool {
        matches!(
            self,
            Method::Euler | Method::Rk4 | Method::BackwardEuler | Method::SemiImplicitEuler
        )
    }

    /// Whether the method estimates its local error without controlling it (the
    /// fixed-step explicit ones: [`Integrator::worst_local_error`]).
    pub const fn is_monitored(self) -> bool {
        matches!(self, Method::Euler | Method::Rk4)
    }

    /// `(rtol, atol)` when none are given: for the adaptive methods the error to keep
    /// to; for the monitored ones a coarse threshold (a step's estimated error above 1%
    /// of the state plus 1e-3 in its unit). It is meant to catch a step far too large
    /// (an instability that a saturation keeps bounded, an unresolved stiff mode:
    /// estimates of 10³–10⁶ times this), not a small inaccuracy: the single step across
    /// a kink of the road or a torque step of an accurate run stays below it.
    pub const fn default_tolerances(self) -> (f64, f64) {
        if self.is_monitored() {
            (1e-2, 1e-3)
        } else {
            (1e-6, 1e-8)
        }
    }

    /// Whether the method can run with a fixed step.
    pub const fn accepts_step(self) -> bool {
        !matches!(self, Method::Dopri5)
    }

    /// Whether the method solves with a Jacobian (Newton or a Rosenbrock linear solve).
    pub const fn is_implicit(self) -> bool {
        matches!(
            self,
            Method::BackwardEuler | Method::Sdirk2 | Method::Rosenbrock | Method::Radau5
        )
    }

    /// The names of every method, comma-separated (for messages).
    #[cfg(feature = "std")]
    pub fn names() -> String {
        Method::ALL.map(Method::name).join(", ")
    }
}

impl fmt::Display for Method {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// A method name that is not one of [`Method::ALL`].
#[cfg(feature = "std")]
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct UnknownMethod(pub String);

#[cfg(feature = "std")]
impl fmt::Display for UnknownMethod {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "unknown integrator `{}`; valid: {}",
            self.0,
            Method::names()
        )
    }
}

#[cfg(feature = "std")]
impl core::error::Error for UnknownMethod {}

#[cfg(feature = "std")]
impl FromStr for Method {
    type Err = UnknownMethod;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Method::ALL
            .into_iter()
            .find(|m| m.name() == s)
            .ok_or_else(|| UnknownMethod(s.to_string()))
    }
}

/// How to build an integrator: the method, a fixed step or tolerances, and where the
/// implicit methods get their Jacobian.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MethodSpec {
    /// The method.
    pub method: Method,
    /// Fixed step \[s\]: required by euler, rk4, backward-euler; makes sdirk2, rosenbrock
    /// and radau5 fixed-step; not accepted by dopri5.
    pub dt: Option<f64>,
    /// Relative tolerance of the adaptive methods, and of the local-error monitor of
    /// the fixed-step explicit ones ([`Integrator::worst_local_error`]).
    pub rtol: f64,
    /// Absolute tolerance, likewise.
    pub atol: f64,
    /// Jacobian source of the implicit methods.
    pub jacobian: JacobianSource,
}

/// Why a [`MethodSpec`] cannot be built. Messages say what is wrong, not which flag or
/// key to change: callers add that.
#[derive(Clone, Debug, PartialEq)]
pub enum SpecError {
    /// The step is not a positive finite number.
    BadStep(f64),
    /// An adaptive-only method was given a step.
    AdaptiveOnly(Method),
    /// A fixed-step method was given no step.
    NeedsStep(Method),
    /// The method has no ensemble form (an ensemble runs euler, rk4, dopri5 and
    /// rosenbrock).
    NoEnsemble(Method),
    /// A tolerance is not positive.
    BadTolerance {
        /// Relative tolerance given.
        rtol: f64,
        /// Absolute tolerance given.
        atol: f64,
    },
}

impl fmt::Display for SpecError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SpecError::BadStep(dt) => {
                write!(f, "the step must be a positive number of seconds, got {dt}")
            }
            SpecError::AdaptiveOnly(m) => {
                write!(f, "`{m}` is adaptive: give tolerances, not a step")
            }
            SpecError::NeedsStep(m) => write!(f, "`{m}` takes a fixed step: give one"),
            SpecError::NoEnsemble(m) => write!(
                f,
                "`{m}` has no ensemble form: lanes run euler, rk4, dopri5 or rosenbrock"
            ),
            SpecError::BadTolerance { rtol, atol } => write!(
                f,
                "tolerances must be positive, got rtol {rtol} and atol {atol}"
            ),
        }
    }
}

impl core::error::Error for SpecError {}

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
    /// Semi-implicit Euler.
    SemiImplicitEuler(SemiImplicitEuler<N>),
}

impl MethodSpec {
    /// Checks the spec without building anything.
    pub fn validate(&self) -> Result<(), SpecError> {
        if let Some(dt) = self.dt {
            if !(dt.is_finite() && dt > 0.0) {
                return Err(SpecError::BadStep(dt));
            }
            if !self.method.accepts_step() {
                return Err(SpecError::AdaptiveOnly(self.method));
            }
        } else if self.method.needs_step() {
            return Err(SpecError::NeedsStep(self.method));
        }
        if !(self.rtol > 0.0 && self.atol > 0.0) {
            return Err(SpecError::BadTolerance {
                rtol: self.rtol,
                atol: self.atol,
            });
        }
        Ok(())
    }
}

impl<const N: usize> AnyIntegrator<N> {
    /// Builds the method `spec` describes (after [`MethodSpec::validate`]).
    pub fn new(spec: &MethodSpec) -> Result<Self, SpecError> {
        spec.validate()?;
        let tol = Tolerances::uniform(spec.rtol, spec.atol);
        let js = spec.jacobian;
        Ok(match (spec.method, spec.dt) {
            (Method::Euler, Some(dt)) => AnyIntegrator::Euler(Euler::new(dt).monitored(tol)),
            (Method::Rk4, Some(dt)) => AnyIntegrator::Rk4(Rk4::with_step(dt).monitored(tol)),
            (Method::BackwardEuler, Some(dt)) => {
                AnyIntegrator::BackwardEuler(BackwardEuler::new(dt, js))
            }
            (Method::Dopri5, _) => AnyIntegrator::Dopri5(Dopri5::new(tol)),
            (Method::Sdirk2, Some(dt)) => AnyIntegrator::Sdirk2(Sdirk2::fixed(dt, js)),
            (Method::Sdirk2, None) => AnyIntegrator::Sdirk2(Sdirk2::new(tol, js)),
            (Method::Rosenbrock, Some(dt)) => AnyIntegrator::Rosenbrock(Rosenbrock::fixed(dt, js)),
            (Method::Rosenbrock, None) => AnyIntegrator::Rosenbrock(Rosenbrock::new(tol, js)),
            (Method::Radau5, Some(dt)) => AnyIntegrator::Radau5(Radau5::fixed(dt, js)),
            (Method::Radau5, None) => AnyIntegrator::Radau5(Radau5::new(tol, js)),
            (Method::SemiImplicitEuler, Some(dt)) => {
                AnyIntegrator::SemiImplicitEuler(SemiImplicitEuler::new(dt))
            }
            (
                m @ (Method::Euler
                | Method::Rk4
                | Method::BackwardEuler
                | Method::SemiImplicitEuler),
                None,
            ) => return Err(SpecError::NeedsStep(m)),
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
            AnyIntegrator::SemiImplicitEuler($i) => $e,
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

    fn input_changed(&mut self) {
        each!(self, i => i.input_changed())
    }

    fn stats(&self) -> Stats {
        each!(self, i => i.stats())
    }

    fn worst_local_error(&self) -> Option<LocalError> {
        each!(self, i => i.worst_local_error())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip() {
        for m in Method::ALL {
            assert_eq!(m.name().parse::<Method>(), Ok(m));
        }
        assert!("radau".parse::<Method>().is_err());
    }
}
