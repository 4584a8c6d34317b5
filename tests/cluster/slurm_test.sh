#!/usr/bin/env bash
# The workflow on a real Slurm cluster: bring up a single-node cluster from
# Debian's packages (munge, slurmctld, slurmd; no accounting database), run
# the CI configuration on some of its datasets (every method, every seed)
# through pipelines/profiles/slurm into results/slurm, check that every job
# went through Slurm, and that its metrics.json equals that of the CI
# configuration run locally on every key of those datasets and every claim
# verdict, except the volatile timing/memory ones and timing verdicts moving
# to or from inconclusive (reports/diff.py). The daemons are stopped at the end, also
# on failure or interrupt.
#
#   bash tests/cluster/slurm_test.sh            # or: make slurm-test
#
# Needs root (apt-get, daemons) and Debian's packages (apt-get install runs
# unless the daemons are already installed). No systemd: the daemons run in
# the foreground as children of this script, with every file (munge key and
# socket, state, logs) in a private temporary folder except slurm.conf,
# which jobs need at /etc/slurm/slurm.conf (a previous one is put back), on the
# standard ports 6817/6818 of 127.0.0.1 (SLURM_TEST_PORT overrides 6817; the
# next port is slurmd's). Environment:
#   MRSLAM_DATA_ROOT     the real data (as for make ci-report)
#   SLURM_TEST_RESULTS   results folder of the Slurm run (default results/slurm)
#   SLURM_TEST_KEEP=1    keep the temporary folder (logs, state)
#   SLURM_TEST_REFERENCE the local run's metrics.json to compare with (default:
#                        run the CI configuration locally into <results>-local)
#   SLURM_TEST_SNAKEFILE the Snakefile to run (default: the repository's)
#   SLURM_TEST_DATASETS  the CI datasets run through Slurm (default "vicon_lab
#                        landmark_field": every method and claim, within CI's
#                        time; each Slurm job costs seconds of start-up)
# Cluster logs (slurmctld, slurmd, job completions, the
# Snakemake log) are copied to <results>.cluster/ for inspection, next to the
# executor's per-job logs (slurm-logs/rule_<rule>/<wildcards>/<job id>.log).
set -euo pipefail
cd "$(dirname "$0")/../.."
REPO=$(pwd)
PY=$REPO/.venv/bin/python
RESULTS=${SLURM_TEST_RESULTS:-results/slurm}
DATASETS=${SLURM_TEST_DATASETS:-vicon_lab landmark_field}
PORT=${SLURM_TEST_PORT:-6817}
T0=$(date +%s)
phase() { echo "== [$(( $(date +%s) - T0 )) s] $*"; }
die() { echo "slurm-test: FAILED: $*" >&2; exit 1; }

[ "$(id -u)" = 0 ] || die "needs root (apt-get, munged, slurmd)"

# --- 1. packages -----------------------------------------------------------
if ! command -v slurmctld >/dev/null || ! command -v slurmd >/dev/null \
   || ! command -v munged >/dev/null || ! command -v sbatch >/dev/null; then
  phase "installing slurmctld slurmd slurm-client munge (Debian)"
  # Keep the packages' init scripts from starting daemons with the default
  # configuration (where no policy says so already).
  POLICY_ADDED=
  if [ ! -e /usr/sbin/policy-rc.d ]; then
    printf '#!/bin/sh\nexit 101\n' > /usr/sbin/policy-rc.d
    chmod 755 /usr/sbin/policy-rc.d
    POLICY_ADDED=1
  fi
  apt-get update -qq
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends \
    slurmctld slurmd slurm-client munge >/dev/null
  [ -n "$POLICY_ADDED" ] && rm -f /usr/sbin/policy-rc.d
fi
make --no-print-directory env >/dev/null
"$PY" -c 'import snakemake_executor_plugin_slurm' \
  || die "snakemake-executor-plugin-slurm is not in .venv (make env installs requirements.lock)"

# --- preflight: will the jobs see the run's configuration? ---------------------
# Every Slurm job re-reads the workflow with `--configfiles <config>` but
# without `--replace-workflow-config` (Snakemake 9.27.1 does not pass it on),
# so an unconditional `configfile: "pipelines/config.yaml"` in the Snakefile
# is merged into the job's configuration: methods of config.yaml that
# config.ci.yaml lacks reappear and the report job waits for evaluations
# nobody scheduled. Fail here, in seconds, rather than after the run.
SNAKEFILE=${SLURM_TEST_SNAKEFILE:-$REPO/Snakefile}
"$PY" - "$SNAKEFILE" <<'EOF'
import sys
import yaml
from snakemake.utils import update_config
snakefile = open(sys.argv[1]).read()
ci = yaml.safe_load(open("pipelines/config.ci.yaml"))
merged = yaml.safe_load(open("pipelines/config.yaml"))
update_config(merged, ci)
if merged != ci and "overwrite_configfiles" not in snakefile:
    extra = sorted(set(merged["methods"]) - set(ci["methods"]))
    sys.exit("slurm-test: FAILED (preflight): the Slurm jobs would merge pipelines/config.yaml into "
             f"pipelines/config.ci.yaml (extra methods {extra}); the Snakefile needs\n"
             "    if not workflow.overwrite_configfiles:\n        configfile: \"pipelines/config.yaml\"\n"
             "(or config.ci.yaml every method of config.yaml)")
EOF

# --- 2. the local reference --------------------------------------------------
# The same CI configuration with the local executor, run now, so that both
# runs see the same code (a results/ci made before the last code change may
# differ in the last digits). SLURM_TEST_REFERENCE=<metrics.json> reuses a
# report made from the same checkout instead (CI: results/ci/report/metrics.json
# right after `make ci-report`).
if [ -n "${SLURM_TEST_REFERENCE:-}" ]; then
  LOCAL_METRICS=$SLURM_TEST_REFERENCE
  phase "local reference: $LOCAL_METRICS"
else
  LOCAL_RESULTS=$RESULTS-local
  LOCAL_METRICS=$LOCAL_RESULTS/report/metrics.json
  phase "local reference: the CI configuration into $LOCAL_RESULTS (local executor)"
  rm -rf "$LOCAL_RESULTS"
  "$REPO/.venv/bin/snakemake" --cores 2 --show-failed-logs --rerun-incomplete \
    --configfile pipelines/config.ci.yaml --replace-workflow-config \
    --config results="$LOCAL_RESULTS" >"/tmp/slurm-test-local.$$.log" 2>&1 \
    || { tail -50 "/tmp/slurm-test-local.$$.log"; die "local reference run"; }
  rm -f "/tmp/slurm-test-local.$$.log"
fi
[ -f "$LOCAL_METRICS" ] || die "no $LOCAL_METRICS"

# --- 3. a private single-node cluster -----------------------------------------
for p in "$PORT" $((PORT + 1)); do
  if (exec 3<>"/dev/tcp/127.0.0.1/$p") 2>/dev/null; then
    die "port $p is in use (another Slurm?); set SLURM_TEST_PORT"
  fi
done
rm -rf "$RESULTS.cluster"
mkdir -p "$RESULTS.cluster"
SLURM_LOGS=$REPO/$RESULTS.cluster/slurm-logs
W=$(mktemp -d /tmp/mrslam-slurm.XXXXXX)
chmod 755 "$W"
mkdir -p "$W/munge" "$W/run" "$W/log" "$W/state" "$W/spool"
chmod 700 "$W/munge"
PIDS=()
SMK_PID=
CONF_WRITTEN=
CONF_MOVED=
cleanup() {
  rc=$?
  set +e
  if [ -n "${SMK_PID:-}" ]; then
    kill -TERM "$SMK_PID" 2>/dev/null   # timeout passes it on to Snakemake
  fi
  if [ -n "${SLURM_CONF:-}" ] && [ -f "${SLURM_CONF}" ]; then
    # our private cluster only runs our jobs
    scancel --quiet --user=root 2>/dev/null
    for _ in $(seq 20); do
      [ -z "$(squeue --noheader --states=PENDING,RUNNING,COMPLETING 2>/dev/null)" ] && break
      sleep 1
    done
    mkdir -p "$REPO/$RESULTS.cluster"
    cp "$W/log/"*.log "$W/etc/slurm.conf" "$REPO/$RESULTS.cluster/" 2>/dev/null
  fi
  # stop the daemons in reverse order of start, each by its own pid
  for (( i=${#PIDS[@]}-1; i>=0; i-- )); do
    kill -TERM "${PIDS[i]}" 2>/dev/null
  done
  if [ -n "${SMK_PID:-}" ]; then
    for _ in $(seq 20); do kill -0 "$SMK_PID" 2>/dev/null || break; sleep 1; done
    kill -KILL "$SMK_PID" 2>/dev/null
  fi
  for pid in "${PIDS[@]}"; do
    for _ in $(seq 30); do kill -0 "$pid" 2>/dev/null || break; sleep 0.5; done
    kill -KILL "$pid" 2>/dev/null
    wait "$pid" 2>/dev/null
  done
  if [ -n "$CONF_WRITTEN" ]; then
    rm -f /etc/slurm/slurm.conf
    [ -n "$CONF_MOVED" ] && mv /etc/slurm/slurm.conf.before-slurm-test /etc/slurm/slurm.conf
  fi
  if [ "${SLURM_TEST_KEEP:-0}" = 1 ]; then echo "kept $W"; else rm -rf "$W"; fi
  echo "== [$(( $(date +%s) - T0 )) s] daemons stopped; slurm-test exit $rc"
  exit $rc
}
trap cleanup EXIT
trap 'exit 130' INT TERM

phase "starting munged, slurmctld, slurmd in $W"
mungekey --create --keyfile "$W/munge/munge.key"
munged --foreground --key-file="$W/munge/munge.key" --socket="$W/run/munge.socket" \
  --pid-file="$W/run/munged.pid" --log-file="$W/log/munged.log" \
  --seed-file="$W/state/munged.seed" >"$W/log/munged.out" 2>&1 &
PIDS+=($!)
for _ in $(seq 50); do [ -S "$W/run/munge.socket" ] && break; sleep 0.2; done
munge --socket="$W/run/munge.socket" -n | unmunge --socket="$W/run/munge.socket" >/dev/null \
  || die "munge does not work (see $W/log/munged.log)"

HOST=$(hostname -s)
# The node as slurmd sees it (CPUs, sockets, cores, RealMemory in MB).
NODE_HW=$(slurmd -C | head -1 | sed 's/^NodeName=[^ ]* //')
mkdir -p "$W/etc"
cat >"$W/etc/slurm.conf" <<EOF
# single-node test cluster of tests/cluster/slurm_test.sh
ClusterName=mrslam-test
SlurmctldHost=$HOST(127.0.0.1)
SlurmctldPort=$PORT
SlurmdPort=$((PORT + 1))
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$W/run/munge.socket
StateSaveLocation=$W/state
SlurmdSpoolDir=$W/spool
SlurmctldPidFile=$W/run/slurmctld.pid
SlurmdPidFile=$W/run/slurmd.pid
SlurmctldLogFile=$W/log/slurmctld.log
SlurmdLogFile=$W/log/slurmd.log
SlurmctldDebug=info
SlurmdDebug=info
MailProg=/bin/true
MpiDefault=none
# no cgroups here: plain process tracking, CPU binding by affinity
ProctrackType=proctrack/linuxproc
TaskPlugin=task/affinity
SwitchType=switch/none
SchedulerType=sched/backfill
# cores and memory are both consumable: a job's --mem counts against the node
SelectType=select/cons_tres
SelectTypeParameters=CR_Core_Memory
ReturnToService=2
# No slurmdbd: sacct has nothing to read, so the executor polls squeue,
# which sees a finished job for MinJobAge seconds (must be >= 3 x the
# executor's first status-check delay).
AccountingStorageType=accounting_storage/none
MinJobAge=300
JobAcctGatherType=jobacct_gather/none
# Every finished job, one line each: the proof that jobs went through Slurm.
JobCompType=jobcomp/filetxt
JobCompLoc=$W/log/jobcomp.log
NodeName=$HOST NodeAddr=127.0.0.1 $NODE_HW State=UNKNOWN
PartitionName=main Nodes=$HOST Default=YES MaxTime=INFINITE State=UP
EOF
# Jobs must find the configuration at the standard path: the executor's job
# step drops SLURM_* variables, SLURM_CONF among them, before its inner srun.
# An existing /etc/slurm/slurm.conf is put back at the end.
mkdir -p /etc/slurm
if [ -e /etc/slurm/slurm.conf ] && ! grep -q '^# single-node test cluster of tests/cluster/slurm_test.sh' /etc/slurm/slurm.conf; then
  mv /etc/slurm/slurm.conf "/etc/slurm/slurm.conf.before-slurm-test"
  CONF_MOVED=1
fi
cp "$W/etc/slurm.conf" /etc/slurm/slurm.conf
CONF_WRITTEN=1
export SLURM_CONF=/etc/slurm/slurm.conf
slurmctld -D -i >"$W/log/slurmctld.out" 2>&1 &
PIDS+=($!)
slurmd -D >"$W/log/slurmd.out" 2>&1 &
PIDS+=($!)
for i in $(seq 60); do
  state=$(sinfo --noheader --nodes="$HOST" --format=%t 2>/dev/null || true)
  [ "$state" = idle ] && break
  [ "$i" = 60 ] && { tail -20 "$W/log/slurmctld.log" "$W/log/slurmd.log"; die "node $HOST not idle ($state)"; }
  sleep 1
done
sinfo --Node --long
timeout 60 srun --ntasks=1 --mem=100 --time=1 true || die "srun smoke test"

# --- 4. the CI configuration through the Slurm profile ------------------------
phase "CI configuration on $DATASETS through pipelines/profiles/slurm into $RESULTS"
rm -rf "$RESULTS"
SMK_LOG=$W/log/snakemake.log
set +e
# --slurm-status-command squeue: no accounting here (see slurm.conf);
# the first status check after 5 s instead of 40 s keeps the test short.
# (in the background, so that an interrupt reaches the cleanup at once)
SLURM_CONFIG=$W/config.slurm.yaml
"$PY" - "$SLURM_CONFIG" $DATASETS <<'EOF'
import sys
import yaml
cfg = yaml.safe_load(open("pipelines/config.ci.yaml"))
unknown = sorted(set(sys.argv[2:]) - set(cfg["datasets"]))
if unknown:
    sys.exit(f"slurm-test: SLURM_TEST_DATASETS {unknown} are not datasets of pipelines/config.ci.yaml")
cfg["datasets"] = sys.argv[2:]
open(sys.argv[1], "w").write(yaml.safe_dump(cfg, sort_keys=False))
EOF
timeout 3600 "$REPO/.venv/bin/snakemake" --snakefile "$SNAKEFILE" --profile pipelines/profiles/slurm \
  --configfile "$SLURM_CONFIG" --replace-workflow-config \
  --config results="$RESULTS" \
  --slurm-status-command squeue --slurm-init-seconds-before-status-checks 5 \
  --slurm-logdir "$SLURM_LOGS" >"$SMK_LOG" 2>&1 &
SMK_PID=$!
wait $SMK_PID
SMK_RC=$?
SMK_PID=
set -e
if [ $SMK_RC != 0 ]; then
  tail -60 "$SMK_LOG"
  die "snakemake with the Slurm profile exited $SMK_RC"
fi
tail -3 "$SMK_LOG"

# --- 5. checks ----------------------------------------------------------------
phase "checking the Slurm jobs and the metrics"
RUN_ID=$(sed -n 's/.*SLURM run ID: \([A-Za-z0-9_-]*\).*/\1/p' "$SMK_LOG" | head -1)
[ -n "$RUN_ID" ] || die "no 'SLURM run ID' in the Snakemake log"
"$PY" - "$RUN_ID" "$W/log/jobcomp.log" "$SLURM_LOGS" "$RESULTS" "$LOCAL_METRICS" "$SMK_LOG" $DATASETS <<'EOF'
import json, math, re, sys
from collections import defaultdict
from pathlib import Path

from mrslam.reports.aggregate import is_volatile
from mrslam.reports.diff import tolerated_verdict_move

run_id, jobcomp, slurm_logs, results, local_metrics, smk_log = sys.argv[1:7]
datasets = set(sys.argv[7:])
failures = []

# Jobs Slurm ran for this workflow run: the executor names every job after
# the run id; jobcomp/filetxt logs each finished job with its state and TRES.
jobs = {}
for line in Path(jobcomp).read_text().splitlines():
    f = dict(re.findall(r"(\w+)=(\S*)", line))
    if f.get("Name") == run_id:
        jobs[f["JobId"]] = f
# Which rule each Slurm job was: the executor's per-job log files,
# <logdir>/rule_<rule>/<wildcards>/<slurm job id>.log
rule_of = {p.stem: p.relative_to(slurm_logs).parts[0].removeprefix("rule_")
           for p in Path(slurm_logs).rglob("*.log")}
submitted = set(re.findall(r"SLURM jobid[: ]+(\d+)", Path(smk_log).read_text()))
benchmarks = sorted(Path(results, "benchmarks").rglob("*.tsv"))
by_rule = defaultdict(list)
for jid, f in sorted(jobs.items(), key=lambda kv: int(kv[0])):
    by_rule[rule_of.get(jid, "?")].append(f"{jid}[{f['JobState']},{f['Tres']},{f['TimeLimit']}]")
print(f"Slurm run {run_id}: {len(jobs)} jobs in the job-completion log, "
      f"{len(submitted)} submissions in the Snakemake log, {len(benchmarks)} benchmark files")
for rule, items in sorted(by_rule.items()):
    print(f"  {rule:<20} {len(items):>3} jobs: {items[0]}" + (f" ... {items[-1]}" if len(items) > 1 else ""))
bad = {j: f["JobState"] + " " + f.get("ExitCode", "") for j, f in jobs.items()
       if f["JobState"] != "COMPLETED" or f.get("ExitCode") != "0:0"}
if bad:
    failures.append(f"jobs not COMPLETED 0:0: {bad}")
if not jobs or len(jobs) != len(benchmarks):
    failures.append(f"{len(jobs)} Slurm jobs for {len(benchmarks)} workflow jobs (benchmark files)")
if submitted and submitted != set(jobs):
    failures.append(f"submitted {sorted(submitted - set(jobs))} not in the completion log")
if "?" in by_rule:
    failures.append(f"Slurm jobs without a per-rule log: {by_rule['?']}")

# Every job must have planned with the run's configuration, not a merge.
merged = [str(p) for p in Path(slurm_logs).rglob("*.log") if "is extended by additional config" in p.read_text()]
if merged:
    failures.append(f"{len(merged)} jobs merged pipelines/config.yaml into the run's configuration, e.g. {merged[0]}")

# metrics.json: every key of the datasets run and every claim verdict on
# them the same, every non-volatile value identical. The overall verdicts
# and those on datasets the Slurm run leaves out differ by design.
def ours(key):
    parts = key.split(".")
    return parts[0] in datasets or (parts[0] == "claims" and len(parts) == 4 and parts[2] in datasets)


local_all = json.loads(Path(local_metrics).read_text())
local = {k: v for k, v in local_all.items() if ours(k)}
slurm = {k: v for k, v in json.loads(Path(results, "report", "metrics.json").read_text()).items() if ours(k)}
if set(local) != set(slurm):
    failures.append(f"keys differ: only local {sorted(set(local) - set(slurm))[:10]}, "
                    f"only slurm {sorted(set(slurm) - set(local))[:10]}")
compared = volatile = moved = 0
diffs = []
for key in sorted(set(local) & set(slurm)):
    if is_volatile(key):
        volatile += 1
        continue
    compared += 1
    a, b = local[key], slurm[key]
    same = a == b or (isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b))
    if not same and tolerated_verdict_move(key, a, b, local_all):
        moved += 1
        print(f"Timing verdict moved (machine-dependent, not failing): {key}: local {a!r} slurm {b!r}")
    elif not same:
        diffs.append(f"{key}: local {a!r} slurm {b!r}")
print(f"metrics.json: {len(local)} keys; {compared} compared, {len(diffs)} differ; "
      f"{volatile} volatile (timing/memory) skipped; {moved} timing verdicts moved")
if diffs:
    failures.append("metrics differ:\n  " + "\n  ".join(diffs[:20]))
if not compared:
    failures.append("no metric compared")
if failures:
    print("FAILED:\n" + "\n".join(failures))
    sys.exit(1)
print("slurm-test: all jobs went through Slurm; metrics identical to the local run")
EOF
phase "done"
