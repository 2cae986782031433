#!/usr/bin/env bash
# Faults on the tiny DAG, each ending in a clear error and nothing lost:
#  (a) a stage killed with SIGKILL mid-run leaves no output (only the earlier checkpoints), and
#      re-running make finishes the DAG with the state hashes of an uninterrupted run;
#  (b) a full disk (a file size limit) while writing a checkpoint: clear error, no partial file;
#  (c) an output folder that cannot exist (a regular file, a missing folder): clear error;
#  (d) a damaged input checkpoint (flipped bytes, truncated): the next stage refuses it with a
#      one-line error and exits non-zero, never by a signal.
set -euo pipefail
src=$1
build=$2
python=${3:-/usr/bin/python3}
bin=$build/bin
work=$(mktemp -d)
make_pid=
cleanup() {
  if [ -n "$make_pid" ] && kill -0 "$make_pid" 2>/dev/null; then
    kill -- "$make_pid" 2>/dev/null || true
    wait "$make_pid" 2>/dev/null || true
  fi
  rm -rf "$work"
}
trap cleanup EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }
. "$(dirname "$0")/stage_pid.sh"

cd "$src"
mkdir -p "$work/exp"
# The tiny experiment with 40 cycles instead of 2: a cyclic stage of a few seconds, long enough
# to be killed reliably while it computes. Both runs use this same file.
"$python" - "$src/experiments/tiny.json" "$work/exp/tiny.json" <<'EOF'
import json, sys
config = json.load(open(sys.argv[1]))
config["cyclic"]["cycles"] = 40
json.dump(config, open(sys.argv[2], "w"), indent=1)
EOF
cfg=$work/exp/tiny.json
checkpoints="specimen consolidated mono_cons_pos mono_cons_neg a b c recon_a recon_b recon_c
             mono_a_pos mono_a_neg mono_b_pos mono_b_neg mono_c_pos mono_c_neg"
mk() { local runs=$1; shift
  make --no-print-directory -j2 run-experiment EXP=tiny RUNS="$runs" EXPERIMENTS="$work/exp" \
    BUILD="$build" PYTHON="$python" "$@"; }
state_hash() {
  "$bin/dem-inspect" "$1" --json | "$python" -c 'import json,sys; print(json.load(sys.stdin)["state_hash"])'
}
# "name hash" for every checkpoint that exists in a run folder.
hashes_of() {
  for f in $checkpoints; do
    if [ -e "$1/tiny/$f.h5" ]; then echo "$f $(state_hash "$1/tiny/$f.h5")"; fi
  done
}
# Exit status, stderr and outputs of a stage that must fail cleanly: non-zero, no signal, one
# line naming the problem, no output file, no temporary.
expect_clean_failure() {  # what status stderr_file out_path pattern
  local what=$1 status=$2 err=$3 out=$4 pattern=$5
  [ "$status" -ne 0 ] || fail "$what: exit status 0"
  [ "$status" -lt 128 ] || fail "$what: ended by signal $((status - 128)): $(cat "$err")"
  grep -q -- "$pattern" "$err" || fail "$what: unclear error: $(cat "$err")"
  [ "$(head -1 "$err" | grep -c ': error: ')" -eq 1 ] || fail "$what: no error line: $(cat "$err")"
  [ ! -e "$out" ] || fail "$what: an output file was left: $out"
  if compgen -G "$out.tmp.*" >/dev/null; then fail "$what: a temporary was left: $(ls "$out".tmp.*)"; fi
  echo "  $what: exit $status, $(head -1 "$err")"
}

# --- (a) SIGKILL mid-run ---------------------------------------------------------------------
mk "$work/clean" >"$work/clean.log" 2>&1 || { cat "$work/clean.log" >&2; fail "uninterrupted DAG failed"; }
hashes_of "$work/clean" >"$work/clean.hashes"
[ "$(wc -l <"$work/clean.hashes")" -eq 16 ] || fail "uninterrupted run: expected 16 checkpoints"

# The second run starts where the first had its specimen and consolidated state (copied with
# their times, so make takes them as up to date): it saves the specimen stage's seconds.
killed=$work/killed
mkdir -p "$killed/tiny"
cp -a "$work/clean/tiny/params" "$work/clean/tiny/dag.mk" "$killed/tiny/"
for f in specimen consolidated; do cp -a "$work/clean/tiny/$f.h5" "$work/clean/tiny/$f.xmf" "$killed/tiny/"; done
mk "$killed" >"$work/killed.log" 2>&1 &
make_pid=$!
# The dem-cyclic process of this run itself (not make, not a shell): matched by its name and
# by its --out inside this run's folder.
cyclic_pid=
for _ in $(seq 1 600); do
  cyclic_pid=$(stage_pid dem-cyclic "$killed/tiny/a.h5")
  [ -n "$cyclic_pid" ] && break
  kill -0 "$make_pid" 2>/dev/null || break
  sleep 0.1
done
[ -n "$cyclic_pid" ] || fail "the cyclic stage never started: $(tail -5 "$work/killed.log")"
sleep 0.7  # let it compute a while
kill -0 "$cyclic_pid" 2>/dev/null || fail "dem-cyclic ended before it could be killed (too fast?)"
kill -9 "$cyclic_pid"
if wait "$make_pid"; then fail "make succeeded although dem-cyclic was killed"; fi
make_pid=
grep -q "Killed" "$work/killed.log" || fail "make did not report the stage as killed"
echo "  (a) killed dem-cyclic (pid $cyclic_pid) mid-run; make stopped"
[ ! -e "$killed/tiny/a.h5" ] || fail "the killed stage left its output a.h5"
if compgen -G "$killed/tiny/a.h5.tmp.*" >/dev/null; then
  echo "  (a) note: the killed stage left $(ls "$killed"/tiny/a.h5.tmp.*) (removed by the re-run)"
fi
# What survived is exactly the checkpoints finished before the kill, each intact.
hashes_of "$killed" >"$work/killed.hashes"
for need in specimen consolidated; do
  grep -q "^$need " "$work/killed.hashes" || fail "checkpoint $need.h5 is missing after the kill"
done
while read -r name hash; do
  grep -qx "$name $hash" "$work/clean.hashes" || fail "$name.h5 after the kill differs: $hash"
done <"$work/killed.hashes"
"$python" -c 'import json,sys; [json.loads(l) for l in open(sys.argv[1])]' \
  "$killed/tiny/events.jsonl" || fail "events.jsonl holds a torn line after the kill"
# A temporary of a writer killed while writing (its pid no longer runs) is removed by the next
# write of the same checkpoint.
sleep 0 & dead_pid=$!
wait "$dead_pid"
echo "half a checkpoint" >"$killed/tiny/a.h5.tmp.$dead_pid"
mk "$killed" >"$work/rerun.log" 2>&1 || { cat "$work/rerun.log" >&2; fail "re-run after the kill failed"; }
hashes_of "$killed" >"$work/rerun.hashes"
diff "$work/clean.hashes" "$work/rerun.hashes" >&2 || fail "re-run after the kill ends in other states"
[ ! -e "$killed/tiny/a.h5.tmp.$dead_pid" ] || fail "the dead writer's temporary was not removed"
if mk "$killed" -n | grep -q 'bin/dem-'; then fail "make after the re-run would do more"; fi
echo "  (a) re-run: all 16 state hashes equal the uninterrupted run's (${SECONDS} s so far)"

# Inputs for the single-stage faults: a cyclic state and its hash, which must not change.
input=$work/clean/tiny/a.h5
input_hash=$(state_hash "$input")
run_stage() {  # out_path stderr_file [extra args...]: runs dem-run, prints its exit status
  local out=$1 err=$2; shift 2
  local status=0
  "$bin/dem-run" --config "$cfg" --in "$input" --out "$out" --steps 20 "$@" 2>"$err" || status=$?
  echo "$status"
}

# --- (b) disk full: a file size limit far below a checkpoint's size --------------------------
mkdir -p "$work/full"
status=0
( trap '' XFSZ; ulimit -f 32; exec "$bin/dem-run" --config "$cfg" --in "$input" \
    --out "$work/full/out.h5" --steps 20 ) 2>"$work/full.err" || status=$?
expect_clean_failure "(b) file size limit" "$status" "$work/full.err" "$work/full/out.h5" \
  "File too large"
grep -q '"status":"failed"' "$work/full/events.jsonl" || fail "(b) the failure was not recorded"

# --- (c) an output folder that cannot exist ---------------------------------------------------
touch "$work/plain_file"
status=$(run_stage "$work/plain_file/out.h5" "$work/c1.err")
expect_clean_failure "(c) parent is a file" "$status" "$work/c1.err" "$work/plain_file/out.h5" \
  "does not exist or is not writable"
status=$(run_stage "$work/no/such/folder/out.h5" "$work/c2.err")
expect_clean_failure "(c) missing folder" "$status" "$work/c2.err" "$work/no/such/folder/out.h5" \
  "does not exist or is not writable"
[ "$(wc -l <"$work/c2.err")" -eq 1 ] || fail "(c) missing folder: more than one error line"
mkdir -p "$work/is_a_folder"
status=$(run_stage "$work/is_a_folder" "$work/c3.err" --events "$work/c3.jsonl")
if [ "$status" -eq 0 ] || [ "$status" -ge 128 ]; then fail "(c) --out a folder: exit $status"; fi
if compgen -G "$work/is_a_folder.tmp.*" >/dev/null; then fail "(c) --out a folder left a temporary"; fi
echo "  (c) --out is a folder: exit $status, $(head -1 "$work/c3.err")"

# --- (d) damaged input checkpoints ------------------------------------------------------------
damage() {  # in out mode: flip 16 bytes at a fraction of the file, or truncate there
  "$python" - "$@" <<'EOF'
import sys
src, dst, mode, fraction = sys.argv[1], sys.argv[2], sys.argv[3], float(sys.argv[4])
data = bytearray(open(src, "rb").read())
at = int(fraction * len(data))
if mode == "flip":
    for i in range(at, min(at + 16, len(data))):
        data[i] ^= 0x5A
else:
    data = data[:at]
open(dst, "wb").write(bytes(data))
EOF
}
refused=0
for case in "flip 0.5" "flip 0.02" "flip 0.25" "flip 0.75" "flip 0.98" "cut 0.5" "cut 0.999" \
            "cut 0.0"; do
  read -r mode fraction <<<"$case"
  set -- "$mode" "$fraction"
  bad=$work/damaged_$1_$2.h5
  damage "$input" "$bad" "$1" "$2"
  out=$work/from_damaged.h5
  status=0
  "$bin/dem-run" --config "$cfg" --in "$bad" --out "$out" --steps 20 \
    --events "$work/d.jsonl" 2>"$work/d.err" || status=$?
  if [ "$status" -eq 0 ] && [ "$1" = flip ]; then
    # Bytes HDF5 does not use: harmless only if the stage started from the very same state.
    tail -1 "$work/d.jsonl" | grep -q "\"input_state_hash\":\"$input_hash\"" ||
      fail "(d) $case: a damaged input was accepted as another state"
    echo "  (d) $case: unused bytes, the stage started from the intact state"
    rm -f "$out" "${out%.h5}.xmf"
    continue
  fi
  expect_clean_failure "(d) $case" "$status" "$work/d.err" "$out" "$bad"
  [ "$(wc -l <"$work/d.err")" -eq 1 ] || fail "(d) $case: more than one line: $(cat "$work/d.err")"
  refused=$((refused + 1))
done
[ "$refused" -ge 6 ] || fail "(d) only $refused of 8 damaged inputs were refused"
[ "$(state_hash "$input")" = "$input_hash" ] || fail "the input checkpoint changed"
echo "e2e faults: all checks passed"
