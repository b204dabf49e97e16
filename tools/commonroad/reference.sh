#!/bin/sh
# Writes the CommonRoad reference numbers symdyn's tests compare with
# (tests/data/commonroad/) and the parameter files (model-spec/commonroad/params/), from
# commonroad-vehicle-models 3.0.2 installed into a venv of its own. Run from the project
# root: sh tools/commonroad/reference.sh. Nothing of their code is committed: only the
# numbers it computes, with their licence (tests/data/commonroad/LICENSE).
set -eu
venv=${COMMONROAD_VENV:-target/commonroad-venv}
[ -x "$venv/bin/python" ] || python3 -m venv "$venv"
"$venv/bin/pip" install -q commonroad-vehicle-models==3.0.2 numpy scipy
"$venv/bin/python" tools/commonroad/reference.py
