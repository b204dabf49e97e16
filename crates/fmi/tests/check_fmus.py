"""Checks symdyn's FMUs with fmpy: validation, ME and CS runs against `symdyn run`, and
fmi2GetDirectionalDerivative against central finite differences of the FMU itself.

Usage: check_fmus.py PLAN.json, where the plan (written by tests/fmu.rs) is
  {"validate": [fmu, ...],
   "runs": [{"fmu", "t_end", "inputs": {name: value}, "start": {name: value},
             "rtol", "reference": {state: value}, "tolerance"}],
   "jacobians": [{"fmu", "start": {name: value}, "inputs": {name: value}}]}
Prints one line per check and a JSON summary line (`summary: {...}`); exits 1 on the
first failure, naming the FMU, the variable and both numbers.
"""

import ctypes
import json
import sys
import time

import numpy as np
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi2 import FMU2Model
from fmpy.validation import validate_fmu


def fail(msg):
    print("FAIL:", msg)
    sys.exit(1)


def check_validation(paths, summary):
    for path in paths:
        problems = validate_fmu(path)
        if problems:
            fail(f"{path}: fmpy.validation: {problems}")
        print(f"valid: {path}")
    summary["validated"] = len(paths)


def check_run(run, summary):
    md = read_model_description(run["fmu"])
    inputs = run["inputs"]
    names = [v.name for v in md.modelVariables if v.causality == "input"]
    signal = None
    if names:
        dtype = [("time", np.float64)] + [(n, np.float64) for n in names]
        row = [inputs.get(n, 0.0) for n in names]
        signal = np.array([tuple([0.0] + row), tuple([run["t_end"]] + row)], dtype=dtype)
    states = list(run["reference"].keys())
    worst = {}
    for kind in ["ModelExchange", "CoSimulation"]:
        t0 = time.perf_counter()
        res = simulate_fmu(
            run["fmu"],
            fmi_type=kind,
            stop_time=run["t_end"],
            relative_tolerance=run["rtol"],
            start_values=run["start"],
            input=signal,
            output=states,
            # CS: fmpy's communication step; ME: the output grid of its CVODE.
            output_interval=run["t_end"] / 200,
        )
        seconds = time.perf_counter() - t0
        last = res[-1]
        if abs(last["time"] - run["t_end"]) > 1e-9 * max(1.0, run["t_end"]):
            fail(f"{run['fmu']} {kind}: stopped at t = {last['time']}")
        err, at = 0.0, None
        for s in states:
            ref = run["reference"][s]
            got = float(last[s])
            scale = max(abs(ref), run.get("floor", 1e-6))
            e = abs(got - ref) / scale
            if not np.isfinite(got) or e > run["tolerance"]:
                fail(
                    f"{run['fmu']} {kind}: {s} = {got!r}, symdyn run {ref!r} "
                    f"(relative {e:.2e} > {run['tolerance']:.0e})"
                )
            if e >= err:
                err, at = e, s
        worst[kind] = err
        print(
            f"agree: {run['name']} {kind}: worst relative difference {err:.2e} in {at} "
            f"({len(states)} states at t = {run['t_end']} s; {seconds * 1e3:.0f} ms in fmpy)"
        )
    summary.setdefault("runs", {})[run["name"]] = worst


def check_jacobian(case, summary):
    path = case["fmu"]
    md = read_model_description(path)
    unzipped = extract(path)
    fmu = FMU2Model(
        guid=md.guid,
        unzipDirectory=unzipped,
        modelIdentifier=md.modelExchange.modelIdentifier,
        instanceName="jacobian",
    )
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    vr = {v.name: v.valueReference for v in md.modelVariables}
    for name, value in list(case["start"].items()) + list(case["inputs"].items()):
        fmu.setReal([vr[name]], [value])
    fmu.exitInitializationMode()
    fmu.enterContinuousTimeMode()

    derivs = [d.variable for d in md.derivatives]
    states = [d.derivative for d in derivs]
    outputs = [o.variable for o in md.outputs]
    inputs = [v for v in md.modelVariables if v.causality == "input"]
    nx = len(derivs)
    unknown = [v.valueReference for v in derivs + outputs]
    x0 = np.array(fmu.getReal([s.valueReference for s in states]))

    def evaluate(x, u):
        fmu.setContinuousStates((ctypes.c_double * nx)(*x), nx)
        if inputs:
            fmu.setReal([v.valueReference for v in inputs], list(u))
        dx = (ctypes.c_double * nx)()
        fmu.getDerivatives(dx, nx)
        y = fmu.getReal([o.valueReference for o in outputs]) if outputs else []
        return np.array(list(dx) + list(y))

    u0 = np.array([case["inputs"].get(v.name, 0.0) for v in inputs])
    worst = 0.0
    knowns = [("x", k, s) for k, s in enumerate(states)] + [("u", k, v) for k, v in enumerate(inputs)]
    columns = []
    for kind, k, var in knowns:
        x, u = x0.copy(), u0.copy()
        evaluate(x, u)
        exact = np.array(fmu.getDirectionalDerivative(unknown, [var.valueReference], [1.0]))
        base = x if kind == "x" else u
        h = 1e-6 * max(1.0, abs(base[k]))
        base[k] += h
        plus = evaluate(x, u)
        base[k] -= 2 * h
        minus = evaluate(x, u)
        base[k] += h
        fd = (plus - minus) / (2 * h)
        columns.append((var.name, exact, fd))
    evaluate(x0, u0)
    # Scale per row: the largest entry of the row (an FD error is relative to it).
    rows = np.max(np.abs(np.array([c[1] for c in columns])), axis=0) if columns else []
    for name, exact, fd in columns:
        for i, (a, b) in enumerate(zip(exact, fd)):
            scale = max(rows[i], 1e-6)
            e = abs(a - b) / scale
            if not np.isfinite(a) or e > case["tolerance"]:
                fail(
                    f"{path}: d({md.modelVariables[unknown[i]].name})/d({name}) = {a!r} by "
                    f"fmi2GetDirectionalDerivative, {b!r} by central differences"
                )
            worst = max(worst, e)
    fmu.terminate()
    fmu.freeInstance()
    print(
        f"jacobian: {md.modelName}: {len(unknown)} x {len(knowns)} directional derivatives "
        f"match central differences (worst {worst:.1e} of the row scale)"
    )
    summary.setdefault("jacobians", {})[md.modelName] = worst


def main():
    with open(sys.argv[1]) as f:
        plan = json.load(f)
    summary = {}
    check_validation(plan["validate"], summary)
    for run in plan["runs"]:
        check_run(run, summary)
    for case in plan["jacobians"]:
        check_jacobian(case, summary)
    print("summary:", json.dumps(summary))


if __name__ == "__main__":
    main()
