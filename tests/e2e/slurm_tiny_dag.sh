#!/usr/bin/env bash
# End-to-end through Slurm (make test-slurm): a single-node cluster on this machine
# (scripts/slurm-local), the tiny DAG with LAUNCH=slurm against the same DAG run locally, state
# hash by state hash, then what a user relies on: every stage's event names its Slurm job, a
# failing stage fails its make target with the stage's one-line error and no checkpoint, a
# cancelled job fails its target and leaves no checkpoint and make resumes, a sweep's shared
# stages run once, the side studies rate-ladder and rate-check and make ensemble give the local
# tables, and without a cluster LAUNCH=slurm stops at once with one line. The cluster
# is down at the end, with no daemon left. Needs root (the Slurm daemons); installs slurm-wlm
# and munge when they are missing.
#   tests/e2e/slurm_tiny_dag.sh SOURCE_DIR BUILD_DIR [PYTHON]
set -euo pipefail
src=$(cd "$1" && pwd)
build=$(cd "$2" && pwd)
python=${3:-/usr/bin/python3}
bin=$build/bin
work=$(mktemp -d)
# munged wants every folder above its socket searchable by all.
chmod 755 "$work"
# A cluster of the test's own, beside any the user runs: its folder and ports.
export SLURM_LOCAL_DIR=$work/cluster
export SLURM_LOCAL_PORT=${SLURM_TEST_PORT:-6827}
# Nothing of an enclosing Slurm job or cluster (the launcher must find the local cluster
# itself), nor of an enclosing make (its LAUNCH or RUNS would reach the makes below).
for v in $(compgen -e); do
  case $v in SLURM_LOCAL_*) ;; SLURM_*|SRUN_*) unset "$v" ;; esac
done
unset LAUNCH MAKEFLAGS MFLAGS MAKELEVEL MAKEFILES
cleanup() {
  "$src/scripts/slurm-local" down >/dev/null 2>&1 || true
  if [ -n "${KEEP_WORK:-}" ]; then echo "kept $work" >&2; else rm -rf "$work"; fi
}
trap cleanup EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }
cd "$src"
mk() { make --no-print-directory -j2 BUILD="$build" PYTHON="$python" "$@"; }
now() { date +%s.%N; }
seconds() { "$python" -c "import sys; print(f'{float(sys.argv[2]) - float(sys.argv[1]):.1f}')" "$@"; }
# "checkpoint state-hash slurm-job-id" per ok event of an events.jsonl, sorted.
events_of() {
  "$python" - "$1" <<'EOF'
import json, os, sys
for line in open(sys.argv[1], encoding="utf-8"):
    event = json.loads(line)
    if event.get("status") == "ok":
        print(os.path.basename(event["output"]), event["output_state_hash"],
              event.get("slurm_job_id", "-"), event.get("slurm_node", "-"))
EOF
}
state_hash() {
  "$bin/dem-inspect" "$1" --json | "$python" -c 'import json,sys; print(json.load(sys.stdin)["state_hash"])'
}
no_temporaries() {  # folder
  if compgen -G "$1/*.tmp.*" >/dev/null; then fail "temporaries left in $1: $(ls "$1"/*.tmp.*)"; fi
}

# --- The cluster: up (twice is harmless), found by the launcher without SLURM_CONF.
t0=$(now)
line=$(scripts/slurm-local up)
[ "$line" = "export SLURM_CONF=$SLURM_LOCAL_DIR/etc/slurm.conf" ] || fail "up printed: $line"
[ "$(scripts/slurm-local up 2>/dev/null)" = "$line" ] || fail "a second up did not report the same cluster"
scripts/slurm-local status >/dev/null || fail "status does not say up after up"
conf=$SLURM_LOCAL_DIR/etc/slurm.conf
echo "cluster up in $(seconds "$t0" "$(now)") s"

# --- The tiny DAG locally and through Slurm: the same checkpoints, bit for bit.
t0=$(now)
mk run-experiment EXP=tiny RUNS="$work/local" >"$work/local.log" 2>&1 || { cat "$work/local.log"; fail "local DAG failed"; }
t1=$(now)
mk run-experiment EXP=tiny RUNS="$work/slurm" LAUNCH=slurm >"$work/slurm.log" 2>&1 ||
  { cat "$work/slurm.log"; fail "DAG through Slurm failed"; }
t2=$(now)
echo "tiny DAG, make -j2: local $(seconds "$t0" "$t1") s, through Slurm $(seconds "$t1" "$t2") s"
[ "$(grep -c '^pipeline/make/launch-stage --job-name tiny/' "$work/slurm.log")" -eq 16 ] ||
  fail "expected 16 stage commands through pipeline/make/launch-stage"
if grep -q 'launch-stage' "$work/local.log"; then fail "LAUNCH=local went through the launcher"; fi
events_of "$work/local/tiny/events.jsonl" | sort > "$work/local.events"
events_of "$work/slurm/tiny/events.jsonl" | sort > "$work/slurm.events"
[ "$(wc -l < "$work/slurm.events")" -eq 16 ] || fail "expected 16 ok events through Slurm"
[ "$(grep -vc '"slurm_job_id":"[0-9]' "$work/slurm/tiny/events.jsonl")" -eq 0 ] ||
  fail "an event of the run through Slurm has no slurm_job_id"
diff <(cut -d' ' -f1,2 "$work/local.events") <(cut -d' ' -f1,2 "$work/slurm.events") ||
  fail "state hashes differ between the local run and the run through Slurm"
if awk '$3 == "-" || $4 == "-"' "$work/slurm.events" | grep -q .; then
  fail "events without slurm_job_id or slurm_node: $(awk '$3 == "-"' "$work/slurm.events")"
fi
[ "$(cut -d' ' -f3 "$work/slurm.events" | sort -u | wc -l)" -eq 16 ] || fail "expected 16 distinct Slurm jobs"
if grep -q slurm_job_id "$work/local/tiny/events.jsonl"; then fail "a local stage names a Slurm job"; fi
for f in "$work"/slurm/tiny/*.h5; do
  [ "$(state_hash "$f")" = "$(state_hash "$work/local/tiny/$(basename "$f")")" ] ||
    fail "dem-inspect state hash differs for $(basename "$f")"
done
if mk -n run-experiment EXP=tiny RUNS="$work/slurm" LAUNCH=slurm | grep -q 'bin/dem-'; then
  fail "a second make through Slurm would re-run stages"
fi

# --- A failing stage (a bad --set): the make target fails with the stage's one line.
if mk run-experiment EXP=tiny RUNS="$work/slurm" LAUNCH=slurm SEED=-1 >"$work/bad.log" 2>&1; then
  fail "a stage with numerics.seed=-1 succeeded through Slurm"
fi
grep -q "^dem-specimen: error: override 'numerics.seed=-1'" "$work/bad.log" ||
  fail "the stage's error line is not shown: $(cat "$work/bad.log")"
grep -q '^make: \*\*\* .*specimen.h5\] Error' "$work/bad.log" || fail "make did not report the failed target"
[ ! -e "$work/slurm/tiny-seed-1/specimen.h5" ] || fail "a failed job left its checkpoint"
no_temporaries "$work/slurm/tiny-seed-1"
tail -n 1 "$work/slurm/tiny-seed-1/events.jsonl" | grep -q '"status":"failed"' || fail "failure not recorded"
tail -n 1 "$work/slurm/tiny-seed-1/events.jsonl" | grep -q '"slurm_job_id"' || fail "failed event names no job"
# A stage that fails once running (wrong kind of input): its error comes back through srun.
if pipeline/make/launch-stage "$bin/dem-cyclic" --config experiments/tiny.json \
     --in "$work/slurm/tiny/specimen.h5" --out "$work/wrong.h5" 2>"$work/wrong.err"; then
  fail "cyclic shear of a specimen succeeded through Slurm"
fi
grep -q '^dem-cyclic: error: .*needs one of' "$work/wrong.err" || fail "unclear error: $(cat "$work/wrong.err")"
[ ! -e "$work/wrong.h5" ] || fail "a failed job left its output"

# --- A job cancelled while it computes: its target fails, no checkpoint, and make resumes.
# The cyclic stage with 40 cycles (a few seconds, as in faults.sh) is cancelled once running.
mkdir -p "$work/exp40"
"$python" - "$src/experiments/tiny.json" "$work/exp40/tiny.json" <<'EOF'
import json, sys
config = json.load(open(sys.argv[1]))
config["cyclic"]["cycles"] = 40
json.dump(config, open(sys.argv[2], "w"), indent=1)
EOF
cancel_runs=$work/cancel
mk EXP=tiny EXPERIMENTS="$work/exp40" RUNS="$cancel_runs" LAUNCH=slurm "$cancel_runs/tiny/a.h5" \
  >"$work/cancel.log" 2>&1 &
make_pid=$!
job=
for _ in $(seq 600); do
  job=$(SLURM_CONF=$conf squeue --noheader --name=tiny/a --states=RUNNING --format=%i)
  [ -n "$job" ] && break
  kill -0 "$make_pid" 2>/dev/null || break
  sleep 0.1
done
[ -n "$job" ] || { cat "$work/cancel.log"; fail "the cyclic job never ran"; }
sleep 0.5
SLURM_CONF=$conf scancel "$job"
if wait "$make_pid"; then fail "make succeeded although job $job was cancelled (finished first?)"; fi
grep -q 'CANCELLED' "$work/cancel.log" || fail "no cancellation reported: $(cat "$work/cancel.log")"
grep -q '^make: \*\*\* .*a.h5\] Error' "$work/cancel.log" || fail "make did not report the cancelled target"
[ ! -e "$cancel_runs/tiny/a.h5" ] || fail "a cancelled job left its checkpoint"
# Slurm stops a cancelled job's stage with SIGTERM first: the stage records why.
"$python" - "$cancel_runs/tiny/events.jsonl" "$job" <<'EOF' || fail "the cancelled stage recorded no failed event naming SIGTERM and its job"
import json, sys
events = [json.loads(line) for line in open(sys.argv[1], encoding="utf-8")]
sys.exit(0 if any(e.get("status") == "failed" and e.get("slurm_job_id") == sys.argv[2]
                  and "terminated by SIGTERM" in e.get("error", "") for e in events) else 1)
EOF
[ -e "$cancel_runs/tiny/consolidated.h5" ] || fail "the finished checkpoint before it is gone"
no_temporaries "$cancel_runs/tiny"
mk EXP=tiny EXPERIMENTS="$work/exp40" RUNS="$cancel_runs" LAUNCH=slurm "$cancel_runs/tiny/a.h5" \
  >"$work/resume.log" 2>&1 || { cat "$work/resume.log"; fail "re-running make failed"; }
[ "$(grep -c 'launch-stage' "$work/resume.log")" -eq 1 ] || fail "the re-run did more than the cancelled stage"
"$bin/dem-cyclic" --config "$work/exp40/tiny.json" --in "$cancel_runs/tiny/consolidated.h5" \
  --out "$work/a40.h5" --events "$work/a40.jsonl" 2>/dev/null
[ "$(state_hash "$cancel_runs/tiny/a.h5")" = "$(state_hash "$work/a40.h5")" ] ||
  fail "the resumed stage differs from a local run"

# --- A sweep through Slurm: two CSRs share one specimen and one consolidation.
t0=$(now)
# The build is this test's prerequisite (make test-slurm), not the sweep's.
mk -o build sweep SWEEP=experiments/sweeps/tiny-csr.json RUNS="$work/sweep" LAUNCH=slurm \
  >"$work/sweep.log" 2>&1 || { cat "$work/sweep.log"; fail "the sweep through Slurm failed"; }
echo "sweep of two CSRs through Slurm: $(seconds "$t0" "$(now)") s"
[ "$(grep -c 'launch-stage --job-name tiny-csr/specimen ' "$work/sweep.log")" -eq 1 ] ||
  fail "the shared specimen did not run once"
[ "$(grep -c 'launch-stage --job-name tiny-csr/consolidated ' "$work/sweep.log")" -eq 1 ] ||
  fail "the shared consolidation did not run once"
for folder in "" /csr_0.2 /csr_0.3; do
  log=$work/sweep/tiny-csr$folder/events.jsonl
  expected=$([ -z "$folder" ] && echo 2 || echo 1)
  [ "$(events_of "$log" | wc -l)" -eq "$expected" ] || fail "expected $expected ok events in $log"
  if events_of "$log" | awk '$3 == "-"' | grep -q .; then fail "a sweep stage names no Slurm job"; fi
done
[ -s "$work/sweep/tiny-csr/summary.md" ] || fail "no sweep summary"
[ -s "$work/sweep/tiny-csr/liquefaction_curve.png" ] || fail "no liquefaction curve figure"
grep -q '^| 0.2 |' "$work/sweep/tiny-csr/liquefaction_curve.md" || fail "no CSR 0.2 row in the curve"

# --- Side studies through Slurm: rate-ladder and rate-check on the tiny DAGs above, each point
# a Slurm job; the same state hashes and tables as locally (all but the wall-time column).
ladder_table() { "$python" "$src/tests/e2e/ladder_table.py" "$1"; }
t0=$(now)
for where in local slurm; do
  mk -o build rate-ladder rate-check EXP=tiny RUNS="$work/$where" LAUNCH=$where RATES="20 10" \
    LADDER_STRAIN=0.01 >"$work/studies-$where.log" 2>&1 ||
    { cat "$work/studies-$where.log"; fail "rate-ladder and rate-check ($where) failed"; }
done
echo "rate-ladder and rate-check on tiny, locally and through Slurm: $(seconds "$t0" "$(now)") s"
[ "$(grep -c 'launch-stage --job-name tiny/rate-check/ladder-consolidated-pos/' "$work/studies-slurm.log")" -eq 3 ] ||
  fail "expected the ladder's 3 points as Slurm jobs"
[ "$(grep -c 'launch-stage --job-name tiny/rate-check/[a-z_]* ' "$work/studies-slurm.log")" -eq 5 ] ||
  fail "expected the rate check's 5 points as Slurm jobs"
if grep -q 'launch-stage' "$work/studies-local.log"; then fail "LAUNCH=local went through the launcher"; fi
for folder_points in rate-check:5 rate-check/ladder-consolidated-pos:3; do
  folder=${folder_points%:*} expected=${folder_points#*:}
  events_of "$work/local/tiny/$folder/events.jsonl" | awk '{print $1, $2}' >"$work/study-local.hashes"
  events_of "$work/slurm/tiny/$folder/events.jsonl" | awk '{print $1, $2}' >"$work/study-slurm.hashes"
  [ "$(wc -l <"$work/study-slurm.hashes")" -eq "$expected" ] || fail "expected $expected ok events in $folder"
  diff <(sort "$work/study-local.hashes") <(sort "$work/study-slurm.hashes") >&2 ||
    fail "$folder: state hashes through Slurm differ from the local run"
  if events_of "$work/slurm/tiny/$folder/events.jsonl" | awk '$3 == "-"' | grep -q .; then
    fail "$folder: a point's event names no Slurm job"
  fi
done
diff <(ladder_table "$work/local/tiny/rate-check/ladder-consolidated-pos/ladder.csv") \
  <(ladder_table "$work/slurm/tiny/rate-check/ladder-consolidated-pos/ladder.csv") >&2 ||
  fail "ladder.csv through Slurm differs from the local one"
diff "$work/local/tiny/rate-check/rate_check.md" "$work/slurm/tiny/rate-check/rate_check.md" >&2 ||
  fail "rate_check.md through Slurm differs from the local one"

# --- make ensemble through Slurm: two seeds of tiny, every stage a Slurm job, the same seeds'
# state hashes and the same tables as locally (all but the times of stages.csv).
t0=$(now)
for where in local slurm; do
  mk -o build ensemble EXP=tiny RUNS="$work/ens-$where" LAUNCH=$where \
    >"$work/ensemble-$where.log" 2>&1 || { cat "$work/ensemble-$where.log"; fail "make ensemble ($where) failed"; }
done
echo "make ensemble EXP=tiny, locally and through Slurm: $(seconds "$t0" "$(now)") s"
[ "$(grep -c 'launch-stage --job-name tiny-seed[12]/' "$work/ensemble-slurm.log")" -eq 32 ] ||
  fail "expected the two seeds' 32 stages as Slurm jobs"
if grep -q 'launch-stage' "$work/ensemble-local.log"; then fail "LAUNCH=local went through the launcher"; fi
for seed in 1 2; do
  diff <(events_of "$work/ens-local/tiny-seed$seed/events.jsonl" | cut -d' ' -f1,2 | sort) \
    <(events_of "$work/ens-slurm/tiny-seed$seed/events.jsonl" | cut -d' ' -f1,2 | sort) >&2 ||
    fail "seed $seed: state hashes through Slurm differ from the local run"
done
for table in seeds.csv summary.csv series/a_seed1.csv series/a_seed2.csv; do
  diff "$work/ens-local/tiny-ensemble/$table" "$work/ens-slurm/tiny-ensemble/$table" >&2 ||
    fail "the ensemble's $table through Slurm differs from the local one"
done
diff <(cut -d, -f1-4,6 "$work/ens-local/tiny-ensemble/stages.csv") \
  <(cut -d, -f1-4,6 "$work/ens-slurm/tiny-ensemble/stages.csv") >&2 ||
  fail "the ensemble's stages through Slurm differ from the local ones"

# --- Down: no daemon left; down again and LAUNCH=slurm without a cluster fail softly / at once.
scripts/slurm-local down 2>/dev/null || fail "down failed"
left=$(for p in /proc/[0-9]*; do
  cmd=$(tr '\0' ' ' 2>/dev/null < "$p/cmdline") || continue
  case $cmd in *"$SLURM_LOCAL_DIR"*) echo "${p#/proc/} $cmd" ;; esac
  case $cmd in slurmstepd*) tr '\0' '\n' 2>/dev/null < "$p/environ" |
    grep -qxF "SLURM_CONF=$conf" && echo "${p#/proc/} $cmd" ;; esac
done || true)
[ -z "$left" ] || fail "processes left after down: $left"
scripts/slurm-local status >/dev/null && fail "status says up after down"
scripts/slurm-local down 2>/dev/null || fail "a second down failed"
t0=$(now)
if mk run-experiment EXP=tiny RUNS="$work/nocluster" LAUNCH=slurm SLURM_CONF="$conf" \
     >"$work/nocluster.log" 2>&1; then
  fail "LAUNCH=slurm succeeded without a cluster"
fi
grep -q '^launch-stage: error: no Slurm controller answers' "$work/nocluster.log" ||
  fail "unclear error without a cluster: $(cat "$work/nocluster.log")"
[ "$(grep -c '^launch-stage: error' "$work/nocluster.log")" -eq 1 ] || fail "more than one stage tried"
echo "LAUNCH=slurm without a cluster failed in $(seconds "$t0" "$(now)") s"
mkdir -p "$work/nosrun"
ln -s "$(command -v "$python")" "$work/nosrun/python3"
if PATH=$work/nosrun "$python" pipeline/make/launch-stage "$bin/dem-specimen" --config experiments/tiny.json \
     --out "$work/x.h5" 2>"$work/nosrun.err"; then
  fail "the launcher ran without srun"
fi
grep -q '^launch-stage: error: srun not found' "$work/nosrun.err" || fail "unclear error: $(cat "$work/nosrun.err")"
if mk -n run-experiment EXP=tiny RUNS="$work/x" LAUNCH=bogus >"$work/bogus.log" 2>&1; then
  fail "LAUNCH=bogus was accepted"
fi
grep -q "LAUNCH must be local or slurm" "$work/bogus.log" || fail "unclear error: $(cat "$work/bogus.log")"
echo "e2e tiny DAG through Slurm: all checks passed"
