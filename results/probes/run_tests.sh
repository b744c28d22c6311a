#!/usr/bin/env bash
# #10's tests on this machine (the CPU here) for one genome of this folder, each saved under the
# name summarise_tests.py reads (session 47; sessions 44-47 typed these commands by hand):
#
#   bash results/probes/run_tests.sh NAME [TEST ...]    # then: summarise_tests.py NAME
#
# NAME is results/probes/NAME.npz. TEST is any of load, velocity, noise and load3 (default all
# four, about 6 min on 2 cores): load.py; velocity.py --trials 10 --seconds 20 from -0.3 to +0.3
# m/s; noise.py --levels 0,10,50 --kinds internal; load.py --trials 3 --seed 1 (read with
# summarise_tests.py --rates NAME_load_seed1_3trials). Each writes NAME_<suffix>.json here, its
# log and figure in runs/tests_NAME/<test>/ (RUNS_DIR for runs/). A test that fails is reported with its log's tail
# and writes no JSON; the others still run, and the exit status is 1. PYTHON: the interpreter.
set -u
here=$(cd "$(dirname "$0")" && pwd)
root=$(dirname "$(dirname "$here")")
probes=${PROBES_DIR:-$here}  # tests point these two at temporary folders
runs=${RUNS_DIR:-$root/runs}
if [ $# -lt 1 ]; then
  echo "usage: run_tests.sh NAME [load|velocity|noise|load3 ...] (NAME.npz in results/probes)" >&2
  exit 2
fi
name=$1
shift
case $name in '' | */* | .* | *.npz) echo "run_tests.sh: NAME must be a file stem in $probes, got '$name'" >&2; exit 2 ;; esac
[ -f "$probes/$name.npz" ] || { echo "run_tests.sh: NAME: no $probes/$name.npz" >&2; exit 2; }
tests=${*:-load velocity noise load3}
for t in $tests; do
  case $t in load | velocity | noise | load3) ;;
    *) echo "run_tests.sh: TEST must be load, velocity, noise or load3, got '$t'" >&2; exit 2 ;;
  esac
done
rc=0
for t in $tests; do
  case $t in  # script, its JSON, the suffix summarise_tests.py reads (SUFFIX there), flags
    load) s=load; j=load.json; suffix=load; args=() ;;
    velocity) s=velocity; j=velocity.json; suffix=velocity_7x10x20s
      args=(--trials 10 --seconds 20 --velocities=-0.3,-0.2,-0.1,0,0.1,0.2,0.3) ;;
    noise) s=noise; j=noise.json; suffix=noise_internal_0_10_50; args=(--levels 0,10,50 --kinds internal) ;;
    load3) s=load; j=load.json; suffix=load_seed1_3trials; args=(--trials 3 --seed 1) ;;
  esac
  out=$runs/tests_$name/$t
  mkdir -p "$out" || exit 1
  t0=$(date +%s)
  if "${PYTHON:-python}" "$root/experiments/$s.py" --genome "$probes/$name.npz" "${args[@]}" \
    --out "$out" > "$out/log.txt" 2>&1 && cp "$out/$j" "$probes/${name}_$suffix.json"; then
    echo "$name $t: $(( $(date +%s) - t0 )) s -> $probes/${name}_$suffix.json"
  else
    rc=1
    echo "$name $t: FAILED after $(( $(date +%s) - t0 )) s; $out/log.txt ends:" >&2
    tail -3 "$out/log.txt" >&2
  fi
done
exit $rc
