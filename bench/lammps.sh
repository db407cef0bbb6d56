#!/usr/bin/env bash
# regolith and LAMMPS side by side on the identical bed: regolith builds and settles a bed of
# disks (radius uniform 0.25-1.0 mm), writes it as CSV, and both codes then run it from those
# positions with the same contact law (linear spring-dashpot with Coulomb friction and history,
# walls left, right and below with the same law), the same step and the same number of steps,
# on 1 and 2 cores. LAMMPS is Debian's (apt-get install lammps): pair_style gran/hooke/history,
# fix wall/gran, nve/sphere disc, enforce2d; two cores are two MPI ranks.
#
#   bench/lammps.sh [--elements N | --bed FILE.csv] [--steps S] [--dt DT] [--regolith BIN] [--keep]
#
# --bed runs a bed kept earlier (regolith bench --export-bed FILE.csv; 6 min to build at 100,000
# disks) instead of building one.
#
# Prints one line per code and core count (element-steps per second, neighbour pairs per
# element) and the ratio regolith / LAMMPS. The machines here are noisy: compare ratios from
# one run, not figures across runs.
set -euo pipefail
export LC_ALL=C
src=$(cd "$(dirname "$0")/.." && pwd)
regolith=$src/build/runner/regolith
elements=10000 steps=20000 dt=2.4e-7 keep=0 bed=
kn=5e7 kt_ratio=0.2857142857142857 zeta=0.7 mu=0.18 density=2770 gravity=9.81
while [[ $# -gt 0 ]]; do
  case $1 in
    --elements) elements=$2; shift ;;
    --bed) bed=$2; shift ;;
    --steps) steps=$2; shift ;;
    --dt) dt=$2; shift ;;
    --regolith) regolith=$2; shift ;;
    --keep) keep=1 ;;
    -h|--help) sed -n '2,/^set -euo/p' "$0" | sed '$d; s/^# \{0,1\}//'; exit 0 ;;
    *) echo "lammps.sh: unknown argument '$1' (--help)" >&2; exit 2 ;;
  esac
  shift
done
command -v lmp >/dev/null || { echo "lammps.sh: LAMMPS is missing: apt-get install lammps (Debian's package)" >&2; exit 2; }
[[ -x $regolith ]] || { echo "lammps.sh: no regolith at $regolith (scripts/build)" >&2; exit 2; }
work=$(mktemp -d /tmp/regolith-lammps.XXXXXX)
trap '[[ $keep == 1 ]] && echo "lammps.sh: left $work" || rm -rf "$work"' EXIT

if [[ -n $bed ]]; then
  [[ -r $bed ]] || { echo "lammps.sh: cannot read the bed $bed" >&2; exit 2; }
  cp "$bed" "$work/bed.csv"
  elements=$(awk -F, 'NF >= 3 && $1 + 0 == $1 { n++ } END { print n + 0 }' "$work/bed.csv")
else
  echo "building and settling a bed of $elements disks with regolith..." >&2
  "$regolith" bench --elements "$elements" --shape disk --threads 1 --steps 10 --export-bed "$work/bed.csv" >/dev/null 2>&1
fi

# The LAMMPS data file: the same disks (density as mass per area: set density/disc below), and
# the walls where regolith puts them, at the bed's bounding box.
read -r xlo xhi ylo yhi < <(awk -F, 'NR > 1 {
    if (NR == 2 || $1 - $3 < x0) x0 = $1 - $3; if (NR == 2 || $1 + $3 > x1) x1 = $1 + $3
    if (NR == 2 || $2 - $3 < y0) y0 = $2 - $3; if (NR == 2 || $2 + $3 > y1) y1 = $2 + $3
  } END { printf "%.17g %.17g %.17g %.17g\n", x0, x1, y0, y1 }' "$work/bed.csv")
awk -F, -v x0="$xlo" -v x1="$xhi" -v y0="$ylo" -v y1="$yhi" 'NR > 1 { n++; line[n] = sprintf("%d 1 %.17g 1 %.17g %.17g 0", n, 2 * $3, $1, $2) }
  END {
    printf "regolith bed\n\n%d atoms\n1 atom types\n\n", n
    printf "%.17g %.17g xlo xhi\n%.17g %.17g ylo yhi\n-0.01 0.01 zlo zhi\n\nAtoms # sphere\n\n", x0, x1, y0, y1 + (y1 - y0)
    for (i = 1; i <= n; i++) print line[i]
  }' "$work/bed.csv" >"$work/bed.data"

# LAMMPS's dashpot is m_eff gamma_n v_n: gamma_n set for the damping ratio of two disks of the
# mean radius (regolith sets the ratio on every pair).
gamma_n=$(awk -F, -v k="$kn" -v z="$zeta" -v rho="$density" 'NR > 1 { s += $3; n++ }
  END { r = s / n; m = 3.141592653589793 * r * r * rho; printf "%.6g", 2 * z * sqrt(k / (m / 2)) }' "$work/bed.csv")
kt=$(awk -v k="$kn" -v q="$kt_ratio" 'BEGIN { printf "%.6g", k * q }')
skin=$(awk -F, 'NR > 1 && (min == "" || $3 < min) { min = $3 } END { printf "%.6g", 0.4 * min }' "$work/bed.csv")
cat >"$work/in.bed" <<EOF
units si
dimension 2
atom_style sphere
boundary f f p
newton off
comm_modify vel yes
read_data bed.data
set group all density/disc $density
pair_style gran/hooke/history $kn $kt $gamma_n NULL $mu 1
pair_coeff * *
neighbor $skin bin
neigh_modify delay 0 every 1 check yes
fix integrate all nve/sphere disc
fix flat all enforce2d
fix weight all gravity $gravity vector 0 -1 0
fix sides all wall/gran hooke/history $kn $kt $gamma_n NULL $mu 1 xplane $xlo $xhi
fix floor all wall/gran hooke/history $kn $kt $gamma_n NULL $mu 1 yplane $ylo NULL
timestep $dt
thermo 0
run 10
run $steps
EOF

lammps_rate() {  # np: element-steps/s and neighbour pairs per element from LAMMPS's last run
  local np=$1 log=$work/log.$1
  (cd "$work" && mpirun --allow-run-as-root --oversubscribe -np "$np" lmp -in in.bed -log "$log" -screen none) >/dev/null 2>&1 ||
    { echo "lammps.sh: LAMMPS failed (see $log)" >&2; exit 1; }
  local loop; loop=$(grep '^Loop time of' "$log" | tail -1)
  local seconds; seconds=$(echo "$loop" | awk '{ print $4 }')
  local neigh; neigh=$(grep 'Ave neighs/atom' "$log" | tail -1 | awk '{ print $4 }')
  awk -v n="$elements" -v s="$steps" -v t="$seconds" -v p="$neigh" 'BEGIN { printf "%.4g %.3g %.3g\n", n * s / t, p, t }'
}
regolith_rate() {  # threads: element-steps/s and contacts per element
  local json
  json=$("$regolith" bench --bed "$work/bed.csv" --threads "$1" --steps "$steps" --kn "$kn" --kt-ratio "$kt_ratio" \
    --damping-ratio "$zeta" --mu "$mu" --density "$density" --dt "$dt" --gravity "$gravity" --format json)
  printf "%.4g %.3g\n" "$(echo "$json" | grep -o '"element_steps_per_s":[^,]*' | cut -d: -f2)" \
    "$(echo "$json" | grep -o '"contacts_per_element":[^,]*' | cut -d: -f2)"
}

echo "code      cores  element-steps/s  per element"
for cores in 1 2; do
  read -r l_rate l_pairs _ < <(lammps_rate "$cores")
  read -r r_rate r_contacts < <(regolith_rate "$cores")
  printf "lammps    %5d  %15.4g  %13s (neighbour pairs)\n" "$cores" "$l_rate" "$l_pairs"
  printf "regolith  %5d  %15.4g  %13s (touching contacts)\n" "$cores" "$r_rate" "$r_contacts"
  awk -v a="$r_rate" -v b="$l_rate" -v c="$cores" 'BEGIN { printf "ratio regolith / lammps on %d core%s: %.2f\n", c, (c > 1 ? "s" : ""), a / b }'
done
echo "bed: $elements disks, $steps steps of $dt s, kn $kn N/m, kt/kn $kt_ratio, damping ratio $zeta (LAMMPS gamma_n $gamma_n 1/s), mu $mu"
