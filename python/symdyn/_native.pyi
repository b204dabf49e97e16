"""Type stubs of the compiled half of symdyn (PyO3)."""

from typing import Any, Callable, Dict, List, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

ArrayLike = Union[npt.ArrayLike, np.ndarray]
Inputs = Union[None, Sequence[float], Callable[[float, np.ndarray], Sequence[float]]]

def models() -> List[str]:
    """The names of the generated models of model-spec/."""

def scenarios() -> List[str]:
    """The names of the embedded scenarios of the 14-DOF car."""

class Model:
    """A generated model of model-spec/, by name (``symdyn.models()``)."""

    def __init__(self, name: str) -> None:
        """Raises ValueError for an unknown name, listing the valid ones."""
    @staticmethod
    def from_spec(path: str, name: Optional[str] = None) -> "Model":
        """A spec file compiled now (in-process, Cranelift): every method of
        ``Model(name)`` but ``simulate_batch``. ``name`` checks which model the file
        holds. A spec with errors raises ValueError with its file:line:col diagnostics."""
    @property
    def name(self) -> str: ...
    @property
    def spec(self) -> str:
        """The spec file, relative to model-spec/."""
    @property
    def state_names(self) -> List[str]: ...
    @property
    def input_names(self) -> List[str]: ...
    @property
    def param_names(self) -> List[str]: ...
    @property
    def output_names(self) -> List[str]: ...
    @property
    def state_units(self) -> List[str]: ...
    @property
    def input_units(self) -> List[str]: ...
    @property
    def param_units(self) -> List[str]: ...
    @property
    def output_units(self) -> List[str]: ...
    @property
    def x0(self) -> np.ndarray:
        """The spec's initial state, shape (n,)."""
    @property
    def jac_pattern(self) -> List[Tuple[int, int]]:
        """Structural non-zeros (row, column) of the state Jacobian."""
    def default_params(self) -> np.ndarray:
        """The spec's default parameters, shape (n_params,), in the order of param_names."""
    def validate_params(self, p: ArrayLike) -> None:
        """Raises ValueError naming the first parameter outside its spec bounds."""
    def rhs(self, x: ArrayLike, u: Optional[ArrayLike] = None, p: Optional[ArrayLike] = None, t: float = 0.0) -> np.ndarray:
        """dx/dt. x: (n,) or (k, n); u: (m,) or (k, m), default zeros; p: (n_params,) or
        (k, n_params), default the spec's. Returns (n,) or (k, n). The GIL is released;
        batches of 256 and more run on all cores."""
    def jacobian(self, x: ArrayLike, u: Optional[ArrayLike] = None, p: Optional[ArrayLike] = None, t: float = 0.0) -> np.ndarray:
        """∂f/∂x: (n, n) or (k, n, n)."""
    def input_jacobian(self, x: ArrayLike, u: Optional[ArrayLike] = None, p: Optional[ArrayLike] = None, t: float = 0.0) -> np.ndarray:
        """∂f/∂u: (n, m) or (k, n, m)."""
    def outputs(self, x: ArrayLike, u: Optional[ArrayLike] = None, p: Optional[ArrayLike] = None, t: float = 0.0) -> np.ndarray:
        """y: (n_outputs,) or (k, n_outputs)."""
    def output_jacobian(self, x: ArrayLike, u: Optional[ArrayLike] = None, p: Optional[ArrayLike] = None, t: float = 0.0) -> np.ndarray:
        """∂y/∂x: (n_outputs, n) or (k, n_outputs, n)."""
    def param_jacobian(self, x: ArrayLike, u: Optional[ArrayLike] = None, p: Optional[ArrayLike] = None, t: float = 0.0) -> np.ndarray:
        """∂dx/∂p: (n, n_params) or (k, n, n_params)."""
    def output_param_jacobian(self, x: ArrayLike, u: Optional[ArrayLike] = None, p: Optional[ArrayLike] = None, t: float = 0.0) -> np.ndarray:
        """∂y/∂p: (n_outputs, n_params) or (k, n_outputs, n_params)."""
    def simulate(
        self,
        t_end: float,
        x0: Optional[ArrayLike] = None,
        inputs: Inputs = None,
        params: Optional[ArrayLike] = None,
        integrator: str = "rosenbrock",
        dt: Optional[float] = None,
        rtol: Optional[float] = None,
        atol: Optional[float] = None,
        output_dt: Optional[float] = None,
        max_steps: int = 10_000_000,
    ) -> Dict[str, Any]:
        """Integrates from x0 (default the spec's) over [0, t_end] with a runtime
        integrator (euler, rk4, dopri5, backward-euler, sdirk2, rosenbrock, radau5; dt for
        the fixed-step ones). inputs: None (zeros), n_inputs values held constant, or a
        callable f(t, x) -> n_inputs values. Returns {"t": (k,), "x": (k, n), "u": (k, m),
        "y": (k, n_outputs), "stats": {...}} at every accepted step, or on the
        output_dt grid."""
    def simulate_batch(
        self,
        t_end: float,
        x0: Optional[ArrayLike] = None,
        params: Optional[ArrayLike] = None,
        inputs: Optional[ArrayLike] = None,
        integrator: str = "rk4",
        dt: Optional[float] = None,
        rtol: Optional[float] = None,
        atol: Optional[float] = None,
        output_dt: Optional[float] = None,
        max_steps: int = 10_000_000,
    ) -> Dict[str, Any]:
        """Integrates k cases at once, four per call of the generated lane functions:
        x0 (k, n) or (n,), params (k, n_params) or (n_params,), inputs None, (m,) or
        (k, m) held constant; euler and rk4 (dt; each case bit for bit its simulate),
        dopri5 and rosenbrock (one step per block of four, from the worst case).
        Returns {"t": (T,), "x": (k, T, n) (NaN after a case failed), "error": [None or
        message per case], "stats": {...}} on the output_dt grid (default t_end/100)."""

def simulate_scenario(
    scenario: str,
    variant: Optional[str] = None,
    overrides: Optional[Dict[str, Any]] = None,
    arc: Optional[bool] = None,
    integrator: Optional[str] = None,
    dt: Optional[float] = None,
) -> Tuple[List[str], np.ndarray, Dict[str, Tuple[float, str]], str, List[str]]:
    """(columns, rows, {metric: (value, unit)}, printed summary, the file readers'
    warnings) of a scenario run."""

def sweep_cases(axes: List[Tuple[str, List[float]]]) -> List[List[Tuple[str, float]]]: ...
def sweep_check(scenario: str, axes: List[Tuple[str, List[float]]], variant: Optional[str] = None, overrides: Optional[Dict[str, Any]] = None) -> str: ...
def sweep_run(
    scenario: str,
    axes: List[Tuple[str, List[float]]],
    first: int,
    end: int,
    variant: Optional[str] = None,
    overrides: Optional[Dict[str, Any]] = None,
) -> str:
    """The CSV text of cases first..end of a sweep, computed in parallel."""
def sweep_join(n_axes: int, parts: List[Tuple[int, int, str]]) -> str:
    """The CSV of a whole sweep from the CSVs of its consecutive blocks."""

def fit(
    config: str,
    data: Optional[str],
    fit_windows: Optional[List[str]],
    validate_windows: Optional[List[str]],
    set: Optional[List[Tuple[str, float]]],
    jacobian: str,
    out: Optional[str],
) -> str:
    """fit.json's text of ``symdyn fit``."""
    ...
def commonroad_init(
    model: str,
    state: List[float],
    alpha: Optional[float] = None,
    vehicle: Optional[int] = None,
    params: Optional[List[Tuple[str, float]]] = None,
) -> List[float]: ...
def read_tir(path: str, prefix: str = "tyre_f_") -> Tuple[List[Tuple[str, float]], List[str]]:
    """The .tir file's coefficients as ``(prefix + KEY, value)`` pairs, and its warnings."""
    ...
