#!/usr/bin/env bash
# One chunk of a long evolution on a machine lent for a few minutes at a time.
#
#   experiments/gpu_chunk.sh RUN_DIR LIMIT_S PACK_DIR -- TANGO_ARGS...
#
# Unpacks PACK_DIR/<name>.tgz into RUN_DIR's parent if RUN_DIR is not there yet (the run as the
# last chunk left it; a RUN_DIR carried along is used as it is), runs experiments/tango.py
# TANGO_ARGS under `timeout -s TERM LIMIT_S` (tango.py checkpoints and exits cleanly on TERM),
# and packs RUN_DIR back into PACK_DIR/<name>.tgz: every 60 s while
# it runs (so a machine taken back mid-chunk still leaves the last checkpoint) and once at the end.
# Orbax checkpoints are folders many levels deep, which some copy-back paths drop; one tarball
# is one plain file. PYTHON picks the interpreter (default python3). Example (the resume command
# of results/EVOLUTION.md, GPU section):
#
#   experiments/gpu_chunk.sh runs/g4 520 "$OUT" -- --islands 2 --pop 50 ... --out runs/g4 --resume
set -u
if [ $# -lt 4 ] || [ "$4" != "--" ]; then
  echo "usage: experiments/gpu_chunk.sh RUN_DIR LIMIT_S PACK_DIR -- TANGO_ARGS..." >&2
  exit 2
fi
run=${1%/}; lim=$2; pack=$3; shift 4
case $lim in '' | *[!0-9]*) echo "gpu_chunk.sh: LIMIT_S must be whole seconds, got '$lim'" >&2; exit 2 ;; esac
name=$(basename "$run")
parent=$(dirname "$run")
mkdir -p "$parent" "$pack"
if [ ! -d "$run" ] && [ -f "$pack/$name.tgz" ]; then tar xzf "$pack/$name.tgz" -C "$parent" || exit 1; fi

snapshot() {  # write to a temporary name, then rename: a kill never leaves half a tarball
  [ -d "$run" ] || return 0
  tar czf "$pack/.$name.tgz.tmp" -C "$parent" "$name" && mv -f "$pack/.$name.tgz.tmp" "$pack/$name.tgz"
}

# `wait` lets TERM end the loop at once; its own output is closed so that nobody waits on its sleep
(trap 'kill $s 2>/dev/null; exit 0' TERM; while :; do sleep 60 & s=$!; wait $s; snapshot; done) \
  >/dev/null 2>&1 &
packer=$!
date -u +"start %H:%M:%S"
timeout -s TERM "$lim" "${PYTHON:-python3}" "$(dirname "$0")/tango.py" "$@" 2>&1 | grep -v "No module named 'warp'"
rc=${PIPESTATUS[0]}
kill "$packer" 2>/dev/null
wait "$packer" 2>/dev/null
snapshot
date -u +"end %H:%M:%S"
if [ "$rc" = 124 ]; then
  echo "time limit: tango.py stopped after a checkpoint; packed $pack/$name.tgz (resume with --resume)"
  exit 0
fi
echo "tango.py exit $rc; packed $pack/$name.tgz"
exit "$rc"
