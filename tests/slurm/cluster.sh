#!/usr/bin/env bash
# A throw-away Slurm cluster on this machine, for tests:
#
#   tests/slurm/cluster.sh COMMAND [ARGS...]
#
# starts munged, one slurmctld and one slurmd (as root, everything in a temporary folder: config,
# munge key and socket, state, spool, logs, pid files), waits until `sinfo` shows the node idle,
# runs COMMAND with SLURM_CONF pointing at the cluster, and stops the daemons it started (by
# their pid files) when COMMAND ends, fails or is interrupted. It exits with COMMAND's status.
# Nothing outside the temporary folder is touched: no system config, no system services, and
# the daemons listen on their own ports (FBRL_SLURM_PORT, default 16817, and the next one).
#
# Exit code 77 (ctest's SKIP_RETURN_CODE) when Slurm or munge is not installed or we are not
# root, unless FBRL_REQUIRE_SLURM=1 (CI), which makes that a failure. FBRL_SLURM_KEEP=1 keeps the
# temporary folder for a look at the logs.
set -euo pipefail

skip() {
  if [[ "${FBRL_REQUIRE_SLURM:-0}" == 1 ]]; then
    echo "slurm test: $* (FBRL_REQUIRE_SLURM=1: failing)" >&2
    exit 1
  fi
  echo "slurm test SKIPPED: $*; install with scripts/install-deps.sh --dev and run as root" >&2
  exit 77
}

(($# >= 1)) || { echo "usage: $0 COMMAND [ARGS...]" >&2; exit 2; }
[[ $(id -u) -eq 0 ]] || skip "not root (slurmd must run as root)"
for tool in munged slurmctld slurmd sinfo sbatch squeue scontrol; do
  command -v "$tool" >/dev/null 2>&1 || skip "$tool not found (Debian packages slurm-wlm, munge)"
done

dir=$(mktemp -d /tmp/fbrl-slurm.XXXXXX)
chmod 700 "$dir"
started=()  # pid files of the daemons started so far

teardown() {
  local status=$?
  trap - EXIT INT TERM
  # Stop in reverse order of starting; only the processes named by our pid files.
  local k pidfile pid
  # Jobs still on the cluster first, so that no job step outlives its slurmd.
  if [[ -s "$dir/run/slurmctld.pid" ]] && kill -0 "$(<"$dir/run/slurmctld.pid")" 2>/dev/null; then
    local jobs
    jobs=$(squeue -h -o %A 2>/dev/null | tr '\n' ' ' || true)
    if [[ -n "${jobs// /}" ]]; then
      # shellcheck disable=SC2086
      scancel $jobs 2>/dev/null || true
      for _ in $(seq 60); do
        [[ -z "$(squeue -h -o %A 2>/dev/null || true)" ]] && break
        sleep 0.5
      done
    fi
  fi
  for ((k = ${#started[@]} - 1; k >= 0; k--)); do
    pidfile=${started[k]}
    [[ -s "$pidfile" ]] || continue
    pid=$(<"$pidfile")
    [[ "$pid" =~ ^[0-9]+$ ]] || continue
    kill -TERM "$pid" 2>/dev/null || continue
    for _ in $(seq 50); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
    kill -KILL "$pid" 2>/dev/null || true
  done
  if ((status != 0)) && [[ -d "$dir/log" ]]; then
    for log in "$dir"/log/*.log; do
      echo "--- last lines of $log" >&2
      tail -n 20 "$log" >&2 || true
    done
  fi
  if [[ "${FBRL_SLURM_KEEP:-0}" == 1 ]]; then
    echo "slurm test: kept $dir" >&2
  else
    rm -rf "$dir"
  fi
  exit "$status"
}
trap teardown EXIT
trap 'exit 130' INT TERM

# A daemon forks and then writes its pid file: wait for it (at most 10 s), then record it.
record_pidfile() {
  for _ in $(seq 100); do
    [[ -s "$1" ]] && break
    sleep 0.1
  done
  started+=("$1")
  [[ -s "$1" ]] || { echo "slurm test: no pid file $1" >&2; exit 1; }
}

mkdir -p "$dir"/{munge,state,spool,log,run}
chmod 700 "$dir/munge"

# munge: a fresh key and its own socket, so that the system's munge (if any) is not involved.
dd if=/dev/urandom of="$dir/munge/munge.key" bs=1024 count=1 status=none
chmod 400 "$dir/munge/munge.key"
munged --force --key-file="$dir/munge/munge.key" --socket="$dir/munge/munge.socket" \
  --pid-file="$dir/run/munged.pid" --log-file="$dir/log/munged.log" \
  --seed-file="$dir/munge/munge.seed"
record_pidfile "$dir/run/munged.pid"

port=${FBRL_SLURM_PORT:-16817}
if command -v ss >/dev/null 2>&1 &&
  [[ -n "$(ss -Hltn "( sport = :$port or sport = :$((port + 1)) )" 2>/dev/null)" ]]; then
  echo "slurm test: port $port or $((port + 1)) is in use; choose others with FBRL_SLURM_PORT" >&2
  exit 1
fi
node=fbrltest
cpus=$(nproc)
mem_mb=$(awk '/^MemTotal:/ { print int($2 / 1024 * 0.9) }' /proc/meminfo)
cat >"$dir/slurm.conf" <<EOF
ClusterName=fbrltest
SlurmctldHost=$(hostname -s)(127.0.0.1)
SlurmctldPort=$port
SlurmdPort=$((port + 1))
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$dir/munge/munge.socket
StateSaveLocation=$dir/state
SlurmdSpoolDir=$dir/spool/%n
SlurmctldPidFile=$dir/run/slurmctld.pid
SlurmdPidFile=$dir/run/slurmd.pid
SlurmctldLogFile=$dir/log/slurmctld.log
SlurmdLogFile=$dir/log/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
MpiDefault=none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
ReturnToService=2
SlurmctldTimeout=30
SlurmdTimeout=30
MinJobAge=600
KillWait=10
SchedulerParameters=sched_interval=1
NodeName=$node NodeHostname=$(hostname) NodeAddr=127.0.0.1 CPUs=$cpus RealMemory=$mem_mb State=UNKNOWN
PartitionName=test Nodes=$node Default=YES MaxTime=INFINITE State=UP
EOF
export SLURM_CONF="$dir/slurm.conf"

slurmctld -f "$SLURM_CONF"
record_pidfile "$dir/run/slurmctld.pid"
slurmd -f "$SLURM_CONF" -N "$node"
record_pidfile "$dir/run/slurmd.pid"

# Wait (at most 60 s) until the node is idle.
state=""
for _ in $(seq 120); do
  state=$(sinfo -h -n "$node" -o %T 2>/dev/null || true)
  [[ "$state" == idle ]] && break
  sleep 0.5
done
if [[ "$state" != idle ]]; then
  echo "slurm test: the node did not become idle (state '${state:-none}')" >&2
  exit 1
fi
echo "slurm test: cluster up in $dir (node $node, $cpus CPUs, port $port)"

"$@"
