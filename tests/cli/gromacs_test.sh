#!/usr/bin/env bash
# End-to-end tests of `declash bilayer -o OUT.gro` (GROMACS .gro + .top for charmm27.ff), checked
# by GROMACS itself (gmx grompp, gmx pdb2gmx, gmx mdrun) and by tests/cli/gromacs_tools.py (its
# own parser and graph matcher, standard library only).
# Usage: gromacs_test.sh PATH/TO/declash CASE
#   CASE: grompp | pdb2gmx | em | bad_input
# Exit 0 pass, 1 fail, 77 skipped (GROMACS, its charmm27.ff or OpenMM's patches absent; or mdrun
# cannot run on this CPU). Under CI=true a skip fails.
set -euo pipefail

HERE=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
TOOLS="$HERE/gromacs_tools.py"
source "$HERE/../e2e_common.sh"
e2e_start "$@"

PATCHES=/usr/lib/python3/dist-packages/openmm/app/data
[[ -f $PATCHES/POPC.pdb ]] || skip "Debian's python3-simtk (the POPC patch) is absent"
command -v gmx > /dev/null || skip "GROMACS (gmx) is absent"
GMXTOP=${GMXLIB:-${GMXDATA:+$GMXDATA/top}}
GMXTOP=${GMXTOP:-/usr/share/gromacs/top}
[[ -f $GMXTOP/charmm27.ff/lipids.rtp ]] || skip "GROMACS's charmm27.ff is absent from $GMXTOP"

# One tile of OpenMM's POPC patch at 65 Å² per lipid.
TILE=62.9493x66.0849

# grompp FILE.gro FILE.top MDP OUT.tpr: runs gmx grompp, fails on an error or any warning or note.
grompp() {
    (cd "$T" && gmx -quiet grompp -f "$3" -c "$1" -p "$2" -o "$4" -po "$T/mdout.mdp" > "$T/grompp.log" 2>&1) ||
        fail "gmx grompp $1 $2: $(tail -20 "$T/grompp.log")"
    ! grep -qE "^(WARNING|NOTE)" "$T/grompp.log" || fail "gmx grompp $1 $2 warned: $(grep -A6 -E '^(WARNING|NOTE)' "$T/grompp.log")"
}

# The minimisation of the test: steepest descent, PME, CHARMM's force-switched 1.0-1.2 nm
# Lennard-Jones, flexible water (-DFLEXIBLE: every atom's force is a real one), no constraints.
cat > "$T/em.mdp" << 'EOF'
integrator    = steep
nsteps        = 500
emtol         = 10
emstep        = 0.01
define        = -DFLEXIBLE
cutoff-scheme = Verlet
nstlist       = 10
pbc           = xyz
coulombtype   = PME
rcoulomb      = 1.2
vdwtype       = cut-off
vdw-modifier  = force-switch
rvdw-switch   = 1.0
rvdw          = 1.2
constraints   = none
EOF

# The topology of OpenMM's POPC patch (in charmm27's naming) with declash's POPC moleculetype:
# patch_files TOP: writes $T/patch.gro and $T/patch.top (TOP's text before [ molecules ]).
patch_files() {
    read -r lipid lipids sol waters < <("$PYTHON" "$TOOLS" patch "$PATCHES/POPC.pdb" POPC "$GMXTOP/charmm27.ff" "$T/patch.gro")
    { sed '/^\[ molecules \]/,$d' "$1"; printf '[ molecules ]\n%s %s\n%s %s\n' "$lipid" "$lipids" "$sol" "$waters"; } > "$T/patch.top"
}

# field FILE.json KEY[.KEY...]: a value of a JSON file.
field() {
    "$PYTHON" -c 'import json, sys
v = json.load(open(sys.argv[1]))
for k in sys.argv[2].split("."):
    v = v[k]
print(v)' "$1" "$2"
}

# molecules TOP: the [ molecules ] lines as "NAME:COUNT NAME:COUNT ...".
molecules() { sed -n '/^\[ molecules \]/,$p' "$1" | grep -v '^[[;]' | awk 'NF {printf "%s%s:%s", sep, $1, $2; sep=" "}'; }

case $CASE in
grompp)
    # POPC, water and 0.15 M NaCl: grompp accepts it without a warning or note.
    "$DECLASH" bilayer --size $TILE --water 10 --salt 0.15 -o "$T/b.gro" --report "$T/b.json" -q
    [[ -s $T/b.top ]] || fail "no b.top beside b.gro"
    grep -q '^#include "charmm27.ff/forcefield.itp"' "$T/b.top" || fail "the .top does not include charmm27.ff/forcefield.itp"
    na=$(field "$T/b.json" bilayer.sodium)
    cl=$(field "$T/b.json" bilayer.chloride)
    [[ $na -gt 0 && $na == "$cl" ]] || fail "expected NaCl pairs: $na Na+, $cl Cl-"
    expect_eq "molecules" "$(molecules "$T/b.top")" "POPC:128 SOL:$(field "$T/b.json" bilayer.waters) NA:$na CL:$cl"
    expect_eq "atoms in the .gro" "$(sed -n 2p "$T/b.gro" | tr -d ' ')" "$(( $(wc -l < "$T/b.gro") - 3 ))"
    # The .gro's names are charmm27's (the patch's CHARMM36 names mapped): POPC's P is P1.
    grep -q '^ *1POPC     N    1' "$T/b.gro" || fail "the first atom is not POPC's N: $(sed -n 3p "$T/b.gro")"
    grep -q 'POPC    P1' "$T/b.gro" || fail "no POPC P1 in the .gro"
    grep -q 'SOL     OW' "$T/b.gro" && grep -q 'NA      NA' "$T/b.gro" && grep -q 'CL      CL' "$T/b.gro" ||
        fail "water and ions are not named SOL OW/HW1/HW2, NA, CL"
    grompp b.gro b.top "$T/em.mdp" "$T/b.tpr"
    grep -q "There are:   128      Other residues" "$T/grompp.log" || fail "grompp did not see 128 lipids: $(grep 'There are' "$T/grompp.log")"
    # POPC above, POPE below (no water: with water this pair does not resolve yet, docs/bilayer.md).
    "$DECLASH" bilayer --size $TILE --upper POPC --lower POPE -o "$T/a.gro" -q
    expect_eq "molecules" "$(molecules "$T/a.top")" "POPC:64 POPE:64"
    grep -v FLEXIBLE "$T/em.mdp" > "$T/dry.mdp" # no water: -DFLEXIBLE would be an unused macro (a warning)
    grompp a.gro a.top "$T/dry.mdp" "$T/a.tpr"
    # OpenMM's own POPC patch, converted by the test's own matcher, with declash's moleculetype.
    patch_files "$T/b.top"
    grompp patch.gro patch.top "$T/em.mdp" "$T/patch.tpr"
    ;;
pdb2gmx)
    # Each species' moleculetype equals what gmx pdb2gmx makes of one lipid in charmm27 naming:
    # the atoms (names, types, charges, in order) and the sets of bonds, 1-4 pairs, angles,
    # proper and improper dihedrals.
    "$DECLASH" bilayer --size $TILE --upper POPC --lower POPE -o "$T/b.gro" -q
    for lipid in POPC POPE; do
        "$PYTHON" "$TOOLS" residue "$T/b.gro" $lipid "$T/$lipid.pdb"
        (cd "$T" && gmx -quiet pdb2gmx -f $lipid.pdb -ff charmm27 -water tip3p -o $lipid.p2g.gro -p $lipid.p2g.top \
            -i $lipid.posre.itp > "$T/pdb2gmx.log" 2>&1) || fail "gmx pdb2gmx $lipid: $(tail -20 "$T/pdb2gmx.log")"
        "$PYTHON" "$TOOLS" compare "$T/b.top" $lipid "$T/$lipid.p2g.top" Other > "$T/compare.json" ||
            fail "$lipid: declash's moleculetype differs from pdb2gmx's: $(cat "$T/compare.json")"
        echo "$lipid: $(cat "$T/compare.json")"
    done
    ;;
em)
    # The minimised bilayer's largest force is finite and no larger than that of OpenMM's
    # equilibrated POPC patch after the same minimisation (one tile, 10 Å of water, 0.15 M NaCl).
    "$DECLASH" bilayer --size $TILE --water 10 --salt 0.15 -o "$T/b.gro" -q
    grompp b.gro b.top "$T/em.mdp" "$T/b.tpr"
    patch_files "$T/b.top"
    grompp patch.gro patch.top "$T/em.mdp" "$T/patch.tpr"
    for run in b patch; do
        set +e
        (cd "$T" && gmx -quiet mdrun -s $run.tpr -deffnm $run.em -nt 2 -pin off > "$T/$run.mdrun.out" 2>&1)
        rc=$?
        set -e
        if [[ $rc -ne 0 ]]; then
            # Debian's GROMACS is built to read the clock with rdtscp; a CPU (or VM) without it
            # cannot run mdrun at all.
            grep -q "rdtscp" "$T/$run.mdrun.out" && skip "gmx mdrun cannot run on this CPU (no rdtscp): $(grep -m1 -A1 'compiled to use' "$T/$run.mdrun.out" | tr '\n' ' ')"
            fail "gmx mdrun $run: $(tail -20 "$T/$run.mdrun.out")"
        fi
    done
    ours=$("$PYTHON" "$TOOLS" fmax "$T/b.em.log")
    theirs=$("$PYTHON" "$TOOLS" fmax "$T/patch.em.log")
    echo "Fmax after 500 steps of steepest descent: declash $ours, OpenMM's patch $theirs kJ/mol/nm"
    expect_py "finite Fmax no larger than the patch's" 'math.isfinite(float(a[0])) and float(a[0]) <= float(a[1])' "$ours" "$theirs"
    ;;
bad_input)
    expect_fail() { # expect_fail WHAT MESSAGE ARGS...: exit 2, the message, nothing written
        local what=$1 message=$2
        shift 2
        set +e
        "$DECLASH" bilayer "$@" 2> "$T/err"
        local rc=$?
        set -e
        [[ $rc -eq 2 ]] || fail "$what: exit $rc, expected 2"
        grep -q -- "$message" "$T/err" || fail "$what: not '$message': $(cat "$T/err")"
        [[ -z $(ls "$T" | grep -v '^err$\|\.mdp$\|^x\.top$') ]] || fail "$what: wrote $(ls "$T")"
    }
    expect_fail "DPPC has no charmm27 entry" "the lipid species DPPC has no entry in" --size 60 --lipid DPPC -o "$T/x.gro"
    expect_fail "no GROMACS there" "GROMACS output needs the force field charmm27.ff" --size 60 -o "$T/x.gro" --gromacs-top "$T/none"
    expect_fail "gzip .gro" "GROMACS reads .gro uncompressed" --size 60 -o "$T/x.gro.gz"
    expect_fail "--top without .gro" "--top goes with -o OUT.gro" --size 60 -o "$T/x.pdb" --top "$T/x.top"
    expect_fail "the .top named twice" "is named for two outputs" --size 60 -o "$T/x.gro" --top "$T/x.gro"
    touch "$T/x.top"
    expect_fail "an existing .top" "exists" --size $TILE -o "$T/x.gro"
    [[ ! -s $T/x.top ]] || fail "the existing .top was written"
    rm "$T/x.top"
    ;;
*)
    echo "unknown case $CASE" >&2
    exit 2
    ;;
esac
echo "PASS [$CASE]"
