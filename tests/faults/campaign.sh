#!/usr/bin/env bash
# The fault campaign: what a store and its runners survive, measured. Each campaign prints one
# figure line, and the run fails if any campaign found a fault.
#
#   kill     kill -9 the runner at random moments and on store writes, restarting each time;
#            then every job is done once, the store passes integrity_check and every result
#            is bit-identical to a clean run's
#   stall    SIGSTOP a runner holding a job; a second runner takes it over after the heartbeat
#            timeout; the first, resumed, drops its copy without writing
#   full     a store capped by `run --max-store-mb` (PRAGMA max_page_count), and, where this
#            user may mount one, a store and a report folder on a full tmpfs: a clear stop,
#            integrity_check ok, earlier results intact, and the work finishes once there is room
#   locked   a write lock held past the busy timeout, a read-only file, a folder that cannot be
#            written: clear errors, readers unaffected, nothing lost
#   hostile  a 100 MB study file, a sweep of 10^7 jobs, quotes, spaces and unicode in paths
#            (study file, store, export, SLURM script, report)
#   skew     stores written by schema 1 and schema 5 releases migrate forward keeping their
#            results; a store of a newer schema is refused without a write
#   fuzz     the libFuzzer targets of the study parser and of query's read-only guard
#
# Usage: tests/faults/campaign.sh [options] [campaign...]     (default: all, in that order)
#   --quick          the CI version: 8 kills, a 2-job study, 5 s per fuzzer
#   --kills N        kills in the kill campaign (default 50)
#   --fuzz-s S       seconds per fuzz target (default 300)
#   --regolith BIN   the executable (default build/runner/regolith)
#   --fuzzers DIR    the clang build holding tests/faults/fuzz/fuzz_* (default build-fuzz; built
#                    with clang++ there when missing)
#   --figures FILE   also write the figure lines to FILE
#   --keep           keep the work folder (its path is printed)
set -euo pipefail
export LC_ALL=C  # join and sort agree on the order of identities
here=$(cd "$(dirname "$0")" && pwd)
src=$(cd "$here/../.." && pwd)
regolith=$src/build/runner/regolith
fuzzers=$src/build-fuzz
quick=0 kills=50 fuzz_s=300 figures="" keep=0
campaigns=()
while [[ $# -gt 0 ]]; do
  case $1 in
    --quick) quick=1 kills=8 fuzz_s=5 ;;
    --kills) kills=$2; shift ;;
    --fuzz-s) fuzz_s=$2; shift ;;
    --regolith) regolith=$2; shift ;;
    --fuzzers) fuzzers=$2; shift ;;
    --figures) figures=$2; shift ;;
    --keep) keep=1 ;;
    -h|--help) sed -n '2,/^set -euo/p' "$0" | sed '$d; s/^# \{0,1\}//'; exit 0 ;;
    kill|stall|full|locked|hostile|skew|fuzz) campaigns+=("$1") ;;
    *) echo "campaign: unknown argument '$1' (campaigns: kill stall full locked hostile skew fuzz; --help)" >&2; exit 2 ;;
  esac
  shift
done
[[ ${#campaigns[@]} -gt 0 ]] || campaigns=(kill stall full locked hostile skew fuzz)
[[ $kills =~ ^[0-9]+$ && $kills -ge 1 ]] || { echo "campaign: --kills must be a whole number >= 1, not '$kills'" >&2; exit 2; }
[[ $fuzz_s =~ ^[0-9]+$ && $fuzz_s -ge 1 ]] || { echo "campaign: --fuzz-s must be a whole number of seconds >= 1, not '$fuzz_s'" >&2; exit 2; }
regolith=$(readlink -f "$regolith")
[[ -x $regolith ]] || { echo "campaign: no regolith executable at $regolith (scripts/build makes it; --regolith names another)" >&2; exit 2; }
command -v sqlite3 >/dev/null || { echo "campaign: the sqlite3 command is missing (scripts/setup installs Debian's sqlite3)" >&2; exit 2; }

work=$(mktemp -d /tmp/regolith-faults.XXXXXX)
chmod 755 "$work"
mounts=()
cleanup() {
  for m in "${mounts[@]}"; do umount "$m" 2>/dev/null || umount -l "$m" 2>/dev/null || true; done
  if [[ $keep == 1 ]]; then echo "campaign: left $work"; else rm -rf "$work"; fi
}
trap cleanup EXIT

faults=0
say() { echo "campaign: $*"; }
figure() {  # one line per campaign: what was done and what held
  echo "FIGURE $*"
  [[ -z $figures ]] || echo "$*" >>"$figures"
}
fault() { echo "campaign: FAULT: $*" >&2; faults=$((faults + 1)); }
check() {  # check DESCRIPTION COMMAND...: counts a fault when the command fails
  local what=$1; shift
  "$@" || fault "$what"
}
q() { "$regolith" query --db "$1" --format csv "$2" | tail -n +2; }
now() { date +%s.%N; }
elapsed() { awk -v a="$1" -v b="$(now)" 'BEGIN { printf "%.1f", b - a }'; }
integrity() { [[ $(q "$1" "PRAGMA integrity_check") == ok ]]; }
same_file() { cmp -s "$1" "$2"; }

# The run facts (timings, memory) differ between runs of one job; everything else a job
# stores must not (runner::run_fact_columns).
run_facts="job_id|wall_seconds|bed_seconds|element_steps_per_s|memory_bytes"
# One line per finished job: its identity and a digest of its results, series and snapshots.
digests() {
  local db=$1 cols scols id
  cols=$(q "$db" "PRAGMA table_info(results)" | cut -d, -f2 | grep -vxE "$run_facts" | sed 's/^/r./' | paste -sd, -)
  scols=$(q "$db" "PRAGMA table_info(series)" | cut -d, -f2 | grep -vx job_id | sed 's/^/s./' | paste -sd, -)
  for id in $(q "$db" "SELECT j.identity FROM jobs j JOIN results r ON r.job_id = j.id ORDER BY j.identity"); do
    {
      q "$db" "SELECT $cols FROM results r JOIN jobs j ON j.id = r.job_id WHERE j.identity = '$id'"
      q "$db" "SELECT $scols FROM series s JOIN jobs j ON j.id = s.job_id WHERE j.identity = '$id' ORDER BY s.idx"
      q "$db" "SELECT s.idx, s.t_s, s.wheel_x_m, s.wheel_y_m, s.wheel_angle_rad, s.elements, s.contacts, hex(s.element_data), \
               hex(s.contact_data), hex(s.element_body), hex(s.contact_pairs) FROM snapshots s JOIN jobs j ON j.id = s.job_id \
               WHERE j.identity = '$id' ORDER BY s.idx"
    } | sha256sum | cut -c1-32 | sed "s/^/$id /"
  done
}
# Jobs of db whose digest differs from ref's, or that ref has and db has not.
differing() {
  join -a 1 <(digests "$1") <(digests "$2") | awk '$2 != $3 { n++ } END { print n + 0 }'
}

# The study every campaign runs: the tiny study, or in --quick two of its jobs (the Moon at
# two slips).
study=$work/study.toml
if [[ $quick == 1 ]]; then
  { sed -n '1,/^\[sweep\]/p' "$src/studies/tiny.toml" | grep -v '^\[sweep\]'
    printf '[environment]\ngravity = 1.63\n\n[sweep]\nslip = [0.4, 0.7]\n'; } >"$study"
else
  cp "$src/studies/tiny.toml" "$study"
fi
reference=$work/reference.db
reference_s=0
make_reference() {  # a clean run of the study, once, for the campaigns that compare with it
  [[ -f $reference ]] && return
  "$regolith" study add "$study" --db "$reference" >/dev/null
  local t0; t0=$(now)
  "$regolith" run --threads 2 --db "$reference" 2>"$work/reference.log"
  reference_s=$(elapsed "$t0")
  say "reference: $(q "$reference" "SELECT count(*) FROM results") jobs in $reference_s s"
}
jobs_of() { q "$1" "SELECT count(*) FROM jobs"; }

campaign_kill() {
  make_reference
  local dir=$work/kill db=$work/kill/killed.db
  mkdir -p "$dir"
  "$regolith" study add "$study" --db "$db" >/dev/null
  # Kill moments uniform in [0.05, dmax] s after each start, dmax chosen so that the kills
  # spread over the whole study. A start that stored nothing new before its kill (a bed, a
  # checkpoint, a result) lengthens dmax by that much for the next, so the kills move on
  # through the study instead of all landing in its first bed.
  local base; base=$(awk -v t="$reference_s" -v n="$kills" 'BEGIN { d = 1.6 * t / n; print (d < 0.4 ? 0.4 : d) }')
  local dmax=$base k pid killed=0 random=0 on_write=0 early=0 t0 token last=""
  t0=$(now)
  for ((k = 1; k <= kills; ++k)); do
    "$regolith" run --threads 2 --checkpoint-s 0.3 --max-attempts 1000 --db "$db" >>"$dir/runs.log" 2>&1 &
    pid=$!
    sleep "$(awk -v r=$RANDOM -v d="$dmax" 'BEGIN { printf "%.3f", 0.05 + (d - 0.05) * r / 32767 }')"
    if ((k % 2 == 0)); then
      # On a store write: the first write to the WAL after the wait (a checkpoint, a
      # heartbeat, a bed, a result transaction), killed while SQLite writes it.
      touch "$dir/marker"
      local spins=0
      while ! [[ $db-wal -nt $dir/marker ]] && kill -0 "$pid" 2>/dev/null && ((spins < 2000000)); do spins=$((spins + 1)); done
    fi
    if kill -9 "$pid" 2>/dev/null; then
      wait "$pid" 2>/dev/null || true
      killed=$((killed + 1))
      if ((k % 2 == 0)); then on_write=$((on_write + 1)); else random=$((random + 1)); fi
    else
      wait "$pid" || true
      early=1
      break
    fi
    token=$(q "$db" "SELECT (SELECT count(*) FROM beds) || ':' || (SELECT count(*) FROM results) || ':' || \
                     (SELECT coalesce(sum(saved), 0) FROM checkpoints)")
    if [[ $token == "$last" ]]; then dmax=$(awk -v d="$dmax" -v b="$base" 'BEGIN { print d + b }'); else dmax=$base; fi
    last=$token
  done
  local killing_s; killing_s=$(elapsed "$t0")
  "$regolith" run --threads 2 --max-attempts 1000 --db "$dir/killed.db" >>"$dir/runs.log" 2>&1 || fault "kill: the last run failed (see $dir/runs.log)"
  local n done once differ resumes
  n=$(jobs_of "$db")
  done=$(q "$db" "SELECT count(*) FROM jobs WHERE status = 'done'")
  once=$(q "$db" "SELECT count(*) FROM jobs j WHERE (SELECT count(*) FROM results r WHERE r.job_id = j.id) = 1 \
                  AND (SELECT count(*) FROM series s WHERE s.job_id = j.id) = 50")  # the study's series_points
  resumes=$(q "$db" "SELECT sum(resumes) FROM jobs")
  differ=$(differing "$reference" "$db")
  check "kill: $done of $n jobs done" [ "$done" = "$n" ]
  check "kill: $once of $n jobs stored exactly once" [ "$once" = "$n" ]
  check "kill: integrity_check failed" integrity "$db"
  check "kill: $differ results differ from the clean run" [ "$differ" = 0 ]
  ((early == 0)) || say "kill: the study finished before kill $k (it is shorter than the kills' spread)"
  figure "kill: $killed/$kills kills survived ($random at random moments, $on_write on a store write;" \
    "$killing_s s of killing, $resumes resumes from checkpoints); $((n - done)) jobs lost; $differ of $n results differ from a clean run;" \
    "integrity_check ok"
}

campaign_stall() {
  local dir=$work/stall db=$work/stall/stall.db
  mkdir -p "$dir"
  { sed -n '1,/^\[sweep\]/p' "$src/studies/tiny.toml" | grep -v '^\[sweep\]'
    printf '[environment]\ngravity = 1.63\n\n[sweep]\nslip = [0.4]\n'; } >"$dir/one.toml"
  "$regolith" study add "$dir/one.toml" --db "$db" >/dev/null
  "$regolith" run --threads 1 --checkpoint-s 0.3 --db "$db" >"$dir/frozen.log" 2>&1 &
  local frozen=$! k
  for k in $(seq 600); do [[ $(q "$db" "SELECT count(*) FROM checkpoints") -ge 1 ]] && break; sleep 0.1; done
  # Frozen outside a transaction: one frozen inside holds the write lock, which is the
  # locked campaign's case, not this one's.
  for k in $(seq 50); do
    kill -STOP "$frozen"
    sqlite3 -cmd ".timeout 0" "$db" "BEGIN IMMEDIATE; ROLLBACK;" 2>/dev/null && break
    kill -CONT "$frozen"; sleep 0.03
  done
  local before; before=$(q "$db" "SELECT worker FROM jobs")
  say "stall: runner $frozen frozen holding the job; waiting out the 15 s stale limit"
  sleep 16
  "$regolith" run --threads 1 --stale-s 15 --db "$db" >"$dir/second.log" 2>&1 || fault "stall: the second runner failed (see $dir/second.log)"
  local after_second; after_second=$(digests "$db")
  cp "$db" "$dir/after-second.db"
  kill -CONT "$frozen"
  local rc=0; wait "$frozen" || rc=$?
  local taken=no
  grep -q "was taken from this runner" "$dir/frozen.log" && taken=yes
  local results attempts worker
  results=$(q "$db" "SELECT count(*) FROM results")
  attempts=$(q "$db" "SELECT attempts FROM jobs")
  worker=$(q "$db" "SELECT worker FROM jobs")
  check "stall: the resumed runner exited $rc" [ "$rc" = 0 ]
  check "stall: the resumed runner did not say it lost the claim" [ "$taken" = yes ]
  check "stall: $results results stored (1 expected)" [ "$results" = 1 ]
  check "stall: the result is not the second runner's ($worker; the frozen one was $before)" [ "$worker" != "$before" ]
  check "stall: the resumed runner changed the stored result" [ "$(digests "$db")" = "$after_second" ]
  check "stall: integrity_check failed" integrity "$db"
  figure "stall: frozen runner's job taken over after the 15 s stale limit and finished by the second (attempts $attempts);" \
    "the frozen one, resumed, dropped its copy (exit $rc, result unchanged); $results result stored"
}

# A tmpfs of the given size at a new folder, where this user may mount one: its path in
# $small, or $small empty.
small=""
small_fs() {
  small=$work/fs-$1
  mkdir -p "$small"
  if mount -t tmpfs -o "size=$2" tmpfs "$small" 2>/dev/null; then
    mounts+=("$small")
    chmod 777 "$small"
  else
    small=""
  fi
}

campaign_full() {
  make_reference
  local dir=$work/full db=$work/full/capped.db
  mkdir -p "$dir"
  "$regolith" study add "$study" --db "$db" >/dev/null
  # One job first, with room: the result that must come through intact.
  "$regolith" run --threads 2 --max-jobs 1 --db "$db" >"$dir/first.log" 2>&1 || fault "full: the first job failed"
  local earlier; earlier=$(digests "$db")
  # Capped at its present size: the next job's checkpoints and results have only the pages
  # the first job's checkpoint freed.
  local cap; cap=$(awk -v n="$(q "$db" "PRAGMA page_count")" -v s="$(q "$db" "PRAGMA page_size")" 'BEGIN { printf "%.6f", n * s / 1e6 }')
  local rc=0
  "$regolith" run --threads 2 --checkpoint-s 0.3 --max-store-mb "$cap" --db "$db" >"$dir/capped.log" 2>&1 || rc=$?
  local clear=no; grep -q "store reached its size limit" "$dir/capped.log" && grep -q "stopped because the store cannot be written" "$dir/capped.log" && clear=yes
  check "full: the capped run exited $rc (1 expected)" [ "$rc" = 1 ]
  check "full: the capped run did not say why it stopped (see $dir/capped.log)" [ "$clear" = yes ]
  check "full: integrity_check failed on the capped store" integrity "$db"
  check "full: the earlier result changed or went" [ "$(join -a 1 <(echo "$earlier") <(digests "$db") | awk '$2 != $3' | wc -l)" = 0 ]
  local running; running=$(q "$db" "SELECT count(*) FROM jobs WHERE status IN ('running', 'failed')")
  check "full: $running jobs left running or failed after the stop" [ "$running" = 0 ]
  "$regolith" run --threads 2 --db "$db" >"$dir/freed.log" 2>&1 || fault "full: the run with room failed"
  local n done differ
  n=$(jobs_of "$db"); done=$(q "$db" "SELECT count(*) FROM jobs WHERE status = 'done'")
  differ=$(differing "$reference" "$db")
  check "full: $done of $n jobs done once there was room" [ "$done" = "$n" ]
  check "full: $differ results differ from the clean run" [ "$differ" = 0 ]
  local stage=checkpoint; grep -q "INSERT INTO results\|INSERT INTO series\|INSERT INTO snapshots" "$dir/capped.log" && stage="result transaction"
  local line="full: store capped at its size ($cap MB) stopped at a $stage with a clear error (exit $rc), integrity_check ok, the earlier result intact;"
  line+=" with room $done/$n jobs done, $differ differ from a clean run"

  # A real full disk, where a tmpfs can be mounted: the store, then a report folder.
  small_fs store 1M
  local fs=$small
  if [[ -n $fs ]]; then
    local fdb=$fs/store.db
    "$regolith" study add "$study" --db "$fdb" >/dev/null
    rc=0
    "$regolith" run --threads 2 --checkpoint-s 0.3 --db "$fdb" >"$dir/disk.log" 2>&1 || rc=$?
    check "full: on a full disk the run exited $rc (1 expected; see $dir/disk.log)" [ "$rc" = 1 ]
    check "full: on a full disk the run did not say the disk is full" grep -q "is full" "$dir/disk.log"
    check "full: integrity_check failed on the full disk" integrity "$fdb"
    mount -o remount,size=256M "$fs"
    "$regolith" run --threads 2 --db "$fdb" >"$dir/disk-freed.log" 2>&1 || fault "full: the run after freeing the disk failed"
    differ=$(differing "$reference" "$fdb")
    check "full: $differ results differ after the disk was freed" [ "$differ" = 0 ]
    line+="; store on a full 1 MB tmpfs: stopped (exit $rc), integrity ok, after remounting larger $differ differ"

    # A report into a full folder leaves the earlier report as it was.
    small_fs report 16M
    local rfs=$small
    "$regolith" report "$(q "$reference" "SELECT name FROM studies")" --db "$reference" --out "$rfs/report" >"$dir/report1.log" 2>&1 ||
      fault "full: the first report failed (see $dir/report1.log)"
    local listing; listing=$(cd "$rfs/report" && find . -type f -exec sha256sum {} + | sort)
    head -c "$(( $(df -k --output=avail "$rfs" | tail -1) * 1024 ))" /dev/zero >"$rfs/filler" 2>/dev/null || true
    rc=0
    "$regolith" report "$(q "$reference" "SELECT name FROM studies")" --db "$reference" --out "$rfs/report" >"$dir/report2.log" 2>&1 || rc=$?
    check "full: a report into a full folder exited $rc (non-zero expected)" [ "$rc" != 0 ]
    check "full: the failed report did not name the disk's reason (see $dir/report2.log)" grep -q "No space left on device" "$dir/report2.log"
    check "full: the failed report changed the earlier one" [ "$(cd "$rfs/report" && find . -type f -exec sha256sum {} + | sort)" = "$listing" ]
    # A SLURM export into the full folder: refused, and no partial file left behind.
    "$regolith" study add "$study" --db "$dir/export.db" >/dev/null
    rc=0
    "$regolith" export slurm "$(q "$reference" "SELECT name FROM studies")" --db "$dir/export.db" --out "$rfs/export" >"$dir/export.log" 2>&1 || rc=$?
    check "full: an export into a full folder exited $rc (non-zero expected; see $dir/export.log)" [ "$rc" != 0 ]
    check "full: the failed export did not name the disk's reason (see $dir/export.log)" grep -q "No space left on device" "$dir/export.log"
    check "full: the failed export left partial files" [ -z "$(find "$rfs" -name '*.partial.*' -print -quit)" ]
    rm -f "$rfs/filler"
    "$regolith" report "$(q "$reference" "SELECT name FROM studies")" --db "$reference" --out "$rfs/report" >"$dir/report3.log" 2>&1 ||
      fault "full: the report with room failed"
    line+="; report into a full tmpfs: refused naming the disk's reason, the earlier report untouched, with room written;"
    line+=" an export there refused, no partial file left"
  else
    line+="; no tmpfs could be mounted by this user, so the real full-disk cases were not run"
  fi
  figure "$line"
}

campaign_locked() {
  local dir=$work/locked db=$work/locked/locked.db
  mkdir -p "$dir"
  chmod 777 "$dir"
  "$regolith" study add "$study" --db "$db" >/dev/null
  # Another process (sqlite3, fed through a FIFO) holds the write lock until the three
  # commands have returned; the busy timeout is 1 s.
  mkfifo "$dir/holder"
  sqlite3 "$db" <"$dir/holder" >/dev/null 2>&1 &
  local holder=$!
  exec 3>"$dir/holder"
  printf 'BEGIN IMMEDIATE;\nUPDATE jobs SET cost = cost;\n' >&3
  local k
  for k in $(seq 100); do
    sqlite3 -cmd ".timeout 0" "$db" "BEGIN IMMEDIATE; ROLLBACK;" >/dev/null 2>&1 || break
    sleep 0.05
  done
  local rc1=0 rc2=0 rc3=0 t0; t0=$(now)
  "$regolith" --busy-s 1 run --threads 1 --db "$db" >"$dir/run.log" 2>&1 || rc1=$?
  local waited; waited=$(elapsed "$t0")
  "$regolith" --busy-s 1 study add "$study" --db "$db" >"$dir/add.log" 2>&1 || rc2=$?
  "$regolith" status --db "$db" >"$dir/status.log" 2>&1 || rc3=$?
  printf 'ROLLBACK;\n' >&3
  exec 3>&-
  wait "$holder" || true
  check "locked: run against a held lock exited $rc1 (1 expected)" [ "$rc1" = 1 ]
  check "locked: run did not name the lock (see $dir/run.log)" grep -q "held the write lock" "$dir/run.log"
  check "locked: study add against a held lock exited $rc2" [ "$rc2" = 1 ]
  check "locked: study add did not name the lock" grep -q "held the write lock" "$dir/add.log"
  check "locked: status (a reader) failed while the lock was held" [ "$rc3" = 0 ]
  "$regolith" run --threads 2 --max-jobs 1 --db "$db" >"$dir/after.log" 2>&1 || fault "locked: run after the lock was released failed"
  local done; done=$(q "$db" "SELECT count(*) FROM jobs WHERE status = 'done'")
  check "locked: $done jobs done after the lock was released (1 expected)" [ "$done" = 1 ]
  local line="locked: a write lock held past the 1 s busy timeout: run and study add stopped naming it (after $waited s), status read on;"
  line+=" after release the run went on"

  # A read-only file and a folder that cannot be written, as an ordinary user (root may write
  # anything), running a copy of the executable that user may reach wherever the build is.
  local as=() rdb=$dir/ro.db ro_regolith=$regolith
  if [[ $(id -u) -eq 0 ]]; then
    as=(setpriv --reuid=65534 --regid=65534 --clear-groups)
    mkdir -p "$work/bin" && cp "$regolith" "$work/bin/regolith" && chmod 755 "$work/bin" "$work/bin/regolith"
    ro_regolith=$work/bin/regolith
  fi
  sqlite3 "$db" "PRAGMA wal_checkpoint(TRUNCATE)" >/dev/null
  cp "$db" "$rdb"
  chmod 444 "$rdb"
  local ro_before; ro_before=$(sha256sum <"$rdb")
  rc1=0 rc2=0 rc3=0
  "${as[@]}" "$ro_regolith" study add "$study" --db "$rdb" >"$dir/ro-add.log" 2>&1 || rc1=$?
  "${as[@]}" "$ro_regolith" run --db "$rdb" >"$dir/ro-run.log" 2>&1 || rc2=$?
  "${as[@]}" "$ro_regolith" status --db "$rdb" >"$dir/ro-status.log" 2>&1 || rc3=$?
  check "locked: study add on a read-only file exited $rc1" [ "$rc1" = 1 ]
  check "locked: run on a read-only file exited $rc2" [ "$rc2" = 1 ]
  check "locked: the read-only error is not clear (see $dir/ro-run.log)" grep -q "cannot be written" "$dir/ro-run.log"
  check "locked: status of a read-only file failed" [ "$rc3" = 0 ]
  check "locked: the read-only file changed" [ "$(sha256sum <"$rdb")" = "$ro_before" ]
  mkdir -p "$dir/closed"; cp "$rdb" "$dir/closed/s.db"; chmod 666 "$dir/closed/s.db"; chmod 555 "$dir/closed"
  rc1=0 rc2=0
  "${as[@]}" "$ro_regolith" run --db "$dir/closed/s.db" >"$dir/closed-run.log" 2>&1 || rc1=$?
  "${as[@]}" "$ro_regolith" study add "$study" --db "$dir/closed/new.db" >"$dir/closed-add.log" 2>&1 || rc2=$?
  chmod 755 "$dir/closed"
  check "locked: run in a folder that cannot be written exited $rc1" [ "$rc1" = 1 ]
  check "locked: a new store in a folder that cannot be written exited $rc2" [ "$rc2" = 1 ]
  check "locked: the folder error is not clear (see $dir/closed-add.log)" grep -q "may this user write there" "$dir/closed-add.log"
  check "locked: a store was made in the closed folder" [ ! -e "$dir/closed/new.db" ]
  line+="; read-only file and unwritable folder: clear errors (exit 1), reading works, the file unchanged"
  figure "$line"
}

campaign_hostile() {
  local dir=$work/hostile
  mkdir -p "$dir"
  local db=$dir/h.db rc t0 huge_s
  # 100 MB of study file.
  { sed -n '1,/^\[sweep\]/p' "$study" | grep -v '^\[sweep\]'; head -c 100000000 /dev/zero | tr '\0' '#'; } >"$dir/huge.toml"
  rc=0; t0=$(now)
  "$regolith" study add "$dir/huge.toml" --db "$db" >"$dir/huge.log" 2>&1 || rc=$?
  huge_s=$(elapsed "$t0")
  check "hostile: a 100 MB study file exited $rc" [ "$rc" = 1 ]
  check "hostile: the 100 MB refusal is not clear" grep -q "may hold at most" "$dir/huge.log"
  check "hostile: a refused file made a store" [ ! -e "$db" ]
  # A study "file" without end.
  rc=0
  "$regolith" study add /dev/zero --db "$db" >"$dir/zero.log" 2>&1 || rc=$?
  check "hostile: study add /dev/zero exited $rc" [ "$rc" = 1 ]
  check "hostile: the /dev/zero refusal is not clear" grep -q "may hold at most" "$dir/zero.log"
  # A sweep of 10^7 jobs, refused with its count; the limit is settable.
  { sed -n '1,/^\[sweep\]/p' "$src/studies/tiny.toml" | grep -v '^\[sweep\]'
    echo "[sweep]"
    for key in slip gravity charge_scale seed friction damping density; do
      case $key in
        slip) echo "slip = [0.05, 0.1, 0.15, 0.2, 0.25, 0.3, 0.35, 0.4, 0.45, 0.5]" ;;
        gravity) echo "gravity = [1.0, 1.5, 2.0, 2.5, 3.0, 3.5, 4.0, 4.5, 5.0, 5.5]" ;;
        charge_scale) echo "charge_scale = [0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9]" ;;
        seed) echo "seed = [1, 2, 3, 4, 5, 6, 7, 8, 9, 10]" ;;
        friction) echo "friction = [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0]" ;;
        damping) echo "damping = [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0]" ;;
        density) echo "density = [2000, 2100, 2200, 2300, 2400, 2500, 2600, 2700, 2800, 2900]" ;;
      esac
    done; } >"$dir/sweep.toml"
  rc=0
  "$regolith" study add "$dir/sweep.toml" --db "$db" >"$dir/sweep.log" 2>&1 || rc=$?
  check "hostile: a 10^7-job sweep exited $rc" [ "$rc" = 1 ]
  check "hostile: the sweep refusal does not give the count (see $dir/sweep.log)" grep -q "expands to 10000000 jobs, more than the limit of 100000" "$dir/sweep.log"
  rc=0
  "$regolith" study add "$dir/sweep.toml" --max-jobs 1000 --db "$db" >"$dir/sweep2.log" 2>&1 || rc=$?
  check "hostile: --max-jobs 1000 is not the limit named" grep -q "more than the limit of 1000 " "$dir/sweep2.log"
  check "hostile: a refused sweep made a store" [ ! -e "$db" ]

  # Quotes, spaces and unicode in every path a user gives.
  local odd="$dir/it's a \"rover\" wheel ☾ tést"
  mkdir -p "$odd"
  { sed -n '1,/^\[sweep\]/p' "$src/studies/tiny.toml" | grep -v '^\[sweep\]'; printf '[environment]\ngravity = 1.63\n\n[sweep]\nslip = [0.4]\n'; } >"$odd/one study ☾.toml"
  sed -i 's/^description = .*/description = "the rover'"'"'s \\"odd\\" paths: ☾ é ü"/' "$odd/one study ☾.toml"
  local odb="$odd/store \$HOME ☾.db" name
  "$regolith" study add "$odd/one study ☾.toml" --db "$odb" >"$dir/odd-add.log" 2>&1 || fault "hostile: study add with an odd path failed (see $dir/odd-add.log)"
  name=$(q "$odb" "SELECT name FROM studies")
  check "hostile: the description's quotes and unicode were not kept" [ "$(q "$odb" "SELECT description FROM studies")" = "\"the rover's \"\"odd\"\" paths: ☾ é ü\"" ]
  "$regolith" export slurm "$name" --db "$odb" --out "$odd/slurm run ☾" --tasks 1 >"$dir/odd-export.log" 2>&1 ||
    fault "hostile: export to an odd path failed (see $dir/odd-export.log)"
  check "hostile: the SLURM script does not parse" bash -n "$odd/slurm run ☾/submit.sbatch"
  # The array task, run as SLURM would run it, and the merge of its shard.
  (cd "$dir" && SLURM_ARRAY_TASK_ID=0 bash "$odd/slurm run ☾/submit.sbatch") >"$dir/odd-task.log" 2>&1 ||
    fault "hostile: the SLURM script's task failed (see $dir/odd-task.log)"
  "$regolith" merge "$odb" "$odd/slurm run ☾/shards/"task-*.db >"$dir/odd-merge.log" 2>&1 || fault "hostile: merging from an odd path failed"
  check "hostile: the odd-path study has no result after the task and merge" [ "$(q "$odb" "SELECT count(*) FROM results")" = 1 ]
  "$regolith" report "$name" --db "$odb" --out "$odd/report ☾" >"$dir/odd-report.log" 2>&1 || fault "hostile: report into an odd path failed"
  check "hostile: the report in the odd path has no index.html" [ -s "$odd/report ☾/index.html" ]
  # A study name outside the allowed letters is refused with the rule.
  sed 's/^name = .*/name = "rover '"'"'☾'"'"'"/' "$odd/one study ☾.toml" >"$dir/badname.toml"
  rc=0
  "$regolith" study add "$dir/badname.toml" --db "$odb" >"$dir/badname.log" 2>&1 || rc=$?
  check "hostile: a study name with quotes and unicode was not refused with the rule" grep -q "may hold only letters" "$dir/badname.log"
  figure "hostile: a 100 MB study file refused in $huge_s s, /dev/zero as a study file refused; a 10^7-job sweep refused with its count (limit settable with --max-jobs);" \
    "quotes, spaces, \$ and unicode in the study file, store, export, SLURM script (run as an array task), merge and report paths work;" \
    "a study name with them is refused naming the rule"
}

campaign_skew() {
  local dir=$work/skew
  mkdir -p "$dir"
  local line="skew:" v db current
  current=$("$regolith" query --schema | sed -n '1s/^Schema version \([0-9]*\).*/\1/p')
  # Stores written by the releases of schema 1 and 5 (tests/faults/stores/README.md): one
  # done job with its figures, one pending.
  declare -A dp=([1]=0.009967769600750619 [5]=0.1082254265308306)
  for v in 1 5; do
    db=$dir/schema$v.db
    cp "$src/tests/faults/stores/schema$v.db" "$db"
    local rc=0
    "$regolith" query "SELECT 1" --db "$db" >"$dir/q$v.log" 2>&1 || rc=$?
    check "skew: query on an unmigrated schema $v store did not ask for the migration" grep -q "needs migrating" "$dir/q$v.log"
    check "skew: a read-only query changed the schema $v store" same_file "$db" "$src/tests/faults/stores/schema$v.db"
    "$regolith" status --db "$db" >"$dir/status$v.log" 2>&1 || fault "skew: status on a schema $v store failed"
    local version results series snaps value pending
    version=$(q "$db" "SELECT max(version) FROM schema_version")
    results=$(q "$db" "SELECT count(*) FROM results")
    series=$(q "$db" "SELECT count(*) FROM series")
    snaps=$(q "$db" "SELECT count(*) FROM snapshots")
    value=$(q "$db" "SELECT drawbar_pull_N_mean FROM results")
    pending=$(q "$db" "SELECT count(*) FROM jobs WHERE status = 'pending'")
    check "skew: the schema $v store is at version $version after opening, not $current" [ "$version" = "$current" ]
    check "skew: the schema $v store lost results ($results results, $series series rows, $snaps snapshots)" [ "$results/$series/$snaps" = "1/50/3" ]
    check "skew: the schema $v store's drawbar pull changed ($value)" [ "$value" = "${dp[$v]}" ]
    check "skew: the schema $v store's pending job is gone" [ "$pending" = 1 ]
    check "skew: the migrated schema $v store fails integrity_check" integrity "$db"
    line+=" schema $v store migrated to $version keeping its result (drawbar pull $value to the bit, 50 series rows, 3 snapshots) and its pending job;"
  done
  # A store of a newer schema: refused by every command, and not written.
  db=$dir/newer.db
  "$regolith" study add "$study" --db "$db" >/dev/null
  sqlite3 "$db" "UPDATE schema_version SET version = version + 1; PRAGMA wal_checkpoint(TRUNCATE);" >/dev/null
  cp "$db" "$dir/newer-before.db"
  local refused=0 cmd
  for cmd in "status" "run" "study add $study" "query 'SELECT 1'" "fit tiny" "report tiny --out $dir/r"; do
    local rc=0
    eval "\"\$regolith\" $cmd --db \"\$db\"" >"$dir/newer.log" 2>&1 || rc=$?
    if [[ $rc -ne 0 ]] && grep -q "newer than this regolith" "$dir/newer.log"; then refused=$((refused + 1)); else fault "skew: '$cmd' on a newer store: exit $rc, $(head -c 200 "$dir/newer.log")"; fi
  done
  check "skew: the newer store was written" same_file "$db" "$dir/newer-before.db"
  check "skew: WAL files appeared beside the newer store" [ ! -s "$db-wal" ]
  line+=" a newer store refused by $refused/6 commands, its file unchanged"
  figure "$line"
}

campaign_fuzz() {
  local dir=$work/fuzz
  mkdir -p "$dir"
  if [[ ! -x $fuzzers/tests/faults/fuzz/fuzz_study || ! -x $fuzzers/tests/faults/fuzz/fuzz_query ]]; then
    say "fuzz: building the fuzz targets with clang++ into $fuzzers"
    "$here/build-fuzzers.sh" "$fuzzers" >"$dir/build.log" 2>&1 || { fault "fuzz: the fuzz build failed (see $dir/build.log)"; return; }
  fi
  local line="fuzz:" target runs crashes
  for target in study query; do
    mkdir -p "$dir/$target/corpus" "$dir/$target/artifacts"
    cp "$src/tests/faults/corpus/$target/"* "$dir/$target/corpus/"
    [[ $target == study ]] && cp "$src/studies/"*.toml "$dir/$target/corpus/"
    local max_len=4096; [[ $target == query ]] && max_len=1024
    (cd "$dir/$target" && "$fuzzers/tests/faults/fuzz/fuzz_$target" -max_total_time="$fuzz_s" -max_len=$max_len -timeout=10 \
      -rss_limit_mb=2048 -dict="$src/tests/faults/fuzz/$target.dict" -print_final_stats=1 -artifact_prefix="$dir/$target/artifacts/" \
      corpus >"$dir/$target/fuzz.log" 2>&1) || true
    runs=$(awk '/stat::number_of_executed_units/ { print $2 }' "$dir/$target/fuzz.log")
    crashes=$(find "$dir/$target/artifacts" -type f | wc -l)
    if [[ -z $runs ]]; then
      fault "fuzz: fuzz_$target stopped without its statistics (see $dir/$target/fuzz.log)"
      runs=0
    fi
    if [[ $crashes -gt 0 ]]; then
      fault "fuzz: fuzz_$target found $crashes inputs that crash or hang: $(ls "$dir/$target/artifacts" | head -3)"
      mkdir -p "$src/tests/faults/found/$target" && cp "$dir/$target/artifacts/"* "$src/tests/faults/found/$target/"
      say "fuzz: copied them to tests/faults/found/$target; once fixed, move them to tests/faults/corpus/$target"
    fi
    local what="the study parser"; [[ $target == query ]] && what="query's read-only guard"
    line+=" $what: $runs inputs in $fuzz_s s, $crashes crashes;"
  done
  figure "$line"
}

say "regolith $("$regolith" --version | awk '{ print $2 }'), work folder $work, campaigns: ${campaigns[*]}"
for c in "${campaigns[@]}"; do
  t0=$(now)
  "campaign_$c"
  say "$c: $(elapsed "$t0") s"
done
if [[ $faults -gt 0 ]]; then
  say "$faults faults found"
  exit 1
fi
say "no faults found"
