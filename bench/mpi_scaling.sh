#!/usr/bin/env bash
# Runs over several processes (issue 23), measured: strong scaling of `declash vesicle` from one
# process to two, and the exchange's volume per process and step for up to 8 processes
# (oversubscribed, so their times say nothing: volume only). Every output is compared with the
# one-process file, byte for byte. Prints a table per part, from the reports.
# Usage: bench/mpi_scaling.sh PATH/TO/declash [ATOMS (default 1000000)] [RUNS (default 3)]
# Run by hand on a quiet machine; never by the test suite.
set -euo pipefail
declash=$(realpath "$1")
atoms=${2:-1000000}
runs=${3:-3}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cd "$work"
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
lscpu | grep -m1 'Model name' || true
echo "load before: $(cut -d' ' -f1-3 /proc/loadavg)"

# run NAME THREADS CMD...: the vesicle of $atoms atoms (THREADS: --threads, or 0 for the
# default), report NAME.json, output NAME.cif, compared with one.cif.
run() {
    local name=$1 threads=$2
    shift 2
    local extra=()
    [[ $threads == 0 ]] || extra=(--threads "$threads")
    "$@" vesicle --atoms "$atoms" -o "$name.cif" --report "$name.json" -q --overwrite "${extra[@]}"
    if [[ -e one.cif ]] && ! cmp -s one.cif "$name.cif"; then
        echo "$name: the file differs from one process's" >&2
        exit 1
    fi
}
solve_seconds() { /usr/bin/python3 -c 'import json, sys; print("%.2f" % json.load(open(sys.argv[1]))["seconds"])' "$1"; }

"$declash" vesicle --atoms "$atoms" -o one.cif -q --overwrite --threads 1
echo
echo "strong scaling: solve seconds (the report's \"seconds\"), $runs runs each, alternating"
declare -A times
for ((k = 1; k <= runs; ++k)); do
    run plain_t1 1 "$declash"
    times[plain_t1]+=" $(solve_seconds plain_t1.json)"
    run plain_t2 0 "$declash"
    times[plain_t2]+=" $(solve_seconds plain_t2.json)"
    run mpi1 1 mpirun -np 1 "$declash"
    times[mpi1]+=" $(solve_seconds mpi1.json)"
    run mpi2 0 mpirun -np 2 "$declash"
    times[mpi2]+=" $(solve_seconds mpi2.json)"
done
for name in plain_t1 plain_t2 mpi1 mpi2; do
    echo "$name:${times[$name]}"
done
echo "(plain_t1: one process, 1 thread; plain_t2: one process, all cores; mpi1: mpirun -np 1, 1 thread;"
echo " mpi2: mpirun -np 2, each process the cores / 2 threads)"

echo
echo "exchange volume (oversubscribed: OMPI_MCA_mpi_yield_when_idle=1, 1 thread each)"
export OMPI_MCA_mpi_yield_when_idle=1
for n in 2 4 8; do
    mpirun --oversubscribe -np "$n" "$declash" vesicle --atoms "$atoms" --threads 1 -o "n$n.cif" \
        --report "n$n.json" -q --overwrite
    cmp -s one.cif "n$n.cif" || { echo "-np $n: the file differs from one process's" >&2; exit 1; }
    /usr/bin/python3 - "n$n.json" <<'PY'
import json, sys
r = json.load(open(sys.argv[1]))
p = r["processes"]
print(f"-np {p['ranks']}: halo {p['halo_width']:.1f} Å, {p['steps']} steps, {p['part_builds']} part builds, "
      f"{p['migrations']} hand-overs, solve {r['seconds']:.1f} s")
for q in p["per_rank"]:
    print(f"  rank {q['rank']}: owned {q['owned_atoms']:,} atoms, halo {q['halo_atoms']:,} ({q['halo_share']:.2f} x owned), "
          f"sent {q['molecules_sent_per_step']:.1f} molecules = {q['bytes_sent_per_step'] / 1e3:.1f} kB per step "
          f"({100 * q['molecules_sent_per_step'] * 134 / max(1, q['owned_atoms']):.2f} % of its atoms at 134 per lipid)")
PY
done
echo "load after: $(cut -d' ' -f1-3 /proc/loadavg)"
