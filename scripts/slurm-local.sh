#!/usr/bin/env bash
# A single-node Slurm on localhost, from the Debian packages, running the
# control-law benchmark as a 4-task job array (`bench control --shard auto`)
# and the merge as a job that depends on it; then the merged report is
# compared with the same benchmark run unsharded here.
#
#   bash scripts/slurm-local.sh            # from the project root, as root
#
# Exit 0: the merge equals the unsharded run. 1: it does not, or a job
# failed. 77: Slurm could not be installed or started on this machine
# (not root, no packages, daemons that do not come up): nothing was
# compared. The daemons run from a scratch directory with their own
# slurm.conf (SLURM_CONF) and are stopped at the end; /etc/slurm is not
# touched. Needs target/release/surfvib (or SURFVIB=path).
set -euo pipefail
cd "$(dirname "$0")/.."

SURFVIB=$(realpath "${SURFVIB:-target/release/surfvib}")
TASKS=4
work=$(mktemp -d /tmp/surfvib-slurm.XXXXXX)
say() { printf 'slurm-local: %s\n' "$*"; }
skip() { say "SKIP: $*"; exit 77; }
fail() { say "FAILED: $*"; exit 1; }

[ -x "$SURFVIB" ] || fail "no surfvib at $SURFVIB (cargo build --release first)"

# The benchmark every shard runs a slice of: small enough for seconds.
BENCH=(bench control
  --scenarios "$PWD/configs/scenarios/01-paper-baseline.toml" "$PWD/configs/scenarios/10-faults.toml"
  --duration 2 --seeds 2 --laws fixed,adaptive --amplitudes 10,30 --frequencies 5,10 --jobs 1)

# ---- packages ----
if ! command -v slurmctld >/dev/null || ! command -v slurmd >/dev/null || ! command -v munged >/dev/null; then
  [ "$(id -u)" = 0 ] || skip "slurm-wlm and munge are not installed and this is not root"
  say "installing slurm-wlm and munge (Debian packages)"
  export DEBIAN_FRONTEND=noninteractive
  apt-get install -y -q slurm-wlm munge >"$work/apt.log" 2>&1 \
    || { apt-get update -q >>"$work/apt.log" 2>&1 && apt-get install -y -q slurm-wlm munge >>"$work/apt.log" 2>&1; } \
    || skip "apt-get install slurm-wlm munge failed (log: $work/apt.log)"
fi
[ "$(id -u)" = 0 ] || skip "the daemons need root here"

# ---- munge (Slurm's authentication) ----
# At the end: the jobs cancelled, the daemons stopped (and waited for),
# the scratch directory removed unless something failed (its logs say why).
stop() {
  local rc=$?
  set +e
  [ -n "${SLURM_CONF:-}" ] && scancel --user=root >/dev/null 2>&1
  local pids=()
  for f in "$work/slurmd.pid" "$work/slurmctld.pid"; do
    [ -f "$f" ] && pids+=("$(cat "$f")")
  done
  [ -n "${munged_started:-}" ] && pids+=($(pgrep -x munged))
  [ ${#pids[@]} -gt 0 ] && kill "${pids[@]}" 2>/dev/null
  for _ in $(seq 50); do
    kill -0 "${pids[@]}" 2>/dev/null || break
    sleep 0.2
  done
  if [ "$rc" = 0 ]; then rm -rf "$work"; else say "logs kept in $work"; fi
}
trap stop EXIT
if ! pgrep -x munged >/dev/null; then
  [ -f /etc/munge/munge.key ] || { mungekey --create >/dev/null 2>&1 || /usr/sbin/create-munge-key -f >/dev/null 2>&1; } \
    || skip "cannot create /etc/munge/munge.key"
  chown munge:munge /etc/munge/munge.key 2>/dev/null || true
  mkdir -p /run/munge /var/log/munge /var/lib/munge
  chown munge:munge /run/munge /var/log/munge /var/lib/munge 2>/dev/null || true
  runuser -u munge -- /usr/sbin/munged >"$work/munged.log" 2>&1 || skip "munged does not start ($(cat "$work/munged.log"))"
  munged_started=1
fi
munge -n | unmunge >/dev/null 2>&1 || skip "munge does not authenticate on this machine"

# ---- slurm.conf: this host, all its CPUs, one partition ----
host=$(hostname -s)
node=$(slurmd -C 2>/dev/null | head -1 | sed 's/ UpTime=.*//')
[ -n "$node" ] || skip "slurmd -C prints no node line"
mkdir -p "$work/state" "$work/spool" "$work/shards"
cat >"$work/slurm.conf" <<EOF
ClusterName=surfvib-local
SlurmctldHost=$host
SlurmUser=root
AuthType=auth/munge
StateSaveLocation=$work/state
SlurmdSpoolDir=$work/spool
SlurmctldPidFile=$work/slurmctld.pid
SlurmdPidFile=$work/slurmd.pid
SlurmctldLogFile=$work/slurmctld.log
SlurmdLogFile=$work/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
MpiDefault=none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
ReturnToService=2
$node State=UNKNOWN
PartitionName=local Nodes=$host Default=YES MaxTime=INFINITE State=UP
EOF
export SLURM_CONF="$work/slurm.conf"
slurmctld -f "$SLURM_CONF" >"$work/slurmctld.out" 2>&1 || skip "slurmctld does not start (see $work/slurmctld.log)"
slurmd -f "$SLURM_CONF" >"$work/slurmd.out" 2>&1 || skip "slurmd does not start (see $work/slurmd.log)"
for _ in $(seq 60); do
  state=$(sinfo -h -n "$host" -o %T 2>/dev/null | head -1 || true)
  [ "$state" = idle ] && break
  sleep 1
done
[ "${state:-}" = idle ] || skip "the node is '${state:-unknown}', not idle, after 60 s (see $work/slurmd.log)"
say "Slurm up: node $host idle ($(sinfo --version))"

# ---- the array and the dependent merge ----
cat >"$work/shard.sbatch" <<EOF
#!/usr/bin/env bash
#SBATCH --job-name=surfvib-shard
#SBATCH --array=0-$((TASKS - 1))
#SBATCH --cpus-per-task=1
#SBATCH --output=$work/shards/shard-%a.log
exec "$SURFVIB" ${BENCH[*]@Q} --shard auto --json >"$work/shards/shard-\$SLURM_ARRAY_TASK_ID.json"
EOF
array=$(sbatch --parsable "$work/shard.sbatch")
say "submitted the array: job $array (tasks 0-$((TASKS - 1)))"
merge=$(sbatch --parsable --wait --dependency=afterok:"$array" --job-name=surfvib-merge \
  --output="$work/merge.log" \
  --wrap "\"$SURFVIB\" bench merge $work/shards/shard-*.json --json --out $work/merged >$work/merged.json") \
  || fail "the merge job did not succeed (log: $work/merge.log; shards: $(cat "$work"/shards/*.log 2>/dev/null | tail -5))"
say "merge job $merge done"
for i in $(seq 0 $((TASKS - 1))); do
  grep -q "shard $((i + 1))/$TASKS (SLURM_ARRAY_TASK_ID=$i" "$work/shards/shard-$i.log" \
    || fail "task $i did not take shard $((i + 1))/$TASKS from Slurm: $(cat "$work/shards/shard-$i.log")"
done

# ---- the same benchmark unsharded, compared ----
"$SURFVIB" "${BENCH[@]}" --json >"$work/whole.json"
python3 - "$work/merged.json" "$work/whole.json" <<'EOF'
import json, sys
merged, whole = (json.load(open(p)) for p in sys.argv[1:3])
keys = ["settings", "runs", "scenarios", "target", "safe_definition"]
bad = [k for k in keys if merged.get(k) != whole.get(k)]
if bad:
    sys.exit(f"slurm-local: FAILED: the merge differs from the unsharded run in {bad}")
print(f"slurm-local: the merge of {len(merged['runs'])} runs from the array equals the unsharded run ({', '.join(keys)})")
EOF
say "ok"
