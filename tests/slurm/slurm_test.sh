#!/usr/bin/env bash
# A single-node SLURM on localhost, started inside the test and stopped by PID at its end:
# exports the tiny study as 3 array tasks, submits them, cancels one mid-run and submits it
# again, merges the shards, and checks the merged results are bit-identical to a local
# `regolith run` of the same study, and that merging twice changes nothing.
#   tests/slurm/slurm_test.sh REGOLITH SOURCE_DIR
set -euo pipefail
regolith=$(readlink -f "$1")
src=$(readlink -f "$2")
say() { echo "slurm test: $*"; }
fail() { echo "slurm test: FAILED: $*" >&2; exit 1; }

for c in munged mungekey slurmctld slurmd sbatch squeue scancel; do
  command -v "$c" >/dev/null || fail "$c is missing (scripts/setup installs the Debian packages slurm-wlm and munge)"
done

work=$(mktemp -d /tmp/regolith-slurm.XXXXXX)
chmod 755 "$work"
pids=()
cleanup() {
  # Jobs first: slurmd leaves running steps alone when it stops.
  if [[ -n ${SLURM_CONF:-} ]]; then
    scancel --user="$(id -un)" 2>/dev/null || true
    for _ in $(seq 150); do [[ -z $(squeue -h -o %i 2>/dev/null) ]] && break; sleep 0.2; done
  fi
  for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done
  for p in "${pids[@]}"; do
    for _ in $(seq 50); do kill -0 "$p" 2>/dev/null || break; sleep 0.1; done
    kill -9 "$p" 2>/dev/null || true
  done
  if [[ ${KEEP_SLURM_TEST:-0} == 1 ]]; then echo "slurm test: left $work"; else rm -rf "$work"; fi
}
trap cleanup EXIT

# Two distinct ports nothing listens on (bash's /dev/tcp: a refused connection means free).
free_ports() {
  local found=() p
  while [[ ${#found[@]} -lt 2 ]]; do
    p=$((20000 + RANDOM % 40000))
    [[ " ${found[*]:-} " == *" $p "* ]] && continue
    (exec 3<>"/dev/tcp/127.0.0.1/$p") 2>/dev/null || found+=("$p")
  done
  echo "${found[@]}"
}
read -r ctld_port d_port < <(free_ports)

# munge, with its own key and socket, as user munge when we are root.
mkdir -p "$work/munge"
chmod 755 "$work/munge"  # the socket's folder must be searchable by every user
mungekey --create --keyfile="$work/munge/munge.key" >/dev/null
as_munge=()
if [[ $(id -u) -eq 0 ]]; then
  chown -R munge:munge "$work/munge"
  as_munge=(runuser -u munge --)
fi
chmod 600 "$work/munge/munge.key"
"${as_munge[@]}" munged -F --key-file="$work/munge/munge.key" --socket="$work/munge/socket" \
  --pid-file="$work/munge/munged.pid" --log-file="$work/munge/munged.log" --seed-file="$work/munge/seed" \
  >"$work/munged.out" 2>&1 &
pids+=($!)
for _ in $(seq 100); do [[ -S $work/munge/socket ]] && break; sleep 0.05; done
[[ -S $work/munge/socket ]] || fail "munged did not start: $(cat "$work/munge/munged.log" 2>/dev/null)"

# slurmctld and slurmd on free ports, this machine's cores and most of its memory.
user=$(id -un)
mem_mb=$(awk '/MemTotal/ { printf "%d", $2 / 1024 * 0.8 }' /proc/meminfo)
mkdir -p "$work/ctld" "$work/d"
cat >"$work/slurm.conf" <<EOF
ClusterName=regolith-test
SlurmctldHost=localhost
SlurmctldPort=$ctld_port
SlurmdPort=$d_port
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$work/munge/socket
SlurmUser=$user
SlurmdUser=$user
StateSaveLocation=$work/ctld
SlurmdSpoolDir=$work/d
SlurmctldPidFile=$work/ctld.pid
SlurmdPidFile=$work/d.pid
SlurmctldLogFile=$work/ctld.log
SlurmdLogFile=$work/d.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core_Memory
SchedulerParameters=sched_min_interval=0,batch_sched_delay=0
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
MpiDefault=none
ReturnToService=2
KillWait=30
NodeName=regolith-node NodeAddr=127.0.0.1 CPUs=$(nproc) RealMemory=$mem_mb State=UNKNOWN
PartitionName=test Nodes=regolith-node Default=YES MaxTime=INFINITE State=UP
EOF
export SLURM_CONF=$work/slurm.conf
slurmctld -D -f "$SLURM_CONF" >"$work/ctld.out" 2>&1 &
pids+=($!)
slurmd -D -N regolith-node -f "$SLURM_CONF" >"$work/d.out" 2>&1 &
pids+=($!)
for _ in $(seq 200); do sinfo -h -o %T 2>/dev/null | grep -q idle && break; sleep 0.1; done
sinfo -h -o %T 2>/dev/null | grep -q idle ||
  fail "the SLURM node did not come up: $(tail -5 "$work/ctld.log" "$work/d.log" "$work/ctld.out" "$work/d.out" 2>/dev/null)"
say "SLURM up ($(sinfo -h -o '%N %c CPUs %T'))"

# The reference: the same study run locally.
cd "$work"
"$regolith" study add "$src/studies/tiny.toml" --db local.db >/dev/null
"$regolith" run --db local.db --log-s 600 2>/dev/null
"$regolith" study add "$src/studies/tiny.toml" --db main.db >/dev/null
"$regolith" export slurm tiny --db main.db --out "$work/exp" --tasks 3 --max-running 2 --cpus-per-task 1 \
  --mem-per-cpu 500 --time 00:20:00 --checkpoint-s 2 >/dev/null
[[ -f $work/exp/submit.sbatch && -f $work/exp/manifest && -f $work/exp/README.txt ]] || fail "export wrote no script"

wait_array() {  # until no task of the array is queued or running
  local id=$1
  for _ in $(seq 1500); do
    [[ -z $(squeue -h -j "$id" -o %i 2>/dev/null) ]] && return 0
    sleep 0.2
  done
  fail "array $id still in the queue after 5 min: $(squeue -j "$id")"
}
checkpointed_in() {  # running jobs of a shard with a checkpoint and most of the job still ahead
  [[ -f $1 ]] || { echo 0; return; }
  "$regolith" query --db "$1" --format csv \
    "SELECT count(*) FROM checkpoints c JOIN jobs j ON j.id = c.job_id WHERE j.status = 'running' AND c.progress < 0.6" \
    2>/dev/null | tail -1 || echo 0
}

array=$(sbatch --parsable "$work/exp/submit.sbatch")
array=${array%%;*}
say "submitted array $array"
# Cancel task 2 while it is inside a job (checkpoints every 2 s: the first one says it is).
shard2=$work/exp/shards/task-2.db
for _ in $(seq 1500); do [[ $(checkpointed_in "$shard2") -ge 1 ]] && break; sleep 0.1; done
[[ $(checkpointed_in "$shard2") -ge 1 ]] || fail "task 2 never checkpointed a job: $(cat "$work/exp/logs/task-2.out" 2>/dev/null)"
scancel "${array}_2"
say "cancelled task 2 inside a job"
wait_array "$array"

"$regolith" merge main.db "$work"/exp/shards/task-*.db >"$work/merge1.txt" || fail "first merge: $(cat "$work/merge1.txt")"
pending=$("$regolith" query --db main.db --format csv "SELECT count(*) FROM jobs WHERE status != 'done'" | tail -1)
[[ $pending -ge 1 ]] || fail "task 2 was cancelled but every job is done (it finished before the cancel)"
say "after the cancel: $pending job(s) not merged"

array2=$(sbatch --parsable --array=2 "$work/exp/submit.sbatch")
array2=${array2%%;*}
wait_array "$array2"
"$regolith" merge main.db "$work"/exp/shards/task-*.db >"$work/merge2.txt" || fail "second merge: $(cat "$work/merge2.txt")"
pending=$("$regolith" query --db main.db --format csv "SELECT count(*) FROM jobs WHERE status != 'done'" | tail -1)
[[ $pending -eq 0 ]] || fail "$pending job(s) still not done after the resubmission: $(cat "$work/merge2.txt")"
resumed=$("$regolith" query --db "$shard2" --format csv "SELECT sum(resumes) FROM jobs" | tail -1)
[[ $resumed -ge 1 ]] || fail "task 2's resubmission did not resume from a checkpoint"
say "resubmitted task 2 resumed $resumed job(s) from their checkpoints; merge complete"

# Bit-identical to the local run: every results column but the run facts, the series, the snapshots.
cols=$("$regolith" query --db main.db --format csv "SELECT * FROM results LIMIT 1" | head -1 | tr ',' '\n' |
  grep -v -x -E 'job_id|wall_seconds|bed_seconds|element_steps_per_s|memory_bytes' | sed 's/^/r./' | paste -sd, -)
dump() {
  "$regolith" query --db "$1" --format csv "SELECT j.identity, $cols FROM results r JOIN jobs j ON j.id = r.job_id ORDER BY j.identity"
  "$regolith" query --db "$1" --format csv "SELECT j.identity, s.* FROM series s JOIN jobs j ON j.id = s.job_id ORDER BY j.identity, s.idx" | cut -d, -f1,3-
  "$regolith" query --db "$1" --format csv \
    "SELECT j.identity, s.idx, s.t_s, s.wheel_x_m, s.wheel_y_m, s.wheel_angle_rad, s.elements, s.contacts, hex(s.element_data), hex(s.contact_data), hex(s.element_body), hex(s.contact_pairs) FROM snapshots s JOIN jobs j ON j.id = s.job_id ORDER BY j.identity, s.idx"
}
dump local.db >"$work/local.csv"
dump main.db >"$work/merged.csv"
[[ $(wc -l <"$work/local.csv") -gt 10 ]] || fail "the local run stored almost nothing"
cmp -s "$work/local.csv" "$work/merged.csv" || fail "merged results differ from the local run: $(diff "$work/local.csv" "$work/merged.csv" | head -5)"
say "merged results are bit-identical to the local run ($(wc -l <"$work/local.csv") rows compared)"

# Merging again changes nothing.
state() { "$regolith" query --db main.db --format csv "SELECT * FROM jobs ORDER BY id"; "$regolith" query --db main.db --format csv "SELECT * FROM shard_merges ORDER BY task"; }
state >"$work/before.csv"
"$regolith" merge main.db "$work"/exp/shards/task-*.db >"$work/merge3.txt"
state >"$work/after.csv"
cmp -s "$work/before.csv" "$work/after.csv" || fail "a second merge changed the store"
[[ $(grep -c "nothing changed" "$work/merge3.txt") -eq 3 ]] || fail "a second merge reported changes: $(cat "$work/merge3.txt")"
"$regolith" status --db main.db --study tiny | grep -q "task 2 merged 2/2" || fail "status does not show task 2 merged"
say "merging again changed nothing; status shows every task merged"
say "passed"
