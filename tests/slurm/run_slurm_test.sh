#!/bin/bash
# The reproduction chain through a real Slurm (issue 16, docs/DISTRIBUTED.md):
# starts a single-node cluster on this machine from Debian's slurm-wlm and
# munge (munged with its own key and socket, slurmctld and slurmd on
# localhost with a generated slurm.conf: own ports, state and spool in a
# temporary folder, the node's CPUs and memory from `slurmd -C`), runs the
# tiny chain (configs/tiny.yaml) once locally (`reproduce`), submits the
# same chain with the submit script of `reproduce --slurm` (one sbatch job
# per stage, --dependency=afterok), waits for the queue to drain, and checks
# that every job completed and that every output equals the local run's
# (table1.json apart from its wall_s; table1.md and report.html, which show
# the wall time, apart). It always stops what it started.
#
#   tests/slurm/run_slurm_test.sh TRAJAUG_BINARY SOURCE_DIR
#
# Exit 0: passed; 1: failed; 77 (ctest's SKIP_RETURN_CODE): skipped, only when
# the cluster cannot be started (not root, a binary missing, a daemon that
# does not come up). TRAJAUG_SLURM_KEEP=1 keeps the temporary folder.
# (scripts/setup.sh installs slurm-wlm and munge.)
set -u

BIN=${1:?usage: run_slurm_test.sh TRAJAUG_BINARY SOURCE_DIR}
SRC=${2:?usage: run_slurm_test.sh TRAJAUG_BINARY SOURCE_DIR}
CFG="$SRC/configs/tiny.yaml"
WAIT_S=${TRAJAUG_SLURM_WAIT_S:-420}
T=""
DAEMONS=()  # pids, in start order
CLEANED=0

log() { echo "slurm test: $*" >&2; }

# Stops, by pid, what this script started: the jobs (scancel, then the
# processes still running in our folder), slurmd, slurmctld, munged.
cleanup() {
  [ "$CLEANED" = 1 ] && return
  CLEANED=1
  if [ -n "$T" ] && [ -f "$T/slurm.conf" ] && [ ${#DAEMONS[@]} -ge 2 ]; then
    local jobs
    jobs=$(SLURM_CONF="$T/slurm.conf" timeout 10 squeue -h -o %i 2>/dev/null | tr '\n' ' ')
    if [ -n "${jobs// /}" ]; then
      SLURM_CONF="$T/slurm.conf" timeout 10 scancel $jobs 2>/dev/null
      for _ in $(seq 1 20); do
        [ -z "$(SLURM_CONF="$T/slurm.conf" timeout 5 squeue -h -o %i 2>/dev/null)" ] && break
        sleep 0.5
      done
    fi
  fi
  # Job processes left behind (their command lines name our folder).
  if [ -n "$T" ]; then
    local p
    for p in /proc/[0-9]*; do
      p=${p#/proc/}
      [ "$p" = "$$" ] && continue
      if tr '\0' ' ' 2> /dev/null < "/proc/$p/cmdline" | grep -qF -- "$T/"; then
        kill -TERM "$p" 2>/dev/null
      fi
    done
  fi
  local i pid
  for ((i = ${#DAEMONS[@]} - 1; i >= 0; i--)); do
    pid=${DAEMONS[$i]}
    kill -TERM "$pid" 2>/dev/null || continue
    for _ in $(seq 1 40); do
      kill -0 "$pid" 2>/dev/null || break
      sleep 0.25
    done
    kill -KILL "$pid" 2>/dev/null
    wait "$pid" 2>/dev/null
  done
  if [ -n "$T" ]; then
    if [ "${TRAJAUG_SLURM_KEEP:-0}" = 1 ]; then log "kept $T"; else rm -rf "$T"; fi
  fi
}
trap cleanup EXIT
trap 'exit 130' INT TERM

skip() {
  log "SKIPPED: $*"
  cleanup
  exit 77
}

show_logs() {
  local f
  for f in "$T"/slurmctld.log "$T"/slurmd.log "$T"/munge/munged.log; do
    [ -f "$f" ] && { echo "--- tail of $f" >&2; tail -n 15 "$f" >&2; }
  done
  for f in "$T"/submit/logs/*.log; do
    [ -f "$f" ] && grep -q '\[error\]' "$f" && { echo "--- $f" >&2; tail -n 20 "$f" >&2; }
  done
}

die() {
  log "FAILED: $*"
  show_logs
  cleanup
  exit 1
}

# --- What the cluster needs.
[ "$(id -u)" = 0 ] || skip "needs root (munged, slurmctld and slurmd run as root here); run as root or in CI"
for b in munged munge unmunge slurmctld slurmd sbatch squeue scontrol sinfo scancel python3; do
  command -v "$b" > /dev/null || skip "$b is not installed (apt-get install slurm-wlm munge; scripts/setup.sh does)"
done
[ -x "$BIN" ] || die "no trajaug binary at $BIN"
[ -f "$CFG" ] || die "no config at $CFG"

T=$(mktemp -d /tmp/trajaug_slurm.XXXXXX) || skip "cannot make a temporary folder"
chmod 755 "$T"  # munged wants the way to its socket open to all

# --- munge: its own key, socket, pid, log and seed.
mkdir -m 700 "$T/munge" && mkdir -m 755 "$T/sock"
if command -v mungekey > /dev/null; then
  mungekey -c -k "$T/munge/munge.key" 2> "$T/mungekey.log" || skip "mungekey failed: $(cat "$T/mungekey.log")"
else
  dd if=/dev/urandom of="$T/munge/munge.key" bs=1024 count=1 2> /dev/null
fi
chmod 400 "$T/munge/munge.key"
SOCK="$T/sock/munge.socket"
munged -F --force --key-file="$T/munge/munge.key" --socket="$SOCK" --pid-file="$T/munge/munged.pid" \
  --log-file="$T/munge/munged.log" --seed-file="$T/munge/munged.seed" > "$T/munged.out" 2>&1 &
DAEMONS+=($!)
for _ in $(seq 1 40); do
  munge -n -S "$SOCK" 2> /dev/null | unmunge -S "$SOCK" > /dev/null 2>&1 && break
  sleep 0.25
done
munge -n -S "$SOCK" 2> /dev/null | unmunge -S "$SOCK" > /dev/null 2>&1 ||
  skip "munged did not come up: $(tail -n 3 "$T/munged.out" | tr '\n' ' ')"

# --- slurm.conf: this node as it is (slurmd -C), our ports, state in $T.
NODE_LINE=$(slurmd -C 2> /dev/null | grep '^NodeName=' | sed 's/ UpTime=[^ ]*//')
[ -n "$NODE_LINE" ] || skip "slurmd -C does not describe this node"
NODE=$(echo "$NODE_LINE" | sed 's/^NodeName=\([^ ]*\).*/\1/')
CPUS=$(echo "$NODE_LINE" | sed -n 's/.* CPUs=\([0-9]*\).*/\1/p')
read -r PORT_CTLD PORT_D < <(python3 -c '
import socket
s = [socket.socket() for _ in range(2)]
for x in s: x.bind(("127.0.0.1", 0))
print(*[x.getsockname()[1] for x in s])')
[ -n "${PORT_D:-}" ] || skip "found no free ports"
mkdir -p "$T/state" "$T/spool"
touch "$T/plugstack.conf"
cat > "$T/slurm.conf" << EOF
# A single-node test cluster (tests/slurm/run_slurm_test.sh).
ClusterName=trajaugtest
SlurmctldHost=$NODE(127.0.0.1)
SlurmUser=root
SlurmdUser=root
SlurmctldPort=$PORT_CTLD
SlurmdPort=$PORT_D
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$SOCK
StateSaveLocation=$T/state
SlurmdSpoolDir=$T/spool
SlurmctldPidFile=$T/slurmctld.pid
SlurmdPidFile=$T/slurmd.pid
SlurmctldLogFile=$T/slurmctld.log
SlurmdLogFile=$T/slurmd.log
PlugStackConfig=$T/plugstack.conf
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
SchedulerType=sched/backfill
JobCompType=jobcomp/filetxt
JobCompLoc=$T/jobcomp.txt
AccountingStorageType=accounting_storage/none
JobAcctGatherType=jobacct_gather/none
MpiDefault=none
SwitchType=switch/none
ReturnToService=2
$NODE_LINE NodeAddr=127.0.0.1 State=UNKNOWN
PartitionName=test Nodes=$NODE Default=YES MaxTime=INFINITE State=UP
EOF
export SLURM_CONF="$T/slurm.conf"
slurmctld -D -c -f "$SLURM_CONF" > "$T/slurmctld.out" 2>&1 &
DAEMONS+=($!)
slurmd -D -f "$SLURM_CONF" -N "$NODE" > "$T/slurmd.out" 2>&1 &
DAEMONS+=($!)
up=0
for _ in $(seq 1 120); do
  if timeout 5 scontrol ping 2> /dev/null | grep -q 'is UP' &&
    [ "$(timeout 5 sinfo -h -n "$NODE" -o %t 2> /dev/null)" = idle ]; then
    up=1
    break
  fi
  sleep 0.25
done
if [ "$up" != 1 ]; then
  show_logs
  skip "slurmctld and slurmd did not come up (logs above)"
fi
log "cluster up: node $NODE, $CPUS CPUs, slurmctld on port $PORT_CTLD"

# --- The local run, and beside it the same chain as Slurm jobs.
t0=$(date +%s)
"$BIN" --threads 1 --log-level warn --config "$CFG" reproduce --out "$T/local" --no-figures --jobs 1 \
  > "$T/local.log" 2>&1 &
LOCAL=$!
"$BIN" --threads 1 --config "$CFG" reproduce --out "$T/out" --no-figures --slurm "$T/submit" --slurm-mem 512 \
  --slurm-time 15 > "$T/plan.log" 2>&1 || die "reproduce --slurm failed: $(cat "$T/plan.log")"
bash "$T/submit/submit.sh" > "$T/submit.log" 2>&1 || die "submit.sh failed: $(cat "$T/submit.log")"
STAGES=$(wc -l < "$T/submit/jobs.txt")
log "submitted $STAGES jobs"
deadline=$(($(date +%s) + WAIT_S))
while :; do
  queued=$(timeout 10 squeue -h -o %i 2> /dev/null | wc -l)
  [ "$queued" = 0 ] && timeout 10 squeue -h > /dev/null 2>&1 && break
  [ "$(date +%s)" -lt "$deadline" ] || die "the jobs did not finish within $WAIT_S s: $(squeue 2>&1)"
  sleep 1
done
t1=$(date +%s)
wait "$LOCAL" || die "the local run failed: $(tail -n 5 "$T/local.log")"
t2=$(date +%s)
# Every job of ours completed (jobcomp/filetxt: one line per finished job).
while read -r stage job; do
  state=$(grep "^JobId=$job " "$T/jobcomp.txt" | sed -n 's/.* JobState=\([A-Z_]*\).*/\1/p')
  [ "$state" = COMPLETED ] || die "stage $stage (job $job) ended ${state:-without a record}; its log: $(ls "$T"/submit/logs/"$stage".*.log 2> /dev/null)"
done < "$T/submit/jobs.txt"

# --- The same bytes as the local run.
[ -f "$T/out/table1.json" ] || die "the Slurm chain wrote no table1.json"
diff <(sed 's/"wall_s": [^,]*,//' "$T/local/table1.json") <(sed 's/"wall_s": [^,]*,//' "$T/out/table1.json") \
  > "$T/table.diff" || die "table1.json differs from the local run: $(head -n 20 "$T/table.diff")"
# (table1.md and report.html show the wall time, report.html the folder's name.)
diff -r -x logs -x table1.json -x table1.md -x report.html "$T/local" "$T/out" > "$T/out.diff" ||
  die "the outputs differ from the local run: $(head -n 20 "$T/out.diff")"
files=$(find "$T/out" -type f -not -path '*/logs/*' | wc -l)
log "PASSED: $STAGES Slurm jobs completed; table1.json and $files files equal the local run's (Slurm chain $((t1 - t0)) s, both done $((t2 - t0)) s)"
exit 0
