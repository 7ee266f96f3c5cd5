#!/usr/bin/env bash
# The study runner on a real Slurm: starts a single-node Slurm on this machine
# (munged with a key made here, slurmctld and slurmd on 127.0.0.1 with free
# ports, every file in one temporary folder), submits the demo study as a job
# array of N shards with scripts/slurm-study.sbatch (the script docs/run.md
# shows labs), then its merge job, waits (bounded), and checks that every
# subject's outputs and the study's index.html and run.json (as the tasks left
# them, and as the merge job wrote them) equal a run of the same study on this
# machine without Slurm. Stops every daemon it started and
# removes its folder, on failure too.
#
# Usage: scripts/slurm-test.sh [PIVOTAL_BINARY]   (default: build/apps/pivotal)
# Exit codes: 0 equal, 1 a difference or a failed job, 77 skipped: Slurm cannot
# start here (slurm-wlm or munge missing, not root, a daemon that refuses);
# the reason is printed. PIVOTAL_SLURM_SHARDS (3) and PIVOTAL_SLURM_SUBJECTS
# (4: the demo's subject under 4 names, so one shard runs two) size the study;
# PIVOTAL_SLURM_KEEP=1 keeps the folder.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
bin="${1:-${PIVOTAL_BUILD_DIR:-$root/build}/apps/pivotal}"
shards="${PIVOTAL_SLURM_SHARDS:-3}"
subjects="${PIVOTAL_SLURM_SUBJECTS:-4}"
SKIP=77
PATH="$PATH:/usr/sbin:/sbin"
export PATH
# Only this test's Slurm: nothing from a job or a cluster this shell may be in.
while read -r v; do unset "$v"; done < <(compgen -e | grep -E '^(SLURM|SBATCH|SALLOC|SRUN|SQUEUE|SINFO)_' || true)

skip() {
  echo "slurm-test: SKIPPED: $*" >&2
  exit "$SKIP"
}
fail() {
  echo "slurm-test: FAILED: $*" >&2
  exit 1
}

[ -x "$bin" ] || fail "no pivotal binary at $bin"
# docs/run.md shows the job script without its comments: it must be this one.
python3 - "$root/docs/run.md" "$root/scripts/slurm-study.sbatch" <<'EOF' || fail "docs/run.md's job script is not scripts/slurm-study.sbatch"
import re, sys
doc = open(sys.argv[1]).read().split("## On a Slurm cluster", 1)[1]
shown = re.search(r"```bash\n(.*?)```", doc, re.S).group(1).splitlines()
script = [l for l in open(sys.argv[2]).read().splitlines()
          if not l.startswith("#") or l.startswith("#!") or l.startswith("#SBATCH")]
sys.exit(shown != script)
EOF
for c in munged slurmctld slurmd sbatch sinfo scontrol python3; do
  command -v "$c" >/dev/null 2>&1 ||
    skip "$c not found (Debian: apt-get install slurm-wlm munge, as scripts/install-deps.sh does)"
done
[ "$(id -u)" -eq 0 ] || skip "slurmd must run as root to start jobs (running as uid $(id -u))"

start=$(date +%s)
tmp=$(mktemp -d /tmp/pivotal-slurm.XXXXXX)
chmod 700 "$tmp"
pids=()
cleanup() {
  local code=$?
  # Jobs first (slurmctld still answers), then the daemons in reverse order.
  if [ -f "$tmp/slurm.conf" ] && [ "${#pids[@]}" -ge 2 ]; then
    SLURM_CONF="$tmp/slurm.conf" timeout 5 scancel --quiet --user=root 2>/dev/null || true
  fi
  local i
  for ((i = ${#pids[@]} - 1; i >= 0; i--)); do kill "${pids[i]}" 2>/dev/null || true; done
  for ((i = ${#pids[@]} - 1; i >= 0; i--)); do
    local n=0
    while kill -0 "${pids[i]}" 2>/dev/null && [ "$n" -lt 50 ]; do sleep 0.1; n=$((n + 1)); done
    kill -9 "${pids[i]}" 2>/dev/null || true
    wait "${pids[i]}" 2>/dev/null || true
  done
  if [ "$code" -ne 0 ] && [ "$code" -ne "$SKIP" ]; then
    for f in "$tmp"/log/*; do
      [ -f "$f" ] || continue
      echo "--- $f (last 20 lines)" >&2
      tail -n 20 "$f" >&2
    done
  fi
  if [ "${PIVOTAL_SLURM_KEEP:-0}" = "1" ]; then echo "slurm-test: kept $tmp" >&2; else rm -rf "$tmp"; fi
  exit "$code"
}
trap cleanup EXIT
trap 'exit 130' INT
trap 'exit 143' TERM
mkdir -p "$tmp/log" "$tmp/munge" "$tmp/state" "$tmp/spool"

# Logs of a daemon that refused, then skip: Slurm cannot run here.
refused() {
  local what=$1 log
  shift
  for log in "$@"; do [ -s "$log" ] && tail -n 15 "$log" >&2; done
  skip "$what"
}

# --- munge: its own key, socket and files, so no system munged is needed or touched.
sock="$tmp/munge/munge.socket"
if command -v mungekey >/dev/null 2>&1; then
  mungekey --create --keyfile="$tmp/munge/munge.key" >/dev/null 2>&1 || true
fi
[ -s "$tmp/munge/munge.key" ] || dd if=/dev/urandom of="$tmp/munge/munge.key" bs=1024 count=1 status=none
chmod 400 "$tmp/munge/munge.key"
# Each daemon runs under `timeout 300`, so that even a test killed without
# its trap (SIGKILL at CTest's timeout) leaves none behind for long; TERM to
# timeout reaches the daemon.
timeout 300 munged --foreground --force --socket="$sock" --key-file="$tmp/munge/munge.key" \
  --pid-file="$tmp/munge/munged.pid" --log-file="$tmp/log/munged.log" --seed-file="$tmp/munge/munge.seed" \
  --num-threads=2 2>>"$tmp/log/munged.log" &
pids+=($!)
for _ in $(seq 50); do [ -S "$sock" ] && break; sleep 0.1; done
[ -S "$sock" ] || refused "munged did not start" "$tmp/log/munged.log"
if ! munge --socket="$sock" -n 2>/dev/null | unmunge --socket="$sock" >/dev/null 2>&1; then
  refused "munged does not encode and decode a credential" "$tmp/log/munged.log"
fi

# --- slurm.conf: one node (this machine, addressed as 127.0.0.1) with its
# CPUs, two free ports, every path in $tmp. No cgroups (proctrack/linuxproc,
# task/none, jobacct_gather/none): they need a cgroup tree the daemons own,
# which a container or a machine without systemd does not give them.
read -r ctld_port slurmd_port < <(python3 -c '
import socket
s = [socket.socket() for _ in range(2)]
for x in s: x.bind(("127.0.0.1", 0))
print(*[x.getsockname()[1] for x in s])')
host=$(hostname -s)
cpus=$(nproc)
cluster="pivotal$$"
cat >"$tmp/slurm.conf" <<EOF
ClusterName=$cluster
SlurmctldHost=$host(127.0.0.1)
SlurmctldPort=$ctld_port
SlurmdPort=$slurmd_port
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$sock
StateSaveLocation=$tmp/state
SlurmdSpoolDir=$tmp/spool
SlurmctldPidFile=$tmp/slurmctld.pid
SlurmdPidFile=$tmp/slurmd.pid
SlurmctldLogFile=$tmp/log/slurmctld.log
SlurmdLogFile=$tmp/log/slurmd.log
SlurmctldDebug=info
SlurmdDebug=info
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
MpiDefault=none
SwitchType=switch/none
SchedulerType=sched/builtin
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
ReturnToService=2
MinJobAge=600
MailProg=/bin/true
InactiveLimit=0
KillWait=5
NodeName=$host NodeAddr=127.0.0.1 NodeHostname=$host CPUs=$cpus State=UNKNOWN
PartitionName=pivotal Nodes=$host Default=YES MaxTime=10 State=UP
EOF
export SLURM_CONF="$tmp/slurm.conf"
# -D: in the foreground, so that $! is the daemon (its messages also go to the log file).
timeout 300 slurmctld -D -i -f "$SLURM_CONF" >"$tmp/slurmctld.stderr" 2>&1 &
pids+=($!)
timeout 300 slurmd -D -N "$host" -f "$SLURM_CONF" >"$tmp/slurmd.stderr" 2>&1 &
pids+=($!)
state=""
for _ in $(seq 150); do
  kill -0 "${pids[1]}" 2>/dev/null || refused "slurmctld exited" "$tmp/slurmctld.stderr"
  kill -0 "${pids[2]}" 2>/dev/null || refused "slurmd exited" "$tmp/slurmd.stderr"
  state=$(timeout 5 sinfo -h -n "$host" -o %T 2>/dev/null || true)
  [ "$state" = "idle" ] && break
  sleep 0.2
done
[ "$state" = "idle" ] || refused "the node did not become idle within 30 s (state: ${state:-no answer})" "$tmp/slurmctld.stderr" "$tmp/slurmd.stderr"
echo "slurm-test: slurmctld :$ctld_port and slurmd :$slurmd_port up on $host ($cpus CPUs) after $(($(date +%s) - start)) s"

# Ends when every record of job $1 (each task of an array) has ended, printing
# them; fails at the deadline $2 (epoch seconds). slurmctld keeps ended jobs
# for MinJobAge.
wait_job() {
  local rec
  while :; do
    rec=$(scontrol -o show job "$1" 2>/dev/null || true)
    if [ -n "$rec" ] && ! grep -qE 'JobState=(PENDING|CONFIGURING|RUNNING|COMPLETING|SUSPENDED|REQUEUED|RESIZING)' <<<"$rec"; then
      echo "$rec"
      return 0
    fi
    if [ "$(date +%s)" -ge "$2" ]; then
      echo "$rec"
      return 1
    fi
    sleep 0.3
  done
}

# A job that does nothing: where slurmd cannot start jobs (slurmstepd refused
# by the machine), Slurm cannot run here either.
probe=$(sbatch --parsable --time=1 --chdir="$tmp" --output="$tmp/log/probe.out" --wrap=true 2>"$tmp/sbatch.err") ||
  refused "slurmctld refused a job" "$tmp/sbatch.err" "$tmp/log/slurmctld.log"
rec=$(wait_job "${probe%%;*}" $(($(date +%s) + 30))) || refused "a job that does nothing did not end within 30 s:
$rec" "$tmp/log/slurmd.log"
grep -q 'JobState=COMPLETED .*ExitCode=0:0' <<<"$rec" || refused "a job that does nothing failed:
$rec" "$tmp/log/slurmd.log"

# --- The study: configs/demo.json with its paths made absolute (the config is
# written to $tmp) and its subject repeated under $subjects names.
name=$(python3 - "$root/configs/demo.json" "$tmp/study.json" "$subjects" <<'EOF'
import json, os, sys
src, dst, n = sys.argv[1], sys.argv[2], int(sys.argv[3])
here = os.path.dirname(os.path.abspath(src))
def absolute(v):
    if isinstance(v, dict):
        return {k: absolute(x) for k, x in v.items()}
    if isinstance(v, list):
        return [absolute(x) for x in v]
    if isinstance(v, str) and os.path.exists(os.path.join(here, v)):
        return os.path.normpath(os.path.join(here, v))
    return v
c = json.load(open(src))
c.pop("output", None)
c = absolute(c)
one = c["subjects"][0]
c["subjects"] = [dict(one, name=f"{one['name']}{i + 1}") for i in range(n)]
json.dump(c, open(dst, "w"), indent=2)
print(one["name"])
EOF
)

# The same study on this machine, in one process.
set +e
timeout 60 "$bin" run "$tmp/study.json" --out "$tmp/single" --quiet
code=$?
set -e
[ "$code" -eq 0 ] || fail "the run without Slurm exited $code"

# The job array, and the merge job once every task has ended (afterany), as
# docs/run.md shows; the merge job is held until the study's files the tasks
# left have been kept. --time: within the partition's MaxTime (the script
# asks for an hour).
export PIVOTAL="$bin"
# Everything ends within 150 s of the start (CTest's timeout is 240 s).
deadline=$((start + 150))
array=$(sbatch --parsable --array="1-$shards" --time=5 --chdir="$tmp" --output="$tmp/log/shard-%a.out" \
  "$root/scripts/slurm-study.sbatch" "$tmp/study.json" "$tmp/slurm" "$shards")
array=${array%%;*}
merge=$(sbatch --parsable --hold --dependency="afterany:$array" --time=5 --chdir="$tmp" \
  --output="$tmp/log/merge.out" --job-name=pivotal-merge \
  "$root/scripts/slurm-study.sbatch" "$tmp/study.json" "$tmp/slurm")
merge=${merge%%;*}
tasks=$(wait_job "$array" "$deadline") || fail "the array's tasks did not end within 150 s of the start:
$tasks"
# Every task ran on the node and exited 0.
done_ok=$(grep -c 'JobState=COMPLETED .*ExitCode=0:0' <<<"$tasks" || true)
[ "$done_ok" -eq "$shards" ] || fail "$done_ok of $shards array tasks completed with exit 0:
$tasks"
mkdir -p "$tmp/shards-index" "$tmp/single-index"
cp "$tmp/slurm/index.html" "$tmp/slurm/run.json" "$tmp/shards-index/"
cp "$tmp/single/index.html" "$tmp/single/run.json" "$tmp/single-index/"
scontrol release "$merge"
rec=$(wait_job "$merge" "$deadline") || fail "the merge job did not end within 150 s of the start:
$rec"
grep -q 'JobState=COMPLETED .*ExitCode=0:0' <<<"$rec" || fail "the merge job did not exit 0:
$rec"

# Each shard ran its own subjects (I, I+N, ...) and the merge job none.
for ((i = 1; i <= shards; i++)); do
  for ((s = 1; s <= subjects; s++)); do
    line=$(grep -E "^$name$s " "$tmp/log/shard-$i.out" || true)
    if [ $(((s - 1) % shards + 1)) -eq "$i" ]; then
      if [ -z "$line" ] || grep -q skipped <<<"$line"; then fail "shard $i did not run $name$s"; fi
    else
      [ -z "$line" ] || fail "shard $i ran $name$s, another shard's subject"
    fi
  done
done
listed=$(grep -cE "^${name}[0-9]+ " "$tmp/log/merge.out" || true)
skipped=$(grep -cE "^${name}[0-9]+ .*skipped" "$tmp/log/merge.out" || true)
if [ "$listed" -ne "$subjects" ] || [ "$skipped" -ne "$subjects" ]; then
  fail "the merge job ran subjects again ($skipped of $listed listed were skipped)"
fi

# What may differ, and is masked by compare-outputs.py: the output folder's
# path ($tmp/single vs $tmp/slurm, mapped with --root), the times (keys ending
# in _utc, ISO 8601 times in the HTML, the PLUS XML's Date). Both runs use the
# same binary on the same host, so versions, revisions and host match as they are.
python3 "$root/scripts/compare-outputs.py" "$tmp/single" "$tmp/slurm" --root "$tmp/single=$tmp/slurm" ||
  fail "the Slurm run's outputs differ from the run without Slurm"
# The study's files as the tasks left them (the last to rename its files
# wrote them again while another task's subjects changed) are complete too.
python3 "$root/scripts/compare-outputs.py" "$tmp/single-index" "$tmp/shards-index" --root "$tmp/single=$tmp/slurm" ||
  fail "the index the shards left differs from the run without Slurm"
echo "slurm-test: $shards shards (and the merge job) wrote the same $subjects subjects and index as one run, in $(($(date +%s) - start)) s"
