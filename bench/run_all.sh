#!/usr/bin/env bash
# Run every benchmark one after the other (never concurrently: they share 2 cores).
# Usage: bench/run_all.sh [--quick] [--json]
#   --quick   latency benches for 10 s per phase instead of 60 s, one LMI repeat
#   --json    each bench also prints one JSON line of figures
# Benchmarks print PASS/FAIL against their targets; this script exits non-zero only if a
# bench could not run.
set -eu -o pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
duration=60
extra=()
for arg in "$@"; do
    case "$arg" in
        --quick) duration=10 ;;
        --json) extra+=(--json) ;;
        -h|--help) sed -n 2,7p "${BASH_SOURCE[0]}"; exit 0 ;;
        *) echo "run_all.sh: unknown argument $arg (expected --quick, --json)" >&2; exit 2 ;;
    esac
done
# shellcheck disable=SC1091
source "$here/../env.sh"
repeats=2
[[ $duration == 10 ]] && repeats=1
run() { echo "== $*"; python "$here/$1" "${@:2}" "${extra[@]+"${extra[@]}"}"; }
run bench_mem_throughput.py
run bench_mem_node_latency.py --duration "$duration"
run bench_car10dof.py
run bench_nn_node_latency.py --duration "$duration"
run bench_lmi_design.py --repeats "$repeats"
run bench_closed_loop_latency.py --duration "$duration"
run bench_cpu_budget.py --duration "$duration"
run bench_rig_bridge.py --duration 10
