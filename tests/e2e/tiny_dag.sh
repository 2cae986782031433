#!/usr/bin/env bash
# End-to-end: the whole DAG of the study on a 200-grain specimen, then the checks a user
# relies on: a second make does nothing, a leaf's lineage replays bit for bit, a stage split
# into two runs equals one run, and bad input fails cleanly without output.
set -euo pipefail
src=$1
build=$2
python=${3:-/usr/bin/python3}
bin=$build/bin
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }

cd "$src"
mkdir -p "$work/exp"
cp experiments/tiny.json "$work/exp/tiny.json"
cfg=$work/exp/tiny.json
mk() { make --no-print-directory run-experiment EXP=tiny RUNS="$work" EXPERIMENTS="$work/exp" \
         BUILD="$build" PYTHON="$python" "$@"; }
mk
for f in specimen consolidated mono_cons_pos mono_cons_neg a b c recon_a recon_b recon_c \
         mono_a_pos mono_a_neg mono_b_pos mono_b_neg mono_c_pos mono_c_neg; do
  [ -f "$work/tiny/$f.h5" ] || fail "missing checkpoint $f.h5"
done
[ "$(grep -c '"status":"ok"' "$work/tiny/events.jsonl")" -eq 16 ] || fail "expected 16 ok events"

# Reconsolidation ends isotropic: the walls sheared until |tau_zx| is within the servo's
# tolerance (1 % of p_target = 1 kPa in tiny.json), whatever shear stress the branch carried.
for x in a b c; do
  "$bin/dem-inspect" "$work/tiny/recon_$x.h5" --json | "$python" -c '
import json, sys
s = json.load(sys.stdin)
if not abs(s["tau"]) <= 1e-2 * 1e5:
    sys.exit("recon_%s ends with tau_zx = %.1f Pa, beyond 1 kPa" % (sys.argv[1], s["tau"]))
' "$x" || fail "reconsolidation did not reach an isotropic stress state"
done

# Nothing changed: make has nothing to do.
if mk -n | grep -q 'bin/dem-'; then fail "second make would re-run stages"; fi

# Changing only the monotonic section re-runs only the monotonic stages.
sed -i 's/"max_strain": 0.01 }/"max_strain": 0.011 }/' "$cfg"
grep -q '0.011' "$cfg" || fail "test could not edit the monotonic section"
before=$(wc -l < "$work/tiny/events.jsonl")
mk >"$work/rerun.log" 2>&1 || fail "re-run after a parameter change failed"
new=$(tail -n +$((before + 1)) "$work/tiny/events.jsonl")
[ "$(echo "$new" | grep -c '"arguments":{"monotonic"')" -eq 8 ] || fail "expected 8 monotonic re-runs"
if echo "$new" | grep -qE '"stage":"(specimen|consolidate|cyclic)"'; then
  fail "a monotonic change re-ran upstream stages"
fi
if mk -n | grep -q 'bin/dem-'; then fail "make after the re-run would do more"; fi

# The lineage of a leaf replays bit for bit.
"$bin/dem-provenance" verify "$work/tiny/mono_c_neg.h5" || fail "provenance verify failed"

# Restart exactness across a stage split: 2 x 150 steps == 300 steps.
"$bin/dem-run" --config $cfg --in "$work/tiny/a.h5" --out "$work/r300.h5" --steps 300 2>/dev/null
"$bin/dem-run" --config $cfg --in "$work/tiny/a.h5" --out "$work/r150.h5" --steps 150 2>/dev/null
"$bin/dem-run" --config $cfg --in "$work/r150.h5" --out "$work/r150b.h5" --steps 150 2>/dev/null
h1=$("$bin/dem-inspect" "$work/r300.h5" --json | "$python" -c 'import json,sys; print(json.load(sys.stdin)["state_hash"])')
h2=$("$bin/dem-inspect" "$work/r150b.h5" --json | "$python" -c 'import json,sys; print(json.load(sys.stdin)["state_hash"])')
[ "$h1" = "$h2" ] || fail "split run differs: $h1 vs $h2"

# Wrong-kind input: clear error, non-zero exit, no output, failure recorded.
if "$bin/dem-cyclic" --config $cfg --in "$work/tiny/specimen.h5" --out "$work/bad.h5" 2>"$work/err"; then
  fail "cyclic shear accepted an unconsolidated specimen"
fi
grep -q "needs one of" "$work/err" || fail "unclear error: $(cat "$work/err")"
[ ! -e "$work/bad.h5" ] || fail "an output was written on failure"
tail -1 "$work/events.jsonl" | grep -q '"status":"failed"' || fail "failure not recorded"
# A packing with a NaN, and one with a negative radius: clear errors, nothing written.
printf '# Lx Ly Lz = 1e-3 1e-3 1e-3\n1e-4,2e-4,3e-4,nan\n' > "$work/nan.csv"
printf '# Lx Ly Lz = 1e-3 1e-3 1e-3\n1e-4,2e-4,3e-4,-1e-4\n' > "$work/neg.csv"
for bad in nan neg; do
  if "$bin/dem-specimen" --config "$cfg" --from-csv "$work/$bad.csv" --out "$work/$bad.h5" 2>"$work/err"; then
    fail "dem-specimen accepted $bad.csv"
  fi
  grep -q "$bad.csv:2" "$work/err" || fail "error does not name the file and line: $(cat "$work/err")"
  [ ! -e "$work/$bad.h5" ] || fail "an output was written for $bad.csv"
done
echo "e2e tiny DAG: all checks passed"
