#!/usr/bin/env bash
# The checked-in key reference and JSON Schema must be what dem-config prints now: a schema
# change without `make docs-reference` leaves users with stale documentation.
# Usage: generated_reference_test.sh SOURCE_DIR BIN_DIR
set -euo pipefail
source_dir=$1
bin_dir=$2
scratch=$(mktemp -d)
trap 'rm -rf "$scratch"' EXIT

"$source_dir/scripts/generate-docs-reference" "$bin_dir" "$scratch"
status=0
for file in experiments/experiment.schema.json docs/user-guide.md; do
  if ! cmp -s "$scratch/$file" "$source_dir/$file"; then
    echo "FAIL: $file differs from the output of $bin_dir/dem-config;" \
      "run \`make docs-reference\` and check in the result. Difference (checked in -> now):" >&2
    diff -u "$source_dir/$file" "$scratch/$file" | head -n 40 >&2 || true
    status=1
  fi
done
if [[ $status -eq 0 ]]; then echo "the JSON Schema and the user guide's key reference match dem-config"; fi
exit $status
