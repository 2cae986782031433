# Sourced by the end-to-end tests that kill a stage while it runs.
# stage_pid BINARY OUT: the pid of the running BINARY (dem-cyclic, dem-shear, ...) that writes
# the checkpoint OUT (its --out argument), or nothing when none runs yet.
stage_pid() {
  local p
  for p in $(pgrep -x "$1" || true); do
    if tr '\0' ' ' <"/proc/$p/cmdline" 2>/dev/null | grep -q -- "--out $2"; then
      echo "$p"
      return 0
    fi
  done
}
