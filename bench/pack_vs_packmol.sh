#!/usr/bin/env bash
# Side-by-side timing of Packmol's own test inputs: Debian's packmol and `declash pack`, in one
# run, on a copy of ../shared/packmol-suite. Prints a Markdown table: wall and CPU seconds of
# each (declash: the median of RUNS runs), their ratio, and whether each result passes the
# independent checker (tools/pack_check.py). Debian's packmol 20.14 does not know `pbc`: those
# inputs get declash's figures alone. `seed -1` is replaced by a fixed seed, as Packmol's own test
# scripts do.
# Usage: bench/pack_vs_packmol.sh [PATH/TO/declash] [RUNS] [THREADS]  (THREADS 0: declash's default,
# 1 thread below 50,000 atoms, else all)
set -euo pipefail
HERE=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
DECLASH=$(realpath "${1:-$HERE/../build/declash}")
RUNS=${2:-3}
THREADS=${3:-0}
SUITE=$(realpath "$HERE/../../shared/packmol-suite")
CHECKER=$(realpath "$HERE/../tools/pack_check.py")
PACKMOL=$(command -v packmol || true)
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT
cp -r "$SUITE"/. "$T"/
cd "$T"
sed -i 's/^\( *seed\) *-1/\1 1234567/' input_files/*.inp

# seconds COMMAND...: runs it, prints "wall cpu exit" (GNU time).
timed() {
    local rc=0
    /usr/bin/time -f "%e %U %S" -o "$T/time" "$@" > "$T/out" 2>&1 || rc=$?
    read -r wall user sys < <(tail -1 "$T/time")
    echo "$wall $(echo "$user + $sys" | awk '{print $1 + $3}') $rc"
}
median() { sort -g | awk '{v[NR] = $1} END {print (NR % 2) ? v[(NR + 1) / 2] : (v[NR / 2] + v[NR / 2 + 1]) / 2}'; }

echo "| input | atoms | packmol wall s | packmol CPU s | packmol result | declash wall s (median of $RUNS) | declash CPU s | declash result | wall ratio | CPU ratio |"
echo "|---|---|---|---|---|---|---|---|---|---|"
for f in input_files/*.inp; do
    name=$(basename "$f" .inp)
    pbc=no
    grep -q '^ *pbc' "$f" && pbc=yes
    # Packmol.
    pw=- pc=- pres=-
    if [[ -n $PACKMOL && $pbc == no ]]; then
        rm -f output.pdb output.pdb_FORCED
        read -r pw pc prc < <(timed sh -c "$PACKMOL < $f")
        if grep -q "Success!" "$T/out"; then
            pres="Success"
            /usr/bin/python3 "$CHECKER" "$f" output.pdb --coord-slack 0 > /dev/null 2>&1 && pres="$pres, checker passes" || pres="$pres, checker FAILS"
        else
            pres="no success (exit $prc)"
        fi
    elif [[ $pbc == yes ]]; then
        pres="cannot read pbc"
    fi
    # declash.
    walls=() cpus=() drc=0
    for ((r = 0; r < RUNS; r++)); do
        read -r dw dc drc < <(timed "$DECLASH" pack "$f" -o "$T/d_$name.pdb" --overwrite -q --threads "$THREADS" --report "$T/d_$name.json")
        walls+=("$dw"); cpus+=("$dc")
    done
    dw=$(printf '%s\n' "${walls[@]}" | median)
    dc=$(printf '%s\n' "${cpus[@]}" | median)
    atoms=$(/usr/bin/python3 -c "import json,sys; print(json.load(open(sys.argv[1]))['atoms'])" "$T/d_$name.json" 2>/dev/null || echo -)
    if [[ $drc == 0 ]]; then
        dres="success"
        /usr/bin/python3 "$CHECKER" "$f" "$T/d_$name.pdb" --coord-slack 0 > /dev/null 2>&1 && dres="$dres, checker passes" || dres="$dres, checker FAILS"
    else
        dres="exit $drc"
    fi
    ratio=- cratio=-
    if [[ $pw != - ]]; then
        ratio=$(awk -v a="$pw" -v b="$dw" 'BEGIN {printf "%.1f", a / (b > 0.005 ? b : 0.005)}')
        cratio=$(awk -v a="$pc" -v b="$dc" 'BEGIN {printf "%.1f", a / (b > 0.005 ? b : 0.005)}')
    fi
    echo "| $name | $atoms | $pw | $pc | $pres | $dw | $dc | $dres | $ratio | $cratio |"
done
