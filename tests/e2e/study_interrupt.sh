#!/usr/bin/env bash
# A side study killed with SIGKILL and run again loses nothing (make rate-ladder on tiny):
#  - make and its stage are killed together (the whole process group) while a point runs;
#  - the killed point leaves no checkpoint, and no temporary once make runs again;
#  - the second make does not re-run the points that had finished;
#  - its tables equal those of an uninterrupted ladder (every column but the stage's wall time),
#    and so do the state hashes of every point.
set -euo pipefail
src=$1
build=$2
python=${3:-/usr/bin/python3}
bin=$build/bin
work=$(mktemp -d)
group=
cleanup() {
  if [ -n "$group" ]; then kill -KILL -- "-$group" 2>/dev/null || true; fi
  rm -rf "$work"
}
trap cleanup EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }
. "$(dirname "$0")/stage_pid.sh"

cd "$src"
# The test may run under make (make test): the parent's flags are not passed on.
unset MAKEFLAGS MAKELEVEL MFLAGS
mkdir -p "$work/exp"
cp experiments/tiny.json "$work/exp/tiny.json"
# Two rates to 2 %: the point at 1 1/s takes a few seconds, long enough to be killed in.
ladder() { local runs=$1; shift
  make --no-print-directory rate-ladder EXP=tiny RUNS="$runs" EXPERIMENTS="$work/exp" \
    BUILD="$build" PYTHON="$python" RATES="10 1" LADDER_STRAIN=0.02 "$@"; }
state_hash() {
  "$bin/dem-inspect" "$1" --json | "$python" -c 'import json,sys; print(json.load(sys.stdin)["state_hash"])'
}
points="mono_10 mono_1 mono_10_replica"
hashes_of() { for p in $points; do echo "$p $(state_hash "$1/tiny/rate-check/ladder-consolidated-pos/$p.h5")"; done; }
# ladder.csv without its stage_s column (wall time differs from run to run).
table_of() { "$python" "$src/tests/e2e/ladder_table.py" "$1/tiny/rate-check/ladder-consolidated-pos/ladder.csv"; }
ok_events() {  # the successful events of one point
  grep -c "\"output\":\"$1\".*\"status\":\"ok\"\|\"status\":\"ok\".*\"output\":\"$1\"" \
    "$2/events.jsonl" || true
}

ladder "$work/clean" >"$work/clean.log" 2>&1 || { cat "$work/clean.log" >&2; fail "uninterrupted ladder failed"; }
hashes_of "$work/clean" >"$work/clean.hashes"
table_of "$work/clean" >"$work/clean.table"

# The interrupted run starts from the same consolidated state (copied with its times and its
# stamps, so make takes the DAG as up to date).
killed=$work/killed
folder=$killed/tiny/rate-check/ladder-consolidated-pos
mkdir -p "$killed/tiny"
cp -a "$work/clean/tiny/params" "$work/clean/tiny/dag.mk" "$killed/tiny/"
for f in specimen consolidated; do cp -a "$work/clean/tiny/$f.h5" "$work/clean/tiny/$f.xmf" "$killed/tiny/"; done
setsid bash -c "$(declare -f ladder); work=$work build=$build python=$python src=$src; \
  ladder $killed" >"$work/killed.log" 2>&1 &
group=$!
# Make starts the replica first, then the slow point: kill everything while that one runs.
slow_pid=
for _ in $(seq 1 1200); do
  if [ -e "$folder/mono_10_replica.h5" ]; then
    slow_pid=$(stage_pid dem-shear "$folder/mono_1.h5")
  fi
  [ -n "$slow_pid" ] && break
  kill -0 "$group" 2>/dev/null || break
  sleep 0.05
done
[ -n "$slow_pid" ] || fail "the slow point never started: $(tail -5 "$work/killed.log")"
sleep 1
kill -0 "$slow_pid" 2>/dev/null || fail "the slow point ended before it could be killed"
kill -KILL -- "-$group"
{ wait "$group"; } 2>/dev/null || true
for _ in $(seq 1 100); do kill -0 "$slow_pid" 2>/dev/null || break; sleep 0.05; done
group=
[ ! -e "$folder/mono_1.h5" ] || fail "the killed point left a checkpoint"
[ ! -e "$folder/mono_10.h5" ] || fail "the point after the killed one ran"
[ ! -e "$folder/ladder.csv" ] || fail "a table was written before the points had finished"
[ "$(ok_events "$folder/mono_10_replica.h5" "$folder")" -eq 1 ] || fail "the replica did not finish once"
replica_time=$(stat -c %Y.%y "$folder/mono_10_replica.h5")
echo "killed the point at 1 1/s (pid $slow_pid) with make's process group"

ladder "$killed" >"$work/resume.log" 2>&1 || { cat "$work/resume.log" >&2; fail "the resumed ladder failed"; }
grep -q -- "--out $folder/mono_10_replica.h5" "$work/resume.log" && fail "the finished replica ran again"
[ "$(stat -c %Y.%y "$folder/mono_10_replica.h5")" = "$replica_time" ] || fail "the replica was rewritten"
[ "$(ok_events "$folder/mono_10_replica.h5" "$folder")" -eq 1 ] || fail "the replica has a second event"
for p in mono_1 mono_10; do
  [ "$(ok_events "$folder/$p.h5" "$folder")" -eq 1 ] || fail "$p did not finish exactly once"
done
if compgen -G "$folder/*.tmp*" >/dev/null; then fail "a temporary was left: $(ls "$folder"/*.tmp*)"; fi
hashes_of "$killed" >"$work/killed.hashes"
diff "$work/clean.hashes" "$work/killed.hashes" >&2 || fail "state hashes differ from the uninterrupted ladder"
table_of "$killed" >"$work/killed.table"
diff "$work/clean.table" "$work/killed.table" >&2 || fail "ladder.csv differs from the uninterrupted ladder"
# A third make has nothing to run.
ladder "$killed" >"$work/again.log" 2>&1 || fail "a third make failed"
if grep -q "bin/dem-shear" "$work/again.log"; then fail "a third make re-ran a point"; fi
echo "study_interrupt: the resumed ladder equals the uninterrupted one ($(wc -l <"$work/clean.hashes") points)"
