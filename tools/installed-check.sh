#!/usr/bin/env bash
# symdyn as a user has it: installed into a temporary root (`cargo install`), run from an
# empty folder outside the source tree, on specs of the user's own that this script
# writes: `run`, `linearize` and `simulate --model` of the binary, and
# `symdyn.Model.from_spec` of the Python package (PYTHON, already installed with pip).
# No source tree and no cargo in what runs: PATH holds the installed binary only.
set -euo pipefail
ROOT="$(cd "$(dirname "$0")/.." && pwd)"
PYTHON="${PYTHON:-python3}"
INSTALL="$(mktemp -d)"
WORK="$(mktemp -d)"
trap 'rm -rf "$INSTALL" "$WORK"' EXIT
# The dev profile and the checkout's target folder: the build CI already has.
cargo install --quiet --locked --debug --path "$ROOT" --root "$INSTALL" --target-dir "$ROOT/target"
cd "$WORK"
BIN="$INSTALL/bin/symdyn"
cat > pendulum.model <<'SPEC'
/// A damped pendulum, as a user writes it.
model pendulum {
    param g = 9.81 in (0, inf);
    param l = 0.5 in (0, inf);
    param c = 0.2 in [0, inf);
    input tau;
    state theta = 0.3;
    state omega = 0.0;
    der theta = omega;
    der omega = tau - g / l * theta.sin() - c * omega;
    output height = l * (1.0 - theta.cos());
}
SPEC
env -i PATH=/usr/bin:/bin "$BIN" run pendulum.model --integrator dopri5 --t-end 5 | tee run.txt
grep -q '^theta = ' run.txt
env -i PATH=/usr/bin:/bin "$BIN" linearize pendulum.model --format json > lin.json
"$PYTHON" - <<'PY'
import json
a = json.load(open("lin.json"))["A"]
# d omega/dt by theta at theta = 0.3: -g/l cos(0.3).
import math
assert a[0] == [0.0, 1.0], a
assert abs(a[1][0] + 9.81 / 0.5 * math.cos(0.3)) < 1e-12 and a[1][1] == -0.2, a
PY
# The car, copied out of the checkout and edited: a heavier body.
mkdir -p car && cp -r "$ROOT/model-spec/vehicle" "$ROOT/model-spec/tyres" car/
sed -i 's/param m_s = 1400.0 \[kg\]/param m_s = 1550.0 [kg]/' car/vehicle/vehicle14.body
env -i PATH=/usr/bin:/bin "$BIN" simulate dlc80 --no-plots --out out --model car/vehicle/vehicle14_magic_formula.model | tee sim.txt
grep -q 'gates_passed' sim.txt && test -s out/dlc80.csv
# A spec error: the located diagnostics, exit status 1, nothing written.
sed 's/- c \* omega/- cc * omega/' pendulum.model > bad.model
if env -i PATH=/usr/bin:/bin "$BIN" run bad.model --t-end 1 --integrator dopri5 2> err.txt; then
  echo "a bad spec ran"; exit 1
fi
grep -q 'bad.model:10:' err.txt
"$PYTHON" - <<'PY'
import numpy as np, symdyn
m = symdyn.Model.from_spec("pendulum.model")
dx = m.rhs(np.array([0.3, 0.0]), np.array([0.0]))
assert dx[1] == -9.81 / 0.5 * np.sin(0.3) or abs(dx[1] + 9.81 / 0.5 * np.sin(0.3)) < 1e-14, dx
r = m.simulate(1.0, integrator="rk4", dt=1e-3)
assert r["x"].shape[1] == 2
try:
    symdyn.Model.from_spec("bad.model")
except ValueError as e:
    assert "bad.model:10:" in str(e), e
else:
    raise AssertionError("a bad spec compiled")
print("from_spec: ok")
PY
echo "installed symdyn: run, linearize, simulate --model and Python from_spec of the user's specs: ok"
