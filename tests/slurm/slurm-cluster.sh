#!/usr/bin/env bash
# homeo on a real Slurm (docs/cluster.md "Tested against a real Slurm"): starts a single-node
# cluster under a temporary directory (its own munge key and socket, a slurm.conf with this host
# as controller and compute node at 127.0.0.1 so no name service is needed, process tracking and
# task plugins that need no cgroups, ports of its own), then
#   1. submits a 4-task array of a small study with `homeo slurm`, waits for its merge job, and
#      compares the merged directory with a local run of the same spec: same trials, the same
#      metrics to the bit, byte-identical HDF5 files;
#   2. submits it again into a new directory, cancels one task mid-run (scancel), lets the merge
#      job report the gap, resubmits with `homeo slurm --resubmit` (only that shard goes out), and
#      compares again;
#   3. has `homeo merge` refuse a shard of another spec.
# Every daemon it started is stopped by its PID and the directory removed, however it ends.
# Exit 77 (ctest: skipped, not passed) with the reason where the machine cannot run the daemons.
#
# usage: tests/slurm/slurm-cluster.sh path/to/homeo
set -euo pipefail
[ $# -eq 1 ] || { echo "usage: $0 path/to/homeo" >&2; exit 2; }
HOMEO=$(realpath "$1")
skip() { echo "SKIPPED: $*"; exit 77; }
fail() { echo "FAILED: $*"; exit 1; }

for p in munged munge slurmctld slurmd sbatch squeue scancel sinfo; do
  command -v "$p" >/dev/null || skip "$p is not installed (Debian: apt-get install slurm-wlm munge; scripts/setup does)"
done
[ "$(id -u)" -eq 0 ] || skip "slurmd must run as root to start jobs; run this test as root"

W=$(mktemp -d /tmp/homeo-slurm.XXXXXX)
chmod 755 "$W"
pids=()
cleanup() {
  local code=$?
  for f in "$W"/slurmd.pid "$W"/slurmctld.pid "$W"/munge/munged.pid; do
    [ -s "$f" ] && kill "$(cat "$f")" 2>/dev/null || true
  done
  for f in "$W"/slurmd.pid "$W"/slurmctld.pid "$W"/munge/munged.pid; do
    if [ -s "$f" ]; then
      local pid; pid=$(cat "$f")
      for _ in $(seq 50); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
      kill -9 "$pid" 2>/dev/null || true
    fi
  done
  if [ $code -ne 0 ] && [ $code -ne 77 ]; then
    echo "--- slurmctld log (tail)"; tail -n 20 "$W/log/slurmctld.log" 2>/dev/null || true
    echo "--- slurmd log (tail)"; tail -n 20 "$W/log/slurmd.log" 2>/dev/null || true
    for f in "$W"/*/slurm/logs/*; do [ -f "$f" ] && { echo "--- $f"; tail -n 20 "$f"; }; done
  fi
  rm -rf "$W"
  exit $code
}
trap cleanup EXIT
trap 'exit 1' INT TERM

# --- the cluster -------------------------------------------------------------------------
mkdir -p "$W/munge" "$W/munge-key" "$W/state" "$W/spool" "$W/log"
chmod 755 "$W/munge"; chmod 700 "$W/munge-key"
dd if=/dev/urandom of="$W/munge-key/munge.key" bs=1024 count=1 2>/dev/null
chmod 400 "$W/munge-key/munge.key"
sock="$W/munge/munge.socket"
munged -f --socket="$sock" --key-file="$W/munge-key/munge.key" --log-file="$W/munge/munged.log" \
  --pid-file="$W/munge/munged.pid" --seed-file="$W/munge/munged.seed" ||
  skip "munged does not start here: $(tail -n 3 "$W/munge/munged.log" 2>/dev/null)"
munge -S "$sock" -n | unmunge -S "$sock" >/dev/null || skip "munge credentials do not round-trip here"

host=$(hostname -s)
free_port() {  # a TCP port nothing listens on
  local p
  for _ in $(seq 50); do
    p=$((20000 + RANDOM % 30000))
    if ! (exec 3<>"/dev/tcp/127.0.0.1/$p") 2>/dev/null; then echo "$p"; return; fi
  done
  echo 26817
}
ctld_port=$(free_port); d_port=$(free_port)
cat > "$W/slurm.conf" <<CONF
ClusterName=homeotest
SlurmctldHost=$host(127.0.0.1)
SlurmctldPort=$ctld_port
SlurmdPort=$d_port
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
AuthInfo=socket=$sock
CredType=cred/munge
StateSaveLocation=$W/state
SlurmdSpoolDir=$W/spool
SlurmctldPidFile=$W/slurmctld.pid
SlurmdPidFile=$W/slurmd.pid
SlurmctldLogFile=$W/log/slurmctld.log
SlurmdLogFile=$W/log/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
MpiDefault=none
SwitchType=switch/none
ReturnToService=2
KillWait=30
MinJobAge=3600
NodeName=$host NodeAddr=127.0.0.1 CPUs=$(nproc) State=UNKNOWN
PartitionName=debug Nodes=ALL Default=YES MaxTime=INFINITE State=UP
CONF
export SLURM_CONF="$W/slurm.conf"
slurmctld -f "$SLURM_CONF" || skip "slurmctld does not start here: $(tail -n 3 "$W/log/slurmctld.log" 2>/dev/null)"
slurmd -f "$SLURM_CONF" || skip "slurmd does not start here: $(tail -n 3 "$W/log/slurmd.log" 2>/dev/null)"
for _ in $(seq 100); do
  state=$(sinfo --noheader --format=%t 2>/dev/null || true)
  case "$state" in idle*|mix*|alloc*) break ;; esac
  sleep 0.2
done
case "$state" in idle*|mix*|alloc*) ;; *) skip "the node did not come up (sinfo: '$state')" ;; esac
echo "cluster up: $host, slurmctld port $ctld_port, slurmd port $d_port"

wait_gone() {  # job ids... : until squeue lists none of them
  for _ in $(seq 600); do
    [ -z "$(squeue --noheader --jobs="$(IFS=,; echo "$*")" 2>/dev/null)" ] && return 0
    sleep 0.5
  done
  fail "jobs $* still queued after 300 s: $(squeue)"
}
ids_of() { sed -n 's/^submitted .*array job \([0-9]*\), merge job \([0-9]*\)$/\1 \2/p' "$1"; }

# --- the study ---------------------------------------------------------------------------
cat > "$W/study.toml" <<'SPEC'
[study]
name = "slurm-test"
seed = 7
repetitions = 6
duration = 200.0   # long enough that shard 1 is still running when it is cancelled (LWR is fast now)
record_every = 5

[robot]
kind = "rover"

[controller]
kind = "homeokinetic"

[model]
kind = "lwr"

[sweep.grid]
"controller.eps_c" = [0.05, 0.1, 0.2, 0.4]
SPEC
sed 's/^seed = 7/seed = 8/' "$W/study.toml" > "$W/other.toml"

"$HOMEO" run "$W/study.toml" --out "$W/local" -q --threads 2 || fail "the local run failed"

same_as_local() {  # DIR: same trials, bit-identical metrics, byte-identical trajectories
  local d=$1 q
  for q in "SELECT key, status, steps, point, repetition, seed, trajectory, error, active FROM trials ORDER BY key" \
           "SELECT trial_key, name, value FROM metrics ORDER BY trial_key, name" \
           "SELECT trial_key, path, value FROM parameters ORDER BY trial_key, path"; do
    diff <("$HOMEO" query "$W/local" "$q" --format csv) <("$HOMEO" query "$d" "$q" --format csv) >/dev/null ||
      fail "$d differs from the local run in: $q"
  done
  local n=0 f
  for f in "$W"/local/trajectories/*.h5; do
    cmp -s "$f" "$d/trajectories/$(basename "$f")" || fail "$d: $(basename "$f") differs from the local run's"
    n=$((n + 1))
  done
  [ "$n" -eq 24 ] || fail "the local run has $n trajectories, not 24"
  [ "$(ls "$d/trajectories" | wc -l)" -eq 24 ] || fail "$d has $(ls "$d/trajectories" | wc -l) trajectories, not 24"
  echo "$d: identical to the local run (24 trials, metrics and trajectories)"
}

# --- 1. a 4-task array and its merge job ----------------------------------------------------
"$HOMEO" slurm "$W/study.toml" --out "$W/a" --tasks 4 --parallel 2 --scratch "$W/scratch-a" --dry-run > "$W/dry.txt"
grep -q -- "--array=0-3%2" "$W/dry.txt" || fail "dry run: no --array=0-3%2 in $(cat "$W/dry.txt")"
[ ! -e "$W/a" ] || fail "a dry run wrote $W/a"
mkdir -p "$W/scratch-a"
"$HOMEO" slurm "$W/study.toml" --out "$W/a" --tasks 4 --parallel 2 --scratch "$W/scratch-a" --publish-every 1 \
  | tee "$W/submit-a.txt"
read -r array merge < <(ids_of "$W/submit-a.txt")
[ -n "$merge" ] || fail "homeo slurm printed no job ids"
wait_gone "$array" "$merge"
ls "$W"/a/slurm/logs/"${array}"_*.out >/dev/null || fail "no task logs in $W/a/slurm/logs"
grep -q ": 24 done, 0 failed, 0 pending" "$W/a/slurm/logs/merge_${merge}.out" ||
  fail "the merge job did not merge 24 trials: $(cat "$W/a/slurm/logs/merge_${merge}.out")"
same_as_local "$W/a"
[ -z "$(ls -A "$W/scratch-a")" ] || fail "the tasks left their scratch behind: $(ls "$W/scratch-a")"

# --- 2. a task cancelled mid-run, resubmitted ---------------------------------------------------
mkdir -p "$W/scratch-b"
"$HOMEO" slurm "$W/study.toml" --out "$W/b" --tasks 4 --parallel 1 --scratch "$W/scratch-b" --publish-every 1 \
  | tee "$W/submit-b.txt"
read -r array merge < <(ids_of "$W/submit-b.txt")
# Shard 1 runs after shard 0 (--parallel 1): cancel it once it has published a finished trial.
for _ in $(seq 600); do
  if [ -f "$W/b/shards/1/results.sqlite" ] &&
     [ "$("$HOMEO" query "$W/b/shards/1" "SELECT count(*) FROM trials WHERE status = 'done'" --format csv | tail -n 1)" -ge 1 ]; then
    break
  fi
  sleep 0.2
done
scancel "${array}_1"
wait_gone "$array" "$merge"
pending=$("$HOMEO" query "$W/b/shards/1" "SELECT count(*) FROM trials WHERE status = 'pending'" --format csv | tail -n 1)
[ "$pending" -ge 1 ] || fail "the cancelled shard 1 has no pending trial: it was not cancelled mid-run"
echo "shard 1 cancelled with $pending of 6 trials pending"
grep -q "incomplete" "$W/b/slurm/logs/merge_${merge}.out" ||
  fail "the merge job did not report the gap: $(cat "$W/b/slurm/logs/merge_${merge}.out")"
"$HOMEO" status "$W/b" | tee "$W/status-b.txt"
grep -q "cluster run: 4 shards" "$W/status-b.txt" || fail "homeo status shows no shards"
"$HOMEO" slurm --out "$W/b" --resubmit | tee "$W/resubmit-b.txt"
grep -q "submitted shards 1 of 4" "$W/resubmit-b.txt" || fail "the resubmission did not send exactly one shard"
read -r array merge < <(ids_of "$W/resubmit-b.txt")
wait_gone "$array" "$merge"
same_as_local "$W/b"
"$HOMEO" slurm --out "$W/b" --resubmit | grep -q "nothing to submit" || fail "a complete run was resubmitted"

# --- 3. a shard of another spec --------------------------------------------------------------
"$HOMEO" run "$W/other.toml" --shard 0/4 --out "$W/other" -q || fail "the other spec's shard failed"
set +e
"$HOMEO" merge "$W/a" "$W/other" > "$W/refused.txt" 2>&1
code=$?
set -e
[ $code -eq 2 ] || fail "merge of a shard of another spec exited $code, not 2: $(cat "$W/refused.txt")"
grep -q "different specs" "$W/refused.txt" || fail "the refusal does not say why: $(cat "$W/refused.txt")"
same_as_local "$W/a"
echo "PASSED: homeo on a real Slurm (slurm $(sinfo --version | cut -d' ' -f2))"
