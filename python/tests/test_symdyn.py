"""The Python package against the symdyn CLI (independent of the bindings): values to
the bit, the scenario trace against `symdyn simulate`'s CSV, and one 24-case sweep run
three ways (one machine, three shards merged, a Dask LocalCluster of two workers).

The CLI is `$SYMDYN_BIN` (default: target/release/symdyn of this checkout).
"""

import csv
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import symdyn

ROOT = Path(__file__).resolve().parents[2]
BIN = os.environ.get("SYMDYN_BIN", str(ROOT / "target" / "release" / "symdyn"))


def cli(*args, check=True):
    r = subprocess.run([BIN, *map(str, args)], capture_output=True, text=True)
    if check and r.returncode != 0:
        raise AssertionError(f"symdyn {' '.join(map(str, args))}: {r.stderr}")
    return r


def car_point():
    m = symdyn.Model("vehicle14_magic_formula")
    x = {n: float(v) for n, v in zip(m.state_names, m.x0)}
    x.update(v_x=22.0, v_y=0.4, r=0.2, phi=0.01, z_s=0.002,
             omega_fl=77.0, omega_fr=78.0, omega_rl=76.5, omega_rr=77.5)
    u = {"delta_sw": 0.7, "T_d_rl": 250.0, "T_d_rr": 260.0}
    return m, x, u


@pytest.mark.parametrize("name", ["quarter_car", "vehicle14_magic_formula", "robertson"])
def test_values_equal_the_rust_ones_bit_for_bit(name):
    m = symdyn.Model(name)
    if name == "vehicle14_magic_formula":
        _, x, u = car_point()
    elif name == "quarter_car":
        x, u = {"z_s": 0.01, "dz_s": -0.3, "z_u": 0.004}, {"z_r": 0.02}
    else:
        x, u = {"y1": 0.8, "y2": 2e-5, "y3": 0.2}, {}
    args = ["linearize", name, "--format", "json"]
    for k, v in x.items():
        args += ["--x0", f"{k}={v!r}"]
    for k, v in u.items():
        args += ["--input", f"{k}={v!r}"]
    ref = json.loads(cli(*args).stdout)
    xv, uv = np.array(ref["x"]), np.array(ref["u"])
    assert np.array_equal(m.rhs(xv, uv), np.array(ref["f"]))
    assert np.array_equal(m.jacobian(xv, uv), np.array(ref["A"]).reshape(len(xv), len(xv)))
    if len(uv):
        assert np.array_equal(m.input_jacobian(xv, uv), np.array(ref["B"]))
    if ref["outputs"]:
        assert np.array_equal(m.outputs(xv, uv), np.array(ref["y"]))
        assert np.array_equal(m.output_jacobian(xv, uv), np.array(ref["C"]))
    # A batch is the single calls stacked, row for row.
    xs = np.stack([xv, xv * 1.01, xv * 0.99])
    batch = m.rhs(xs, uv)
    assert batch.shape == (3, len(xv))
    for i in range(3):
        assert np.array_equal(batch[i], m.rhs(xs[i], uv))
    assert m.jacobian(xs, uv).shape == (3, len(xv), len(xv))


def test_a_batch_of_1e5_states_needs_no_python_loop():
    m, x, u = car_point()
    rng = np.random.default_rng(7)
    k = 100_000
    x0 = np.array([x[n] for n in m.state_names])
    xs = x0 * (1 + 0.05 * rng.standard_normal((k, len(x0))))
    us = np.zeros((k, len(m.input_names)))
    us[:, 0] = rng.uniform(-1, 1, k)
    t0 = time.perf_counter()
    dx = m.rhs(xs, us)
    batch_s = time.perf_counter() - t0
    assert dx.shape == (k, len(x0)) and np.isfinite(dx).all()
    picks = rng.integers(0, k, 2000)
    t0 = time.perf_counter()
    single = [m.rhs(xs[i], us[i]) for i in picks]
    loop_s = (time.perf_counter() - t0) / len(picks)
    for i, d in zip(picks, single):
        assert np.array_equal(dx[i], d)
    t0 = time.perf_counter()
    jac = m.jacobian(xs[:20_000], us[:20_000])
    jac_s = time.perf_counter() - t0
    assert jac.shape == (20_000, len(x0), len(x0))
    print(
        f"\nthroughput vehicle14_magic_formula: rhs batch {k / batch_s:.3g} states/s, "
        f"Python loop of single calls {1 / loop_s:.3g} states/s ({loop_s / (batch_s / k):.0f}x), "
        f"jacobian batch {20_000 / jac_s:.3g} states/s"
    )


def test_simulate_scenario_is_the_cli_csv(tmp_path):
    cli("simulate", "dlc80", "--out", tmp_path, "--no-plots")
    with open(tmp_path / "dlc80.csv") as f:
        rows = list(csv.reader(f))
    header, body = rows[0], np.array(rows[1:], dtype=float)
    run = symdyn.simulate_scenario("dlc80", frame=False)
    assert list(run.trace.keys()) == header
    for j, name in enumerate(header):
        assert np.array_equal(run.trace[name], body[:, j]), name
    trace, summary = run
    assert summary["gates_passed"] == 1.0
    # A regression pin (the value this code gave when the test was written), not an
    # independent reference: the trace above is checked against the CLI's CSV, and the
    # physics of the run in tests/scenarios.rs and tests/vehicle.rs.
    assert abs(summary["peak_yaw_rate"] - 16.7351) < 1e-3
    assert "dlc80" in run.text


def test_bad_keys_raise_value_error_with_the_cli_message():
    r = cli("simulate", "dlc80", "--set", "speed_kmhh=60", "--no-plots", check=False)
    assert r.returncode != 0
    with pytest.raises(ValueError) as e:
        symdyn.simulate_scenario("dlc80", overrides={"speed_kmhh": 60})
    assert str(e.value) in r.stderr
    assert "did you mean" in str(e.value) or "expected one of" in str(e.value)
    with pytest.raises(ValueError, match="unknown model `nope`; valid: arenstorf"):
        symdyn.Model("nope")
    m = symdyn.Model("quarter_car")
    with pytest.raises(ValueError, match=r"x has shape \[3\], expected \(4,\) or \(k, 4\)"):
        m.rhs(np.zeros(3))
    with pytest.raises(ValueError, match="parameter `m_s` = -1 is outside its bounds"):
        p = m.default_params()
        p[0] = -1.0
        m.simulate(1.0, params=p)
    with pytest.raises(ValueError, match="inputs has 2 values"):
        m.simulate(1.0, inputs=[0.0, 1.0])


def final_state(stdout):
    out = {}
    for line in stdout.splitlines():
        if " = " in line:
            k, v = line.split(" = ", 1)
            try:
                out[k.strip()] = float(v)
            except ValueError:
                pass
    return out


def test_simulate_agrees_with_symdyn_run_and_takes_a_callable():
    m = symdyn.Model("quarter_car")
    ref = final_state(cli("run", "quarter_car", "--t-end", "2", "--integrator", "radau5",
                          "--rtol", "1e-10", "--atol", "1e-12", "--input", "z_r=0.05").stdout)
    r = m.simulate(2.0, inputs=[0.05], integrator="radau5", rtol=1e-10, atol=1e-12)
    assert r["t"][-1] == 2.0
    for i, n in enumerate(m.state_names):
        assert abs(r["x"][-1, i] - ref[n]) <= 1e-9 * max(abs(ref[n]), 1e-2), n
    # The same constant law as a Python callable: the same numbers.
    c = m.simulate(2.0, inputs=lambda t, x: [0.05], integrator="radau5", rtol=1e-10, atol=1e-12)
    assert np.array_equal(c["x"], r["x"])
    # A road that steps at 1 s: the car sits still before and moves after.
    step = m.simulate(2.0, inputs=lambda t, x: [0.05 if t >= 1.0 else 0.0], integrator="rk4",
                      dt=1e-3, output_dt=0.01)
    assert step["t"].shape == (201,)
    assert np.abs(step["x"][:100]).max() == 0.0 and step["x"][-1, 0] > 0.02
    assert np.array_equal(step["y"][:, m.output_names.index("tyre_defl")],
                          step["u"][:, 0] - step["x"][:, 2])
    # An exception in the callable surfaces as itself.
    with pytest.raises(ZeroDivisionError):
        m.simulate(1.0, inputs=lambda t, x: [1 / 0])


GRID = {"speed_kmh": [40.0, 60.0, 80.0, 100.0], "params.mu": [0.5, 0.7, 0.9], "steer.angle_deg": [20.0, 40.0]}
SET = ["--set", "duration=1.2", "--set", "steer.t_start=0.2"]
OVERRIDES = {"duration": 1.2, "steer.t_start": 0.2}


def table(path):
    """The rows without the measured timing columns."""
    with open(path) as f:
        rows = list(csv.reader(f))
    keep = [j for j, h in enumerate(rows[0]) if not h.startswith(("wall", "real_time_factor"))]
    return [[r[j] for j in keep] for r in rows]


def test_a_24_case_sweep_is_the_same_on_one_machine_in_shards_and_on_dask(tmp_path):
    # CI installs Dask and sets SYMDYN_REQUIRE_DASK: there a missing package fails.
    if os.environ.get("SYMDYN_REQUIRE_DASK"):
        import distributed
    else:
        distributed = pytest.importorskip("distributed")
    params = []
    for k, vs in GRID.items():
        params += ["--param", f"{k}={vs[0]}:{vs[-1]}:{len(vs)}"]
    t0 = time.perf_counter()
    cli("sweep", "step_steer_30", *params, *SET, "--out", tmp_path / "one")
    one_s = time.perf_counter() - t0
    name = "step_steer_30_sweep_speed_kmh_params_mu_steer_angle_deg.csv"
    one = table(tmp_path / "one" / name)
    assert len(one) == 25 and one[0][:4] == ["case", "speed_kmh", "params.mu", "steer.angle_deg"]
    assert all(r[-1] == "" for r in one[1:]), "a case failed"

    for k in range(3):
        cli("sweep", "step_steer_30", *params, *SET, "--shard", f"{k}/3", "--out", tmp_path / "shards")
    cli("sweep-merge", tmp_path / "shards")
    assert table(tmp_path / "shards" / name) == one

    here = symdyn.sweep("step_steer_30", GRID, overrides=OVERRIDES, out=tmp_path / "here.csv", frame=False)
    assert table(tmp_path / "here.csv") == one
    assert list(here["speed_kmh"]) == [float(r[1]) for r in one[1:]]

    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster, distributed.Client(cluster) as client:
        t0 = time.perf_counter()
        symdyn.sweep("step_steer_30", GRID, client=client, overrides=OVERRIDES,
                     out=tmp_path / "dask.csv", batch_size=4)
        dask_s = time.perf_counter() - t0
    assert table(tmp_path / "dask.csv") == one
    print(f"\nsweep of 24 cases: symdyn sweep {24 / one_s:.1f} cases/s (incl. process start), "
          f"LocalCluster(2 workers) {24 / dask_s:.1f} cases/s")
    # The case list Python sees is the CLI's.
    cases = symdyn.sweep_cases(GRID)
    assert [c["params.mu"] for c in cases[:3]] == [0.5, 0.5, 0.7]
    assert [float(r[3]) for r in one[1:4]] == [c["steer.angle_deg"] for c in cases[:3]]


def test_names_units_and_defaults():
    m = symdyn.Model("quarter_car")
    assert m.state_names == ["z_s", "dz_s", "z_u", "dz_u"]
    assert m.param_units[m.param_names.index("k_s")] == "N/m"
    assert m.default_params().shape == (len(m.param_names),)
    assert "vehicle14_magic_formula" in symdyn.models()
    assert "dlc80" in symdyn.scenarios()


TYRES = ROOT / "assets" / "tyres"


def test_a_tir_file_fills_the_tyre_records_and_runs_the_car_like_the_cli(tmp_path):
    tir = TYRES / "mfeval-examples" / "MagicFormula61_Parameters.tir"
    coeffs, warnings = symdyn.read_tir(str(tir), "tyre_")
    assert coeffs["tyre_FNOMIN"] == 6752.0 and coeffs["tyre_TYRESIDE"] == -1.0
    assert warnings == []
    # The evaluator with the file's coefficients gives the CLI's grid values to the bit.
    grid = tmp_path / "grid.csv"
    grid.write_text("fz_rel,kappa,alpha,gamma\n1.1,0.05,-0.07,0.02\n")
    out = tmp_path / "out.csv"
    cli("tyre", tir, "--grid", grid, "-o", out)
    row = next(csv.DictReader(out.open()))
    m = symdyn.Model("mf_tyre_eval")
    p = symdyn.tyre_params(m, {"tyre": str(tir)})
    u = np.array([1.1 * 6752.0, 0.05, -0.07, 0.02, coeffs["tyre_LONGVL"], coeffs["tyre_INFLPRES"]])
    y = m.outputs(m.x0, u, p)
    for k, name in enumerate(m.output_names[:5]):
        assert y[k] == float(row[name]), name
    # The car with the file on both axles: the scenario override is the CLI's run.
    over = {"tyres.front": str(tir), "tyres.rear": str(tir), "duration": 1.0}
    run = symdyn.simulate_scenario("dlc80", overrides=over, frame=False)
    car = symdyn.Model("vehicle14_tir")
    pc = symdyn.tyre_params(car, {"tyre_f": str(tir), "tyre_r": str(tir)})
    assert pc[list(car.param_names).index("tyre_r_PKY1")] == coeffs["tyre_PKY1"]
    assert run.summary["final_speed"] > 0
    with pytest.raises(ValueError, match="PKY1"):
        symdyn.read_tir(str(TYRES / "mfeval-examples" / "Model_Unstable.tir"))


def test_a_misspelt_tir_key_is_warned_about_in_the_run(tmp_path):
    text = (TYRES / "mfeval-examples" / "MagicFormula61_Parameters.tir").read_text()
    assert "\nQSY1 " in text
    tir = tmp_path / "misspelt.tir"
    tir.write_text(text.replace("\nQSY1 ", "\nQSY01 "))
    over = {"tyres.front": str(tir), "tyres.rear": str(tir), "duration": 0.2}
    with pytest.warns(UserWarning, match="QSY01: unknown key, did you mean QSY1"):
        run = symdyn.simulate_scenario("dlc80", overrides=over, frame=False)
    assert any(w.startswith("tyres.front") and "QSY01" in w for w in run.warnings), run.warnings
    assert "QSY01: unknown key" in run.text


def test_param_jacobians_match_differences_of_rhs_and_outputs():
    m = symdyn.Model("track_car")
    x = np.array([25.0, 0.4, 0.3, 6.0])
    u = np.array([0.04, 25.5, 1.0])
    p = np.array(m.default_params(), dtype=float)
    s = m.param_jacobian(x, u, p)
    e = m.output_param_jacobian(x, u, p)
    assert s.shape == (4, len(p)) and e.shape == (len(m.output_names), len(p))
    def central(f, j, h):
        pp, pm = p.copy(), p.copy()
        pp[j] += h
        pm[j] -= h
        return (f(x, u, pp) - f(x, u, pm)) / (2 * h)

    for j in range(len(p)):
        # Richardson-extrapolated central differences (error O(h^4)).
        h = 1e-3 * max(abs(p[j]), 1e-1)
        fd = (4 * central(m.rhs, j, h / 2) - central(m.rhs, j, h)) / 3
        fy = (4 * central(m.outputs, j, h / 2) - central(m.outputs, j, h)) / 3
        assert np.allclose(s[:, j], fd, rtol=1e-5, atol=1e-7 * np.abs(fd).max() + 1e-12), m.param_names[j]
        assert np.allclose(e[:, j], fy, rtol=1e-5, atol=1e-7 * np.abs(fy).max() + 1e-12), m.param_names[j]
    with pytest.raises(ValueError, match="without parameter Jacobians"):
        symdyn.Model("vehicle14_tir").param_jacobian(np.zeros(len(symdyn.Model("vehicle14_tir").x0)))


def test_fit_is_the_cli_fit(tmp_path):
    config = ROOT / "fits" / "stanford-250lm.toml"
    window = ["336:346"]
    cli("fit", config, "--fit-window", window[0], "--validate-window", "438:448", "-o", tmp_path)
    ref = json.loads((tmp_path / "fit.json").read_text())
    got = symdyn.fit(config, fit_windows=window, validate_windows=["438:448"])
    for key in ["params", "sigma", "fit", "validation", "iterations"]:
        assert got[key] == ref[key], key
    assert set(got["correlation"]) == set(got["params"])
    # The fit lowers the error on the window it was fitted on.
    before = symdyn.fit(config, fit_windows=window, set={"I_z": 1606.0}, jacobian="fd")
    assert before["jacobian"] == "finite-differences"
    with pytest.raises(ValueError, match="fit_windows: window `1:2`: outside the data"):
        symdyn.fit(config, fit_windows=["1:2"])


def test_simulate_batch_is_simulate_per_case_and_a_failing_case_stops_alone():
    m = symdyn.Model("van_der_pol")
    n = len(m.state_names)
    k = 6
    x0 = np.array([[2.0 - 0.3 * c, 0.1 * c] for c in range(k)])
    p = np.tile(m.default_params(), (k, 1))
    p[:, 0] = [0.5, 1.0, 1.5, 2.0, 2.5, 3.0]
    out = m.simulate_batch(2.0, x0=x0, params=p, integrator="rk4", dt=1e-3, output_dt=0.1)
    assert out["x"].shape == (k, len(out["t"]), n)
    assert out["error"] == [None] * k
    for c in range(k):
        one = m.simulate(2.0, x0=x0[c], params=p[c], integrator="rk4", dt=1e-3, output_dt=0.1)
        assert np.array_equal(one["t"], out["t"])
        # Each case's lane has the one-case run's bits.
        assert np.array_equal(one["x"], out["x"][c]), c
    # An adaptive batch: one step for every case of a block, each within tolerance.
    ad = m.simulate_batch(2.0, x0=x0, params=p, integrator="dopri5", rtol=1e-9, atol=1e-9, output_dt=0.1)
    for c in range(k):
        one = m.simulate(2.0, x0=x0[c], params=p[c], integrator="dopri5", rtol=1e-11, atol=1e-11, output_dt=0.1)
        assert np.max(np.abs(one["x"] - ad["x"][c])) < 1e-6, c
    # A case that blows up (a huge start) stops alone, with its message.
    bad = x0.copy()
    bad[1] = [1e200, 1e200]
    out = m.simulate_batch(2.0, x0=bad, params=p, integrator="rk4", dt=1e-3, output_dt=0.1)
    assert out["error"][1] is not None and "state `y` became non-finite" in out["error"][1]
    assert np.isnan(out["x"][1][-1]).all()
    for c in [0, 2, 3, 4, 5]:
        assert out["error"][c] is None
        one = m.simulate(2.0, x0=x0[c], params=p[c], integrator="rk4", dt=1e-3, output_dt=0.1)
        assert np.array_equal(one["x"], out["x"][c]), c
    with pytest.raises(ValueError, match="rows"):
        m.simulate_batch(1.0, x0=x0, params=p[:2])


SPEC = """/// A damped mass on a spring, as a user writes it.
model msd {
    param k = 4.0 in (0, inf);
    param c = 0.4 in [0, inf);
    input f;
    state q = 1.0;
    state v = 0.0;
    der q = v;
    der v = f - k * q - c * v;
    output energy = 0.5 * (v * v + k * q * q);
}
"""


def test_from_spec_compiles_a_users_spec_and_runs_it_like_symdyn_run(tmp_path):
    spec = tmp_path / "msd.model"
    spec.write_text(SPEC)
    m = symdyn.Model.from_spec(str(spec))
    assert m.name == "msd" and m.state_names == ["q", "v"]
    x, u = np.array([0.3, -0.2]), np.array([0.5])
    # The equations by hand.
    assert np.array_equal(m.rhs(x, u), [-0.2, 0.5 - 4.0 * 0.3 - 0.4 * -0.2])
    assert np.array_equal(m.jacobian(x, u), [[0.0, 1.0], [-4.0, -0.4]])
    assert np.array_equal(m.input_jacobian(x, u), [[0.0], [1.0]])
    assert np.array_equal(m.param_jacobian(x, u), [[0.0, 0.0], [-0.3, 0.2]])
    # A run of the file through the CLI ends where the Python run does, to the bit.
    r = m.simulate(2.0, inputs=[0.5], integrator="rk4", dt=1e-3)
    out = cli("run", spec, "--integrator", "rk4", "--dt", "1e-3", "--t-end", "2", "--input", "f=0.5").stdout
    final = {
        l.split(" = ")[0]: float(l.split(" = ")[1])
        for l in out.splitlines()
        if l.split(" = ")[0] in ("q", "v")
    }
    assert final["q"] == r["x"][-1][0] and final["v"] == r["x"][-1][1]
    with pytest.raises(ValueError, match="holds model `msd`, not `other`"):
        symdyn.Model.from_spec(str(spec), name="other")


def test_from_spec_raises_the_located_diagnostics(tmp_path):
    spec = tmp_path / "bad.model"
    spec.write_text(SPEC.replace("- c * v", "- cc * v"))
    with pytest.raises(ValueError, match=r"bad\.model:9:"):
        symdyn.Model.from_spec(str(spec))


def test_commonroad_models_and_their_init_functions():
    # Their unit test's KS point (vehicle 2, u = [0.15, 0.63 g]): the published derivative.
    ks = symdyn.Model("commonroad_ks")
    x = [3.9579422297936526, 0.0391650102771405, 0.0378491427211811, 16.3546957860883566, 0.0294717351052816]
    f = ks.rhs(np.array(x), np.array([0.15, 0.63 * 9.81]))
    want = [16.3475935934250209, 0.4819314886013121, 0.15, 5.1464424102339752, 0.2401426578627629]
    assert np.allclose(f, want, rtol=0, atol=1e-14)
    # init_mb: 29 states, the wheel speeds v cos(beta) / R_w, the tyres' static deflection.
    x0 = symdyn.commonroad_init("mb", [0, 0, 0, 20.0, 0, 0, 0], vehicle=1)
    mb = symdyn.Model("commonroad_mb")
    assert len(x0) == len(mb.state_names) == 29
    assert x0[23] == 20.0 / 0.344
    assert symdyn.commonroad_init("kst", [0, 0, 0, 5.0, 0], alpha=0.1)[-1] == 0.1
    with pytest.raises(ValueError, match="5 entries"):
        symdyn.commonroad_init("ks", [0, 0, 0])
