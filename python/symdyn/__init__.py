"""symdyn from Python: the generated models of model-spec/, simulations, the 14-DOF car's
scenarios, and sweeps on one machine, on Dask, or as job-array shards.

Every number comes from the compiled symdyn library (``symdyn._native``): ``Model.rhs``
is the generated Rust function, ``simulate_scenario`` is ``symdyn simulate``, and a sweep
row is the row ``symdyn sweep`` writes, to the bit.

>>> import symdyn
>>> m = symdyn.Model("quarter_car")
>>> m.rhs(m.x0, [0.05]).shape
(4,)
"""

from __future__ import annotations

import csv
import io
import math
import warnings as _warnings
from typing import Any, Callable, Dict, Iterable, Iterator, List, Mapping, Optional, Sequence, Tuple, Union

import numpy as np

from . import _native
from ._native import Model, models, scenarios

__all__ = [
    "Model",
    "models",
    "scenarios",
    "simulate_scenario",
    "ScenarioRun",
    "sweep",
    "sweep_cases",
    "read_tir",
    "commonroad_init",
    "tyre_params",
    "fit",
]


def fit(
    config: str,
    data: Optional[str] = None,
    fit_windows: Optional[Sequence[str]] = None,
    validate_windows: Optional[Sequence[str]] = None,
    set: Optional[Mapping[str, float]] = None,
    jacobian: str = "sensitivities",
    out: Optional[str] = None,
) -> Dict[str, Any]:
    """``symdyn fit CONFIG.toml`` from Python: a weighted least-squares fit of the
    config's ``[fit] params`` on its fit windows (or ``fit_windows``, ``"A:B"`` in
    seconds) by Levenberg–Marquardt on the model's exact forward sensitivities, checked
    on the validation windows. Returns what ``fit.json`` holds (``params``, ``sigma``,
    ``correlation``, ``fit``, ``validation``, ``iterations``, ...), and writes it to
    ``out/fit.json`` when ``out`` is given. A bad config raises ValueError naming the
    key."""
    import json

    text = _native.fit(
        str(config),
        None if data is None else str(data),
        None if fit_windows is None else list(fit_windows),
        None if validate_windows is None else list(validate_windows),
        None if set is None else [(k, float(v)) for k, v in set.items()],
        jacobian,
        None if out is None else str(out),
    )
    return json.loads(text)

def read_tir(path: str, prefix: str = "tyre_f_") -> Tuple[Dict[str, float], List[str]]:
    """The coefficients of a tyre property file (.tir: MF 5.2, 6.1, 6.2, PAC2002) as
    parameters ``{prefix + KEY: value}`` of the spec's Magic Formula set, and the reader's
    warnings. ``tyre_f_``/``tyre_r_`` fill the axles of ``vehicle14_tir``, ``tyre_`` the
    evaluator ``mf_tyre_eval``. A malformed or physically invalid file raises ValueError
    naming the line and the key."""
    params, warnings = _native.read_tir(str(path), prefix)
    return dict(params), list(warnings)


def commonroad_init(
    model: str,
    state: Sequence[float],
    alpha: Optional[float] = None,
    vehicle: Optional[int] = None,
    params: Optional[Mapping[str, float]] = None,
) -> np.ndarray:
    """CommonRoad's ``init_<model>``: the full initial state of ``commonroad_<model>``
    (``ks``, ``kst``, ``st``, ``std``, ``mb``) from its short state ``[x, y, delta, v, psi]``
    (KS, KST) or ``[x, y, delta, v, psi, psi_dot, beta]`` (ST, STD, MB), ``alpha`` the
    trailer's hitch angle (KST). ``vehicle`` (1-3, 4 for KST) takes CommonRoad's parameter
    set, ``params`` overrides by name. A wrong length or name raises ValueError."""
    x = _native.commonroad_init(
        model,
        [float(v) for v in state],
        None if alpha is None else float(alpha),
        vehicle,
        None if params is None else [(k, float(v)) for k, v in params.items()],
    )
    return np.asarray(x)


def tyre_params(model: "Model", files: Mapping[str, str], params: Optional[Sequence[float]] = None) -> np.ndarray:
    """``model``'s parameter vector (its defaults, or ``params``) with the records named
    by ``files`` (``{"tyre_f": "front.tir", "tyre_r": "rear.tir"}``) filled from .tir
    files."""
    p = np.array(model.default_params() if params is None else params, dtype=float)
    names = list(model.param_names)
    for record, path in files.items():
        coeffs, _ = read_tir(path, record + "_")
        missing = [k for k in coeffs if k not in names]
        if len(missing) == len(coeffs):
            raise ValueError(f"model `{model.name}` has no parameter record `{record}`")
        for k, v in coeffs.items():
            p[names.index(k)] = v
    return p


try:  # pandas is optional: DataFrames when it is there, dicts of arrays otherwise.
    import pandas as _pd
except ImportError:  # pragma: no cover - exercised where pandas is absent
    _pd = None


def _frame(columns: Dict[str, Any], frame: Optional[bool]):
    if frame is None:
        frame = _pd is not None
    if frame:
        if _pd is None:
            raise ImportError("frame=True needs pandas (pip install pandas)")
        return _pd.DataFrame(columns)
    return columns


class ScenarioRun:
    """One run of a scenario: ``trace`` (the CSV of ``symdyn simulate`` as columns),
    ``summary`` (metric name -> value), ``units`` (metric name -> unit) and ``text`` (the
    summary ``symdyn simulate`` prints) and ``warnings`` (what the readers of the
    scenario's files, its .tir tyres, warned about; also issued as ``UserWarning``).
    Unpacks as ``trace, summary``."""

    def __init__(
        self,
        trace,
        summary: Dict[str, float],
        units: Dict[str, str],
        text: str,
        warnings: Optional[List[str]] = None,
    ):
        self.trace = trace
        self.summary = summary
        self.units = units
        self.text = text
        self.warnings = list(warnings or [])

    def __iter__(self) -> Iterator[Any]:
        return iter((self.trace, self.summary))

    def __repr__(self) -> str:
        return self.text


def simulate_scenario(
    scenario: str = "dlc80",
    variant: Optional[str] = None,
    overrides: Optional[Mapping[str, Any]] = None,
    arc: Optional[bool] = None,
    integrator: Optional[str] = None,
    dt: Optional[float] = None,
    frame: Optional[bool] = None,
) -> ScenarioRun:
    """Runs an embedded scenario (``symdyn.scenarios()``) or a scenario TOML file on the
    14-DOF car, as ``symdyn simulate`` does.

    ``overrides`` are scenario keys (dotted for tables, a bare vehicle parameter for
    ``params.NAME``), e.g. ``{"speed_kmh": 60, "steer.angle_deg": 90}``. A bad key raises
    ``ValueError`` with the CLI's message. The trace has the CSV's columns (``"t [s]"``,
    every state, input and output with its unit): a pandas DataFrame when pandas is
    installed (``frame=False``: a dict of numpy arrays, views of one array).
    """
    columns, data, metrics, text, notes = _native.simulate_scenario(
        scenario,
        variant=variant,
        overrides=dict(overrides) if overrides else None,
        arc=arc,
        integrator=integrator,
        dt=dt,
    )
    trace = _frame({c: data[:, i] for i, c in enumerate(columns)}, frame)
    summary = {k: v for k, (v, _u) in metrics.items()}
    units = {k: u for k, (_v, u) in metrics.items()}
    for w in notes:
        _warnings.warn(w, UserWarning, stacklevel=2)
    return ScenarioRun(trace, summary, units, text, notes)


GridSpec = Union[Mapping[str, Iterable[float]], Sequence[Tuple[str, Iterable[float]]]]


def _axes(grid: GridSpec) -> List[Tuple[str, List[float]]]:
    items = grid.items() if isinstance(grid, Mapping) else grid
    axes = []
    for key, values in items:
        vs = [float(v) for v in np.asarray(values, dtype=float).ravel()]
        axes.append((str(key), vs))
    return axes


def sweep_cases(grid: GridSpec) -> List[Dict[str, float]]:
    """The case list of a grid ``{key: values}``: the cartesian product, the first key
    slowest, the same list ``symdyn sweep`` (and each of its shards) runs."""
    return [dict(c) for c in _native.sweep_cases(_axes(grid))]


def _run_block(args):
    """One Dask task: cases ``first..end`` in the worker's native library (all its
    cores), returned as CSV text."""
    scenario, axes, first, end, variant, overrides = args
    return (first, end, _native.sweep_run(scenario, axes, first, end, variant=variant, overrides=overrides))


def _parse(text: str, n_axes: int) -> Dict[str, Any]:
    rows = list(csv.reader(io.StringIO(text)))
    header, body = rows[0], rows[1:]
    out: Dict[str, Any] = {}
    for j, name in enumerate(header):
        cells = [r[j] for r in body]
        if name == "error":
            out[name] = cells
        elif name == "case":
            out[name] = np.array([int(c) for c in cells], dtype=np.int64)
        else:
            out[name] = np.array([float(c) if c != "" else math.nan for c in cells])
    return out


def sweep(
    scenario: str,
    grid: GridSpec,
    client: Any = None,
    variant: Optional[str] = None,
    overrides: Optional[Mapping[str, Any]] = None,
    batch_size: Optional[int] = None,
    out: Optional[str] = None,
    frame: Optional[bool] = None,
):
    """Runs ``scenario`` over every case of ``grid`` (``{key: values}``, the cartesian
    product) and returns one summary row per case: the columns of ``symdyn sweep``'s CSV
    (``case``, the keys, the metrics with their units, ``error``), as a DataFrame when
    pandas is installed.

    Without ``client`` the cases run here, in parallel on every core. With a
    ``dask.distributed.Client`` they are split into consecutive batches (``batch_size``
    cases; default: four batches per worker) mapped over the cluster, each task running
    its batch natively on its worker; the rows are the same either way. ``out``: also
    write the CSV, byte for byte what ``symdyn sweep`` writes (wall-time columns aside).
    """
    axes = _axes(grid)
    ov = dict(overrides) if overrides else None
    # Fails here, with the CLI's message, before anything is sent to a cluster.
    _native.sweep_check(scenario, axes, variant=variant, overrides=ov)
    n = int(np.prod([len(v) for _, v in axes]))
    if client is None:
        text = _native.sweep_run(scenario, axes, 0, n, variant=variant, overrides=ov)
    else:
        if batch_size is None:
            workers = max(1, len(client.scheduler_info().get("workers", {})))
            batch_size = max(1, math.ceil(n / (4 * workers)))
        if batch_size < 1:
            raise ValueError(f"batch_size must be at least 1, got {batch_size}")
        blocks = [
            (scenario, axes, first, min(first + batch_size, n), variant, ov)
            for first in range(0, n, batch_size)
        ]
        futures = client.map(_run_block, blocks, pure=False)
        parts = sorted(client.gather(futures))
        text = _native.sweep_join(len(axes), parts)
    if out is not None:
        with open(out, "w", newline="") as f:
            f.write(text)
    return _frame(_parse(text, len(axes)), frame)
