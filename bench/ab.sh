#!/usr/bin/env bash
# Two builds of regolith on the same bed, run alternately: on a machine whose speed drifts from
# minute to minute, interleaved runs compare two builds fairly where back-to-back series do not.
#
#   bench/ab.sh --before BIN --after BIN --bed FILE.csv [--steps S] [--rounds R] [--threads T]
#
# The bed is a CSV of x,y,radius[,body] (regolith bench --export-bed writes one). The contact law
# is bench/lammps.sh's (kn 5e7, kt = 2/7 kn, damping ratio 0.7, mu 0.18, dt 2.4e-7 s). Prints
# each build's element-steps per second, round by round, and the state hash of each: equal
# hashes say the two builds computed the same bits.
set -euo pipefail
export LC_ALL=C
before= after= bed= steps=10000 rounds=3 threads=1
while [[ $# -gt 0 ]]; do
  case $1 in
    --before) before=$2; shift ;;
    --after) after=$2; shift ;;
    --bed) bed=$2; shift ;;
    --steps) steps=$2; shift ;;
    --rounds) rounds=$2; shift ;;
    --threads) threads=$2; shift ;;
    -h|--help) sed -n '2,/^set -euo/p' "$0" | sed '$d; s/^# \{0,1\}//'; exit 0 ;;
    *) echo "ab.sh: unknown argument '$1' (--help)" >&2; exit 2 ;;
  esac
  shift
done
for v in "$before" "$after"; do [[ -x $v ]] || { echo "ab.sh: --before and --after must name regolith binaries (got '$v')" >&2; exit 2; }; done
[[ -f $bed ]] || { echo "ab.sh: --bed '$bed' is not a file (regolith bench --export-bed FILE.csv writes one)" >&2; exit 2; }
declare -A rates hash
for ((r = 1; r <= rounds; ++r)); do
  for name in before after; do
    bin=$before; [[ $name == after ]] && bin=$after
    line=$("$bin" bench --bed "$bed" --threads "$threads" --steps "$steps" --dt 2.4e-7 --kt-ratio 0.2857142857142857 | tail -1)
    rates[$name]+=" $(awk '{print $5}' <<<"$line")"
    hash[$name]=$(awk '{print $NF}' <<<"$line")
  done
done
printf '%-7s %-17s %s\n' build "state hash" "element-steps/s by round"
for name in before after; do printf '%-7s %-17s%s\n' "$name" "${hash[$name]}" "${rates[$name]}"; done
[[ ${hash[before]} == "${hash[after]}" ]] && echo "same bits" || echo "the builds computed different bits"
