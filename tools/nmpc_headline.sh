#!/usr/bin/env bash
# The NMPC headline (README): the highest entry speed, at 1 km/h resolution, at which
# each driver clears each ISO 3888 course without a wheel centre outside the cones, on
# the Magic Formula car at mu = 1 and mu = 0.5. Every run is a `symdyn sweep` case.
# Usage: tools/nmpc_headline.sh [OUT_DIR]   (needs `cargo build --release`)
set -euo pipefail
cd "$(dirname "$0")/.."
out="${1:-out/nmpc_headline}"
bin=target/release/symdyn
mkdir -p "$out"
printf '| course | mu | pure pursuit | NMPC |\n|---|---|---|---|\n'
for course in dlc80 iso3888_2; do
  for mu in 1.0 0.5; do
    # Long enough to reach the exit lane at the lowest speed of the grid.
    case "$course:$mu" in
      dlc80:1.0) grid="50:130:81"; dur=14 ;;
      dlc80:0.5) grid="30:110:81"; dur=22 ;;
      iso3888_2:1.0) grid="30:110:81"; dur=12 ;;
      iso3888_2:0.5) grid="20:100:81"; dur=18 ;;
    esac
    row="| $course | $mu |"
    for driver in pure-pursuit nmpc; do
      dir="$out/$course-mu$mu-$driver"
      "$bin" sweep "$course" --driver "$driver" --param "speed_kmh=$grid" \
        --set "params.mu=$mu" --set "duration=$dur" --out "$dir" >/dev/null
      csv=$(ls "$dir"/*_sweep_speed_kmh.csv)
      best=$(python3 - "$csv" <<'PY'
import csv, sys
rows = list(csv.DictReader(open(sys.argv[1])))
ok = [float(r["speed_kmh"]) for r in rows if r["gates_passed [1]"] == "1.0"]
print(f"{max(ok):.0f} km/h" if ok else "none")
PY
)
      row="$row $best |"
    done
    echo "$row"
  done
done
