#!/usr/bin/env bash
# Scaled-up Packmol inputs (written into a temporary folder with the suite's structure files)
# run by `declash pack`: wall seconds, iterations, phase seconds and the checker's verdict.
#   water_box_1M      1,000,000 waters (3M atoms) in a 311 Å box at 1 g/cm^3
#   solvprotein_1M    the suite's fixed protein in a sphere of 332,000 waters (1.0M atoms)
#   bilayer_200k      the suite's toy bilayer with water, 175 times its area (200k atoms)
#   vesicle_pbc_1M    the suite's periodic toy vesicle grown to a 140 Å radius (~1M atoms)
#   exosome           (only when named) Packmol.jl's exosome tutorial size: 20,593 all-atom POPC
#                     (one residue of Debian's POPC.pdb) on a 230 Å vesicle, 3.6M waters; 13.6M atoms
#   exosome_compact   (only when named) the same with residue 69 of that patch, one of its most
#                     compact lipids (the second-smallest spread across its head-to-tail axis): a
#                     rigid copy of residue 1, splayed, does not pack at these densities
#                     (docs/benchmarks.md)
# Usage: bench/pack_scaled.sh [PATH/TO/declash] [RUNS] [NAMES...]
set -euo pipefail
HERE=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
DECLASH=$(realpath "${1:-$HERE/../build/declash}")
RUNS=${2:-1}
shift $(( $# >= 2 ? 2 : $# ))
NAMES=${*:-water_box_1M solvprotein_1M bilayer_200k vesicle_pbc_1M}
SUITE=$(realpath "$HERE/../../shared/packmol-suite")
CHECKER=$(realpath "$HERE/../tools/pack_check.py")
T=${PACK_BENCH_DIR:-$(mktemp -d)}
mkdir -p "$T"
cp -r "$SUITE/structure_files" "$T/"
cd "$T"

cat > water_box_1M.inp <<'X'
tolerance 2.0
filetype pdb
output water_box_1M.pdb
structure structure_files/water.pdb
  number 1000000
  inside box 0. 0. 0. 311. 311. 311.
end structure
X
cat > solvprotein_1M.inp <<'X'
tolerance 2.0
output solvprotein_1M.pdb
structure structure_files/protein.pdb
  number 1
  fixed 0. 0. 0. 0. 0. 0.
  centerofmass
end structure
structure structure_files/water.pdb
  number 332000
  inside sphere 0. 0. 0. 133.
end structure
X
awk 'BEGIN {
  k = 175; L = 40 * sqrt(k); nw = 50 * k; nl = 10 * k;
  print "tolerance 2.0\nfiletype pdb\noutput bilayer_200k.pdb";
  printf "structure structure_files/water.pdb\n  number %d\n  inside box 0. 0. -10. %.1f %.1f 0.\nend structure\n", nw, L, L;
  printf "structure structure_files/water.pdb\n  number %d\n  inside box 0. 0. 28. %.1f %.1f 38.\nend structure\n", nw, L, L;
  printf "structure structure_files/palmitoil.pdb\n  number %d\n  inside box 0. 0. 0. %.1f %.1f 14.\n  atoms 31 32\n    below plane 0. 0. 1. 2.\n  end atoms\n  atoms 1 2\n    above plane 0. 0. 1. 12.\n  end atoms\nend structure\n", nl, L, L;
  printf "structure structure_files/palmitoil.pdb\n  number %d\n  inside box 0. 0. 14. %.1f %.1f 28.\n  atoms 1 2\n    below plane 0. 0. 1. 16.\n  end atoms\n  atoms 31 32\n    above plane 0. 0. 1. 26.\n  end atoms\nend structure\n", nl, L, L;
}' > bilayer_200k.inp
awk 'BEGIN {
  R = 140; L = 2 * R + 70; h = L / 2; pi = 3.14159265;
  nin = int(20 * ((R - 7.5) / 20) ^ 2); nout = int(30 * ((R + 7.5) / 35) ^ 2);
  win = int(50 * ((R - 14.5) / 13) ^ 3);
  wout = int(0.0095 * (L ^ 3 - 4 / 3 * pi * (R + 15.5) ^ 3));
  printf "tolerance 2.0\npbc %.1f %.1f %.1f %.1f %.1f %.1f\noutput vesicle_pbc_1M.pdb\n", -h, -h, -h, h, h, h;
  printf "structure structure_files/palmitoil.pdb\n  resnumbers 2\n  number %d\n  atoms 37\n    inside sphere 0. 0. 0. %.1f\n  end atoms\n  atoms 5\n    outside sphere 0. 0. 0. %.1f\n  end atoms\nend structure\n", nin, R - 13.5, R - 1.5;
  printf "structure structure_files/palmitoil.pdb\n  resnumbers 2\n  number %d\n  atoms 5\n    inside sphere 0. 0. 0. %.1f\n  end atoms\n  atoms 37\n    outside sphere 0. 0. 0. %.1f\n  end atoms\nend structure\n", nout, R + 1.5, R + 13.5;
  printf "structure structure_files/water.pdb\n  resnumbers 2\n  number %d\n  inside sphere 0. 0. 0. %.1f\nend structure\n", win, R - 14.5;
  printf "structure structure_files/water.pdb\n  resnumbers 2\n  number %d\n  outside sphere 0. 0. 0. %.1f\nend structure\n", wout, R + 15.5;
}' > vesicle_pbc_1M.inp

if [[ " $NAMES " == *" exosome"* ]]; then
    /usr/bin/python3 - <<'X'
lines = [l for l in open('/usr/lib/python3/dist-packages/openmm/app/data/POPC.pdb') if l.startswith(('ATOM', 'HETATM'))]
residues = []
for l in lines:
    if l[17:20] == 'POP' and (not residues or residues[-1] != l[22:26]):
        residues.append(l[22:26])
for name, number in (('popc.pdb', residues[0]), ('popc_compact.pdb', residues[68])):
    with open('structure_files/' + name, 'w') as out:
        for i, l in enumerate(l for l in lines if l[22:26] == number and l[17:20] == 'POP'):
            out.write(l[:6] + '%5d' % (i + 1) + l[11:])
        out.write('END\n')
X
    cat > exosome.inp <<'X'
tolerance 2.0
output exosome.pdb
structure structure_files/popc.pdb
  number 11986
  atoms 20
    outside sphere 0. 0. 0. 247.
  end atoms
  atoms 88 131
    inside sphere 0. 0. 0. 232.
  end atoms
end structure
structure structure_files/popc.pdb
  number 8607
  atoms 20
    inside sphere 0. 0. 0. 213.
  end atoms
  atoms 88 131
    outside sphere 0. 0. 0. 228.
  end atoms
end structure
structure structure_files/water.pdb
  number 1260000
  inside sphere 0. 0. 0. 208.
end structure
structure structure_files/water.pdb
  number 2340000
  inside box -257.5 -257.5 -257.5 257.5 257.5 257.5
  outside sphere 0. 0. 0. 252.
end structure
X
    sed -e 's/popc.pdb/popc_compact.pdb/' -e 's/output exosome.pdb/output exosome_compact.pdb/' exosome.inp > exosome_compact.inp
fi

echo "| input | atoms | wall s (median of $RUNS) | iterations | place s | solve s | check s | write s | peak RSS GB | result |"
echo "|---|---|---|---|---|---|---|---|---|---|"
for name in $NAMES; do
    walls=()
    for ((r = 0; r < RUNS; r++)); do
        rc=0
        /usr/bin/time -f "%e %M" -o time.txt "$DECLASH" pack "$name.inp" --overwrite -q --report "$name.json" || rc=$?
        read -r wall rss < <(tail -1 time.txt)
        walls+=("$wall")
    done
    med=$(printf '%s\n' "${walls[@]}" | sort -g | awk '{v[NR]=$1} END {print (NR%2) ? v[(NR+1)/2] : (v[NR/2]+v[NR/2+1])/2}')
    out=$name.pdb
    [[ $rc == 0 ]] || out=$name.pdb_FORCED
    verdict="exit $rc"
    if /usr/bin/python3 "$CHECKER" "$name.inp" "$out" --coord-slack 0 > "$name.check" 2>&1; then verdict="$verdict, checker passes"; else verdict="$verdict, checker FAILS"; fi
    /usr/bin/python3 - "$name.json" "$med" "$rss" "$verdict" "$name" <<'X'
import json, sys
j = json.load(open(sys.argv[1])); p = j["phase_seconds"]
print(f"| {sys.argv[5]} | {j['atoms']:,} | {sys.argv[2]} | {j['iterations']} | {p['place']:.2f} | {p['solve']:.2f} | {p['check']:.2f} | {p['format']:.2f} | {int(sys.argv[3]) / 1e6:.2f} | {sys.argv[4]} |")
X
done
