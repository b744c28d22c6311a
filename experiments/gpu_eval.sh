#!/usr/bin/env bash
# The champion's tests on a lent machine, packed as ONE file: the device returns at most 8 files
# from $OUT, and load.py, velocity.py and noise.py write two each plus their logs (session 37 lost
# velocity.json that way).
#
#   experiments/gpu_eval.sh GENOME PACK_DIR NAME
#
# Runs, with GENOME, `load.py`, `velocity.py --trials 10 --seconds 20` and `noise.py` (TESTS picks
# a subset, e.g. TESTS="load noise"; PYTHON the interpreter, default python3) into PACK_DIR/NAME/,
# each test's output in NAME/<test>.txt and its wall time in NAME/wall.txt, copies GENOME there,
# then packs NAME/ as PACK_DIR/NAME.tgz (written under a temporary name, then renamed) and removes
# the folder. Unpack here with `tar xzf <files_at>/NAME.tgz -C <folder>`. A test that fails is
# reported and the others still run; the exit status is that of the last failing test.
set -u
if [ $# -ne 3 ]; then
  echo "usage: experiments/gpu_eval.sh GENOME PACK_DIR NAME" >&2
  exit 2
fi
g=$1; pack=$2; name=$3
[ -f "$g" ] || { echo "gpu_eval.sh: GENOME '$g' is not a file" >&2; exit 2; }
case $name in '' | */* | .*) echo "gpu_eval.sh: NAME must be a plain folder name, got '$name'" >&2; exit 2 ;; esac
tests=${TESTS:-load velocity noise}
for t in $tests; do
  case $t in load | velocity | noise) ;;
    *) echo "gpu_eval.sh: TESTS takes load, velocity and noise, got '$t'" >&2; exit 2 ;;
  esac
done
here=$(dirname "$0")
dir=$pack/$name
mkdir -p "$dir" && cp "$g" "$dir/genome.npz" || exit 1
rc=0
for t in $tests; do
  args=()
  [ "$t" = velocity ] && args=(--trials 10 --seconds 20)
  t0=$(date +%s)
  "${PYTHON:-python3}" "$here/$t.py" --genome "$g" --out "$dir" "${args[@]}" > "$dir/$t.txt" 2>&1
  r=$?
  echo "$t: $(( $(date +%s) - t0 )) s, exit $r" | tee -a "$dir/wall.txt"
  [ "$r" = 0 ] || { rc=$r; tail -3 "$dir/$t.txt"; }
done
tar czf "$pack/.$name.tgz.tmp" -C "$pack" "$name" && mv -f "$pack/.$name.tgz.tmp" "$pack/$name.tgz" \
  && rm -rf "$dir" || exit 1
echo "packed $pack/$name.tgz"
exit "$rc"
