#!/usr/bin/env bash
# What leaving out what a scene does not need saves on the default (draft) scene, and what it
# costs in accuracy: each pair is one `regolith wheel` run with and without the saving.
#   bench/model_savings.sh [path/to/regolith] [jobs in parallel]
# Prints one line per run: name, wall seconds (of which building the bed), elements, DP/W, T/(W r), sinkage, bed key.
set -euo pipefail
R=${1:-build/runner/regolith}
P=${2:-2}
cache=$(mktemp -d)
trap 'rm -rf "$cache"' EXIT
run() {  # name, flags...
  local name=$1; shift
  local t0 t1 out
  t0=$(date +%s.%N)
  out=$("$R" wheel --fidelity draft --slip 0.3 --threads 1 --bed-cache "$cache/$name" --format json "$@")
  t1=$(date +%s.%N)
  python3 - "$name" "$t0" "$t1" "$out" <<'PY'
import json, sys
name, t0, t1, out = sys.argv[1], float(sys.argv[2]), float(sys.argv[3]), json.loads(sys.argv[4])
print(f"{name:28s} {t1 - t0:7.1f} s (bed {out['bed_seconds']:5.1f} s)  elements {out['elements']:6d}  DP/W {out['dp_over_w']:+.4f}  "
      f"T/(W r) {out['t_over_wr']:.4f}  sinkage {1e3 * out['sinkage_m']['mean']:.2f} mm  "
      f"DP/W se {out['drawbar_pull_N']['se'] / out['load_N']:.4f}  skipped {out['electrostatics_skipped']}  bed {out['bed_key']}")
PY
}
export -f run
export R cache
{
  echo "moon-charged --gravity 1.63 --charge-scale 1"
  echo "moon-charged-skipped --gravity 1.63 --charge-scale 1 --charge-skip-ratio 1e-3"
  echo "moon-coulomb --gravity 1.63 --charge-scale 1 --coulomb"
  echo "moon-coulomb-skipped --gravity 1.63 --charge-scale 1 --coulomb --charge-skip-ratio 1e-3"
  echo "earth-fitted-bed --gravity 9.81"
  echo "earth-1m-bed --gravity 9.81 --bed-length 1.0"
} | xargs -P "$P" -L 1 bash -c 'run "$@"' _
