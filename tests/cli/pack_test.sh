#!/usr/bin/env bash
# End-to-end tests of `declash pack` against Packmol's own test suite (../shared/packmol-suite,
# Packmol's testing folder, MIT) and the independent checker tools/pack_check.py (gemmi + numpy +
# scipy, none of declash's code).
# Usage: pack_test.sh PATH/TO/declash CASE
#   CASE: suite | expected_failures | conect | determinism | mmcif_entities | stdin | overfull | bad_input
#         | formats_benzene2 | formats_mixture | formats_solvprotein | formats_water_box_pbc
#         | rotation | restart | packmol21 | writeout | molarity | triclinic | flexible | surface
#         | lipid_layers
# Exit 0 pass, 1 fail, 77 skipped (the suite folder or the checker's Python modules are absent).
set -euo pipefail

HERE=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
CHECKER="$HERE/../../tools/pack_check.py"
SUITE=$(realpath -m "$HERE/../../../shared/packmol-suite")
source "$HERE/../e2e_common.sh"
e2e_start "$@"

need_suite() { [[ -d $SUITE/input_files ]] || skip "Packmol's suite is absent ($SUITE)"; }
# NAME.inp is refused: exit 2, a message on stderr matching REGEX, and no NAME.pdb or
# NAME.pdb_FORCED written.
expect_refused() { # NAME REGEX
    local rc=0
    "$DECLASH" pack "$1.inp" -q 2> "$1.err" || rc=$?
    expect_eq "$1: exit status" "$rc" 2
    grep -Eq "$2" "$1.err" || fail "$1: message '$(cat "$1.err")' does not match /$2/"
    [[ ! -e $1.pdb && ! -e $1.pdb_FORCED ]] || fail "$1: something was written"
}

need_checker() {
    "$PYTHON" -c 'import gemmi, scipy.spatial, numpy' 2>/dev/null ||
        skip "the checker needs python3-gemmi, python3-scipy and python3-numpy"
}

# The inputs Packmol expects to succeed (all but the two that must fail).
good_inputs() {
    local f
    for f in "$SUITE"/input_files/*.inp; do
        case $(basename "$f" .inp) in
            water_box_failed | protein_outside_pbc_error) ;;
            *) echo "$f" ;;
        esac
    done
}

# pack NAME [ARGS...]: runs an input of the suite from the suite's folder (its paths are relative
# to it, as `packmol < input_files/NAME.inp` runs them), writing into $T.
pack() {
    local name=$1
    shift
    (cd "$SUITE" && "$DECLASH" pack "input_files/$name.inp" -o "$T/$name.pdb" --report "$T/$name.json" -q "$@")
}

# write_rod: a zigzag rod of 11 carbons, 13 A long along z (not collinear, so a superposition
# fixes its rotation); rods SEED 'KEYWORDS': 20 of them in a slab 3 A thick (output rods.pdb).
write_rod() {
    awk 'BEGIN { for (i = 0; i < 11; i++) printf "HETATM%5d  C   ROD     1    %8.3f%8.3f%8.3f  1.00  0.00           C\n", i + 1, 0.8 * (i % 2), 0, 1.3 * i; print "END" }'
}
rods() { printf 'tolerance 2.0\nseed %s\noutput rods.pdb\nstructure rod.pdb\n  number 20\n  inside box 0 0 0 50 50 3\n  %s\nend structure\n' "$1" "$2"; }

case $CASE in
suite)
    # Every input Packmol expects to succeed: exit 0, the report's success, and the independent
    # checker's verdict on the written file (counts, rigidity, fixed poses, distances at minimum
    # image under pbc, Packmol's constraint penalties, CRYST1).
    need_suite
    need_checker
    n=0
    for f in $(good_inputs); do
        name=$(basename "$f" .inp)
        rc=0
        pack "$name" --threads 2 || rc=$?
        expect_eq "$name: exit status" "$rc" 0
        expect_eq "$name: report success" "$(json_get "$T/$name.json" success)" true
        (cd "$SUITE" && "$PYTHON" "$CHECKER" "input_files/$name.inp" "$T/$name.pdb" --coord-slack 0 > "$T/$name.check") ||
            { cat "$T/$name.check" >&2; fail "$name: the independent checker rejects the output"; }
        n=$((n + 1))
    done
    [[ $n -ge 19 ]] || fail "only $n suite inputs found"
    echo "PASS [$CASE]: $n inputs"
    ;;
expected_failures)
    # water_box_failed: 2 waters in a 3 x 3 x 1 Å box with Packmol's budget nloop 1, maxit 2:
    # it must fail, exit 1, and write the best try to OUTPUT_FORCED (as Packmol does), not OUTPUT.
    need_suite
    rc=0
    pack water_box_failed 2> "$T/err" || rc=$?
    expect_eq "water_box_failed: exit status" "$rc" 1
    grep -q "FAILED" "$T/err" || fail "water_box_failed: no failure message"
    [[ -s $T/water_box_failed.pdb_FORCED ]] || fail "water_box_failed: no OUTPUT_FORCED"
    [[ ! -e $T/water_box_failed.pdb ]] || fail "water_box_failed: a failed packing was written to OUTPUT"
    expect_eq "water_box_failed: report success" "$(json_get "$T/water_box_failed.json" success)" false
    # protein_outside_pbc_error: a fixed protein sticks out of the periodic box: refused, exit 2,
    # nothing written.
    rc=0
    pack protein_outside_pbc_error 2> "$T/err" || rc=$?
    expect_eq "protein_outside_pbc_error: exit status" "$rc" 2
    grep -q "outside the periodic box" "$T/err" || fail "protein_outside_pbc_error: message: $(cat "$T/err")"
    [[ ! -e $T/protein_outside_pbc_error.pdb && ! -e $T/protein_outside_pbc_error.pdb_FORCED ]] ||
        fail "protein_outside_pbc_error: something was written"
    echo "PASS [$CASE]"
    ;;
conect)
    # The CONECT records equal those of Packmol's own outputs (output_files/), and so does every
    # column of the atom records except the coordinates.
    need_suite
    for pair in benzene2:benzene2.pdb water_box_conect:water_connect.pdb; do
        name=${pair%%:*}
        expected=$SUITE/output_files/${pair#*:}
        pack "$name"
        diff <(grep '^CONECT' "$T/$name.pdb") <(grep '^CONECT' "$expected") > /dev/null ||
            fail "$name: CONECT differs from $expected"
        [[ $(grep -c '^CONECT' "$T/$name.pdb") -gt 0 ]] || fail "$name: no CONECT written"
        diff <(grep -E '^(ATOM|HETATM)' "$T/$name.pdb" | cut -c1-30,55-80) \
             <(grep -E '^(ATOM|HETATM)' "$expected" | cut -c1-30,55-80) > /dev/null ||
            fail "$name: atom records (apart from coordinates) differ from $expected"
    done
    echo "PASS [$CASE]"
    ;;
determinism)
    # 1 and 2 threads write identical bytes (open and periodic inputs).
    need_suite
    for name in mixture spherical water_box_pbc; do
        pack "$name" --threads 1
        mv "$T/$name.pdb" "$T/$name.1.pdb"
        pack "$name" --threads 2 --overwrite
        cmp -s "$T/$name.1.pdb" "$T/$name.pdb" || fail "$name: 1 and 2 threads differ"
    done
    echo "PASS [$CASE]"
    ;;
mmcif_entities)
    # mmCIF output of 24,000 molecules of three residue names (three chains of 9,999 residues):
    # gemmi reads it, and the entities are what gemmi's own setup_entities makes of the same
    # residues (one per residue name, in order of first appearance, each with its subchains);
    # every atom's label_entity_id is its residue name's entity.
    need_checker
    cd "$T"
    for r in AAA BBB CCC; do printf 'HETATM    1  C1  %s     1       0.000   0.000   0.000\nHETATM    2  C2  %s     1       1.000   0.000   0.000\nEND\n' $r $r > $r.pdb; done
    { printf 'tolerance 2.0\noutput out.cif\nfiletype pdb\n'
      for r in AAA BBB CCC; do printf 'structure %s.pdb\n  number 8000\n  inside box 0 0 0 300 300 300\nend structure\n' $r; done; } > m.inp
    "$DECLASH" pack m.inp -o out.cif -q || fail "pack to mmCIF: exit $?"
    "$PYTHON" - out.cif <<'PY' || fail "the mmCIF's entities are not gemmi's"
import sys, gemmi
doc = gemmi.cif.read(sys.argv[1])
st = gemmi.make_structure_from_block(doc.sole_block())
assert sum(len(ch) for ch in st[0]) == 24000, "residue count"
written = [(e.name, e.entity_type, list(e.subchains)) for e in st.entities]
ref = gemmi.make_structure_from_block(doc.sole_block())
ref.entities.clear()
ref.setup_entities()
# gemmi's own entities, named as declash names them: 1, 2, ... in order
expected = [(str(i + 1), e.entity_type, list(e.subchains)) for i, e in enumerate(ref.entities)]
assert written == expected, f"entities {[(n, len(s)) for n, _, s in written]} != {[(n, len(s)) for n, _, s in expected]}"
assert len(written) == 3
block = doc.sole_block()
ent = block.find_values("_atom_site.label_entity_id")
res = block.find_values("_atom_site.label_comp_id")
first = {}
for r in res:
    first.setdefault(r, str(len(first) + 1))
assert all(first[r] == e for r, e in zip(res, ent)), "label_entity_id"
print("ok:", [(n, len(s)) for n, _, s in written])
PY
    echo "PASS [$CASE]"
    ;;
stdin)
    # Read from standard input, as `packmol < input` (paths relative to the working directory).
    need_suite
    (cd "$SUITE" && "$DECLASH" pack -o "$T/stdin.pdb" -q < input_files/water_box.inp) || fail "stdin: exit $?"
    (cd "$SUITE" && "$DECLASH" pack input_files/water_box.inp -o "$T/file.pdb" -q)
    # Identical but for the TITLE, which names the input.
    cmp -s <(grep -v '^TITLE' "$T/stdin.pdb") <(grep -v '^TITLE' "$T/file.pdb") ||
        fail "stdin: differs from the same input read from a file"
    # xyz output by extension.
    (cd "$SUITE" && "$DECLASH" pack input_files/water_box.inp -o "$T/w.xyz" -q)
    expect_eq "xyz atom count" "$(head -1 "$T/w.xyz")" 3000
    expect_eq "xyz lines" "$(wc -l < "$T/w.xyz")" 3002
    echo "PASS [$CASE]"
    ;;
overfull)
    # 1,500 waters in a 26 Å box cannot all fit at tolerance 2 Å (though no volume bound proves
    # it): the run stops for lack of progress, exits 1 and says where; with --remove-unresolved
    # it removes molecules until the rest passes, and the independent checker agrees on the rest.
    need_checker
    cd "$T"
    cp "$SUITE/structure_files/water.pdb" . 2> /dev/null ||
        printf 'HETATM    1  H   HOH     1       9.626   6.787  12.673\nHETATM    2  H   HOH     1       9.626   8.420  12.673\nHETATM    3  O   HOH     1      10.203   7.604  12.673\nEND\n' > water.pdb
    printf 'tolerance 2.0\noutput full.pdb\nstructure water.pdb\n  number 1500\n  inside box 0 0 0 26 26 26\nend structure\n' > full.inp
    rc=0
    "$DECLASH" pack full.inp --stall 300 -q --report full.json 2> err.txt || rc=$?
    expect_eq "over-full: exit" "$rc" 1
    expect_eq "over-full: stalled" "$(json_get full.json stalled)" true
    expect_iteration_log full.json
    grep -q "molecules are still in clash or outside their region" err.txt || fail "over-full: no per-structure message: $(cat err.txt)"
    [[ -s full.pdb_FORCED && ! -e full.pdb ]] || fail "over-full: the best try must be in full.pdb_FORCED only"
    "$DECLASH" pack full.inp --stall 300 -q --report removed.json --remove-unresolved || fail "--remove-unresolved: exit $?"
    # The runs after each removal continue the log: still iterations + 1 entries, numbered on.
    expect_iteration_log removed.json
    kept=$(json_get removed.json molecules_written)
    removed=$("$PYTHON" -c 'import json,sys; print(len(json.load(open(sys.argv[1]))["removed"]))' removed.json)
    expect_py "kept + removed = 1500" "int(a[0]) + int(a[1]) == 1500 and int(a[1]) > 0" "$kept" "$removed"
    sed "s/number 1500/number $kept/" full.inp > kept.inp
    "$PYTHON" "$CHECKER" kept.inp full.pdb --coord-slack 0 > check.txt || { cat check.txt >&2; fail "--remove-unresolved: the checker rejects the rest"; }
    echo "PASS [$CASE]: kept $kept, removed $removed"
    ;;
rotation)
    # constrain_rotation: zigzag rods 13 A long in a slab 3 A thick, their angle about x held to
    # 90 +- 25 degrees. Drawn at random inside the bounds, about half of the rods stand too
    # steep for the slab (kept fixed, as declash did before, the run fails); turning within the
    # bounds they all fit. The checker recovers each rod's rotation by superposition and checks
    # its Euler angles against the bounds; with bounds 90 +- 5 the same file must fail there.
    need_checker
    cd "$T"
    write_rod > rod.pdb
    for seed in 7; do
        rods $seed 'constrain_rotation x 90 25' > rods$seed.inp
        rc=0
        "$DECLASH" pack rods$seed.inp -o rods$seed.pdb --report rods$seed.json -q || rc=$?
        expect_eq "seed $seed: exit status" "$rc" 0
        "$PYTHON" "$CHECKER" rods$seed.inp rods$seed.pdb > check$seed.txt ||
            { cat check$seed.txt >&2; fail "seed $seed: the checker rejects the packing"; }
        grep -q "constrain_rotation: worst excess" check$seed.txt || fail "seed $seed: the checker did not check the rotations"
        rods $seed 'constrain_rotation x 90 5' > narrow$seed.inp
        rc=0
        "$PYTHON" "$CHECKER" narrow$seed.inp rods$seed.pdb > narrow$seed.txt || rc=$?
        expect_eq "seed $seed: checker with bounds 90 +- 5" "$rc" 1
        grep -q "FAIL: constrain_rotation" narrow$seed.txt || fail "seed $seed: the narrow bounds did not fail on the rotations"
    done
    # All three axes bounded at once.
    rods 7 'constrain_rotation x 90 25
  constrain_rotation y 30 20
  constrain_rotation z -40 15' > three.inp
    rc=0
    "$DECLASH" pack three.inp -o three.pdb -q || rc=$?
    expect_eq "three axes: exit status" "$rc" 0
    "$PYTHON" "$CHECKER" three.inp three.pdb > three.txt || { cat three.txt >&2; fail "three axes: the checker rejects the packing"; }
    echo "PASS [$CASE]"
    ;;
molarity)
    # `molarity M` (and `charge Q`): the ion counts from the region's free volume, against an
    # independent count (the sphere's analytic volume less the fixed protein's mass / 1.35 g/cm^3,
    # gemmi's masses), plus counter-ions for the protein's charge; the same file as the input with
    # those counts given by `number`; Packmol's test by the checker; refusals exit 2.
    need_suite
    need_checker
    S="$SUITE/structure_files"
    cd "$T"
    solvated() { # the suite's solvprotein with 0.15 M of each ion (SOD, CLA: charge from their names)
        printf 'tolerance 2.0\nseed 7\noutput %s\nstructure %s/protein.pdb\n  number 1\n  fixed 0. 0. 0. 0. 0. 0.\n  center\n  charge -4\nend structure\n' "$1" "$S"
        printf 'structure %s/water.pdb\n  number 1000\n  inside sphere 0. 0. 0. 50.\nend structure\n' "$S"
        printf 'structure %s/CLA.pdb\n  %b\n  inside sphere 0. 0. 0. 50.\nend structure\n' "$S" "$2"
        printf 'structure %s/SOD.pdb\n  %b\n  inside sphere 0. 0. 0. 50.\nend structure\n' "$S" "$3"
    }
    read -r ncl nna < <("$PYTHON" - "$S/protein.pdb" <<'PY'
import math, sys, gemmi
st = gemmi.read_structure(sys.argv[1])
atoms = [a for r in st[0][0] for a in r] if len(st[0]) == 1 else [a for c in st[0] for r in c for a in r]
n = len(atoms)
c = [sum(a.pos.x for a in atoms) / n, sum(a.pos.y for a in atoms) / n, sum(a.pos.z for a in atoms) / n]
mass = sum(a.element.weight for a in atoms
           if math.dist((a.pos.x, a.pos.y, a.pos.z), c) <= 50)
free = 4 / 3 * math.pi * 50 ** 3 - mass / 1.35 * 1e24 / 6.02214076e23
pairs = 0.15 * 6.02214076e23 * free / 1e27
if abs(pairs - math.floor(pairs) - 0.5) < 0.05:
    sys.exit("the expected count %.3f is too near a half to compare" % pairs)
pairs = round(pairs)
print(pairs, pairs + 4)  # CLA, SOD: the protein's -4 e neutralised by 4 more Na+
PY
)
    solvated mol.pdb 'molarity 0.15' 'molarity 0.15' > mol.inp
    rc=0; "$DECLASH" pack mol.inp --report mol.json > mol.log 2>&1 || rc=$?
    expect_eq "molarity: exit status" "$rc" 0
    grep -q "counter-ions for the net charge -4 e" mol.log || fail "molarity: no note of the counter-ions: $(cat mol.log)"
    expect_eq "molarity: Cl- count" "$(grep -c '^HETATM.* CLA ' mol.pdb)" "$ncl"
    expect_eq "molarity: Na+ count" "$(grep -c '^HETATM.* SOD ' mol.pdb)" "$nna"
    solvated num.pdb "number $ncl" "number $nna" > num.inp
    "$DECLASH" pack num.inp -q
    cmp <(grep -v '^TITLE' mol.pdb) <(grep -v '^TITLE' num.pdb) || fail "molarity: the output differs from the same input with 'number' (TITLE aside: it names the input)"
    "$PYTHON" "$CHECKER" num.inp mol.pdb > mol.check || { cat mol.check >&2; fail "molarity: the checker rejects the packing"; }
    # refusals
    expect_refused() { # WHAT INPUT MESSAGE
        local rc=0
        "$DECLASH" pack "$2" -q > r.log 2>&1 || rc=$?
        expect_eq "$1: exit status" "$rc" 2
        grep -q "$3" r.log || fail "$1: expected '$3' in: $(cat r.log)"
    }
    solvated r1.pdb 'molarity 0.15\n  number 3' 'molarity 0.15' > r1.inp
    expect_refused "molarity and number" r1.inp "not both"
    printf 'tolerance 2.0\noutput r2.pdb\nstructure %s/SOD.pdb\n  molarity 0.1\n  over plane 0 0 1 0\nend structure\n' "$S" > r2.inp
    expect_refused "unbounded region" r2.inp "needs a bounded region"
    printf 'tolerance 2.0\noutput r3.pdb\nstructure %s/SOD.pdb\n  molarity 0.1\n  inside box 0 0 0 5 5 5\nend structure\n' "$S" > r3.inp
    expect_refused "no molecule" r3.inp "asks for no molecule"
    printf 'tolerance 2.0\noutput r4.pdb\nstructure %s/SOD.pdb\n  molarity -1\n  inside box 0 0 0 50 50 50\nend structure\n' "$S" > r4.inp
    expect_refused "negative molarity" r4.inp "must be above 0"
    printf 'tolerance 2.0\noutput r5.pdb\nstructure %s/SOD.pdb\n  molarity nan\n  inside box 0 0 0 50 50 50\nend structure\n' "$S" > r5.inp
    expect_refused "NaN molarity" r5.inp "not a number"
    ;;
restart)
    # Packmol's restart files (tests/data/pack_restart: written by Packmol 20.14, see its README).
    # (a) declash places molecules from Packmol's restart files (whole system, per structure)
    #     where Packmol's own output has them: `check` writes the starting point unsolved;
    # (b) declash's restart_to, read back by declash, gives its output again;
    # (c) Packmol, where installed, reads declash's restart file to the same coordinates;
    # (d) molecules added to a packing restarted from Packmol's; (e) bad restart files: exit 2.
    need_checker
    D="$HERE/../data/pack_restart"
    cd "$T"
    coords_diff() { # the largest coordinate difference of two PDBs (same atom count)
        "$PYTHON" - "$1" "$2" <<'PY'
import sys
def coords(p):
    return [(float(l[30:38]), float(l[38:46]), float(l[46:54])) for l in open(p) if l.startswith(("ATOM", "HETATM"))]
a, b = coords(sys.argv[1]), coords(sys.argv[2])
print("count %d %d" % (len(a), len(b)) if len(a) != len(b) or not a else
      "%.4f" % max(abs(x - y) for p, q in zip(a, b) for x, y in zip(p, q)))
PY
    }
    expect_same_coords() { # WHAT A B
        local d
        d=$(coords_diff "$2" "$3")
        [[ $d == 0.0000 || $d == 0.0010 ]] || fail "$1: coordinates differ by $d (expected at most 0.001 A)"
    }
    # the inputs of the data folder, with their paths made absolute and `restart_to` turned into
    # `restart_from` (the output named by -o)
    from_packmol() { # INPUT [sed expressions...]
        local f=$1
        shift
        sed "$@" -e "s|^structure |structure $D/|" -e "s|restart_to |restart_from $D/|" "$D/$f"
    }
    # (a) the whole system, then per structure
    from_packmol box.inp -e 's/^tolerance/check\ntolerance/' > a_box.inp
    rc=0; "$DECLASH" pack a_box.inp -o a_box.pdb -q || rc=$?
    expect_eq "(a) box: exit status" "$rc" 0
    expect_same_coords "(a) box from Packmol's restart" a_box.pdb "$D/box_packmol.pdb"
    from_packmol mix.inp -e 's/^tolerance/check\ntolerance/' -e '/^  restart_to/d' > a_mix_all.inp
    grep -q "restart_from $D/mix_all.restart" a_mix_all.inp || fail "(a) mix: the input was not rewritten"
    rc=0; "$DECLASH" pack a_mix_all.inp -o a_mix_all.pdb -q || rc=$?
    expect_eq "(a) mix, whole system: exit status" "$rc" 0
    expect_same_coords "(a) mix from Packmol's whole-system restart" a_mix_all.pdb "$D/mix_packmol.pdb"
    from_packmol mix.inp -e 's/^tolerance/check\ntolerance/' -e '/^restart_to/d' > a_mix_each.inp
    rc=0; "$DECLASH" pack a_mix_each.inp -o a_mix_each.pdb -q || rc=$?
    expect_eq "(a) mix, per structure: exit status" "$rc" 0
    expect_same_coords "(a) mix from Packmol's per-structure restarts" a_mix_each.pdb "$D/mix_packmol.pdb"
    # (b) declash writes restart files (whole system and per structure) and reads them back
    sed -e "s|^structure |structure $D/|" -e 's/^seed 202/seed 5/' -e 's/restart_to mix_/restart_to b_/' \
        "$D/mix.inp" > b_run.inp
    rc=0; "$DECLASH" pack b_run.inp -o b_run.pdb -q || rc=$?
    expect_eq "(b) the run: exit status" "$rc" 0
    expect_eq "(b) whole-system restart lines" "$(wc -l < b_all.restart)" 52
    expect_eq "(b) water restart lines" "$(wc -l < b_water.restart)" 40
    expect_eq "(b) methanol restart lines" "$(wc -l < b_methanol.restart)" 12
    "$PYTHON" "$CHECKER" b_run.inp b_run.pdb > b_run.check || { cat b_run.check >&2; fail "(b) the checker rejects the run"; }
    sed -e 's/^restart_to b_all.restart/check\nrestart_from b_all.restart/' -e '/^  restart_to/d' b_run.inp > b_all.inp
    rc=0; "$DECLASH" pack b_all.inp -o b_all.pdb -q || rc=$?
    expect_eq "(b) from declash's whole-system restart: exit status" "$rc" 0
    expect_same_coords "(b) from declash's whole-system restart" b_all.pdb b_run.pdb
    sed -e 's/^restart_to b_all.restart/check/' -e 's/restart_to b_/restart_from b_/' b_run.inp > b_each.inp
    rc=0; "$DECLASH" pack b_each.inp -o b_each.pdb -q || rc=$?
    expect_eq "(b) from declash's per-structure restarts: exit status" "$rc" 0
    expect_same_coords "(b) from declash's per-structure restarts" b_each.pdb b_run.pdb
    # An existing restart_to file is kept without --overwrite (exit 2, nothing written).
    rc=0; "$DECLASH" pack b_run.inp -o b_again.pdb -q 2> b_again.err || rc=$?
    expect_eq "(b) existing restart_to: exit status" "$rc" 2
    [[ ! -e b_again.pdb ]] || fail "(b) existing restart_to: the output was written"
    # (c) Packmol reads declash's restart file
    if command -v packmol > /dev/null; then
        sed -e 's/^output .*/output c_packmol.pdb/' b_all.inp > c.inp
        packmol < c.inp > c.log 2>&1 || { tail -20 c.log >&2; fail "(c) packmol failed on declash's restart"; }
        expect_same_coords "(c) Packmol from declash's restart" c_packmol.pdb b_run.pdb
    else
        echo "(c) skipped: packmol is not installed"
    fi
    # (d) 20 more waters added to Packmol's packing of 60 in a larger box: the 60 start where
    # Packmol left them, the 20 are placed; the result passes the checker
    printf 'tolerance 2.0\noutput d.pdb\nstructure %s/water.pdb\n  number 60\n  inside box 0. 0. 0. 16. 16. 16.\n  restart_from %s/box.restart\nend structure\nstructure %s/water.pdb\n  number 20\n  inside box 0. 0. 0. 16. 16. 16.\nend structure\n' \
        "$D" "$D" "$D" > d.inp
    rc=0; "$DECLASH" pack d.inp -q || rc=$?
    expect_eq "(d) added molecules: exit status" "$rc" 0
    "$PYTHON" "$CHECKER" d.inp d.pdb > d.check || { cat d.check >&2; fail "(d) the checker rejects the packing"; }
    # (e) bad restart files
    head -59 "$D/box.restart" > short.restart
    sed '3s/.*/  1.0 2.0 NaN 0.1 0.2 0.3/' "$D/box.restart" > nan.restart
    sed '4s/.*/  1.0 2.0 3.0 0.1 0.2/' "$D/box.restart" > five.restart
    for bad in missing:"line 5: the restart file 'missing.restart' does not exist" \
               short:"line 5: restart file 'short.restart' has 59 molecules, expected 60" \
               nan:"line 5: restart file 'nan.restart' line 3: 'NaN' is not a finite number" \
               five:"line 5: restart file 'five.restart' line 4: 5 numbers, expected 6"; do
        name=${bad%%:*}
        sed -e "s|^structure |structure $D/|" -e "s|restart_to box.restart|restart_from $name.restart|" \
            -e 's/^output .*/output e.pdb/' "$D/box.inp" > e_$name.inp
        rc=0; "$DECLASH" pack e_$name.inp -q 2> e_$name.err || rc=$?
        expect_eq "(e) $name: exit status" "$rc" 2
        grep -qF "${bad#*:}" e_$name.err || fail "(e) $name: message '$(cat e_$name.err)'"
        [[ ! -e e.pdb && ! -e e.pdb_FORCED ]] || fail "(e) $name: something was written"
    done
    echo "PASS [$CASE]"
    ;;
writeout)
    # writeout N: every N iterations the try so far goes to OUTPUT_FORCED when its count of
    # unresolved molecules is a new low (writebad: every time), with the restart_to files; a run
    # that succeeds removes it and writes OUTPUT; one that fails leaves its final, checked best
    # try there.
    need_checker
    cd "$T"
    write_rod > rod.pdb
    rods 7 'constrain_rotation x 90 25' | sed 's/^output rods.pdb/output w.pdb\nwriteout 2\nrestart_to w.restart/' > w.inp
    rc=0; "$DECLASH" pack w.inp --report w.json 2> w.err || rc=$?
    expect_eq "writeout 2: exit status" "$rc" 0
    tr '\r' '\n' < w.err | grep '^writeout: iteration' > w.lines || fail "writeout 2: nothing was written during the run"
    ! grep -Ev '^writeout: iteration [0-9]*[02468]: ' w.lines || fail "writeout 2: a write at an odd iteration"
    [[ ! -e w.pdb_FORCED ]] || fail "writeout 2: the try was not removed after success"
    [[ $(wc -l < w.restart) -eq 20 ]] || fail "writeout 2: restart_to not written"
    "$PYTHON" "$CHECKER" w.inp w.pdb > w.check || { cat w.check >&2; fail "writeout 2: the checker rejects the output"; }
    # writebad: a write at every second iteration of a run capped at 9 (which fails)
    sed 's/^writeout 2/writeout 2\nwritebad/' w.inp > wb.inp
    rc=0; "$DECLASH" pack wb.inp --max-iterations 9 --overwrite --report wb.json 2> wb.err || rc=$?
    expect_eq "writebad: exit status" "$rc" 1
    expect_eq "writebad: writes" "$(tr '\r' '\n' < wb.err | grep -c '^writeout: iteration')" 4
    [[ -e w.pdb_FORCED ]] || fail "writebad: no best try written"
    rc=0; "$PYTHON" "$CHECKER" wb.inp w.pdb_FORCED > wb.check || rc=$?
    expect_eq "writebad: the checker on the failed try" "$rc" 1
    echo "PASS [$CASE]"
    ;;
packmol21)
    # Packmol 21's additions: `declash pack -i IN -o OUT` writes what `declash pack IN -o OUT`
    # writes; `disable_movebad` changes nothing (declash has no move-bad heuristic);
    # `non_standard_conect` reads CONECT numbers separated by spaces: a file written that way
    # gives the output of the same bonds in standard columns, and without the keyword it is
    # refused (exit 2).
    cd "$T"
    atoms='HETATM    1  C1  MOH     1       0.000   0.000   0.000  1.00  0.00           C
HETATM    2  O1  MOH     1       1.420   0.000   0.000  1.00  0.00           O
HETATM    3  HO  MOH     1       1.740   0.900   0.000  1.00  0.00           H
HETATM    4  H1  MOH     1      -0.360   1.030   0.000  1.00  0.00           H
HETATM    5  H2  MOH     1      -0.360  -0.510   0.890  1.00  0.00           H
HETATM    6  H3  MOH     1      -0.360  -0.510  -0.890  1.00  0.00           H'
    printf '%s\nCONECT    1    2    4    5    6\nCONECT    2    1    3\nEND\n' "$atoms" > standard.pdb
    printf '%s\nCONECT 1 2 4 5 6\nCONECT 2 1 3\nEND\n' "$atoms" > spaces.pdb
    inp() { printf 'tolerance 2.0\n%s\noutput %s\nstructure %s\n  number 20\n  inside box 0. 0. 0. 14. 14. 14.\nend structure\n' "$1" "$2" "$3"; }
    inp '' standard.out.pdb standard.pdb > standard.inp
    rc=0; "$DECLASH" pack standard.inp -q || rc=$?
    expect_eq "standard CONECT: exit status" "$rc" 0
    [[ $(grep -c '^CONECT' standard.out.pdb) -eq 40 ]] || fail "standard CONECT: expected 40 CONECT records"
    inp non_standard_conect spaces.out.pdb spaces.pdb > spaces.inp
    rc=0; "$DECLASH" pack spaces.inp -q || rc=$?
    expect_eq "non_standard_conect: exit status" "$rc" 0
    cmp <(grep -v '^REMARK\|^TITLE' standard.out.pdb) <(grep -v '^REMARK\|^TITLE' spaces.out.pdb) ||
        fail "non_standard_conect: the output differs from the standard file's"
    inp '' refused.pdb spaces.pdb > refused.inp
    rc=0; "$DECLASH" pack refused.inp -q 2> refused.err || rc=$?
    expect_eq "spaces without non_standard_conect: exit status" "$rc" 2
    grep -q "cannot read the atom of a CONECT record" refused.err || fail "spaces without non_standard_conect: message '$(cat refused.err)'"
    [[ ! -e refused.pdb ]] || fail "spaces without non_standard_conect: something was written"
    rc=0; "$DECLASH" pack -i standard.inp -o dash_i.pdb -q || rc=$?
    expect_eq "-i: exit status" "$rc" 0
    "$DECLASH" pack standard.inp -o positional.pdb -q
    cmp <(grep -v '^REMARK\|^TITLE' dash_i.pdb) <(grep -v '^REMARK\|^TITLE' positional.pdb) || fail "-i: the output differs"
    rc=0; "$DECLASH" pack standard.inp -i standard.inp -o twice.pdb -q 2> twice.err || rc=$?
    expect_eq "INPUT and -i: exit status" "$rc" 2
    inp disable_movebad movebad.pdb standard.pdb > movebad.inp
    "$DECLASH" pack movebad.inp -q
    cmp <(grep -v '^REMARK\|^TITLE' movebad.pdb) <(grep -v '^REMARK\|^TITLE' standard.out.pdb) ||
        fail "disable_movebad: the output differs"
    # Forms Packmol.jl (or Packmol's Fortran read) adds: a global `connect no`, `add_amber_ter
    # true|false`, a number ended by a comma.
    inp 'connect no' global_connect.pdb standard.pdb > global_connect.inp
    "$DECLASH" pack global_connect.inp -q
    [[ $(grep -c '^CONECT' global_connect.pdb) -eq 0 ]] || fail "global connect no: CONECT records written"
    inp 'add_amber_ter false' ter_false.pdb standard.pdb > ter_false.inp
    inp 'add_amber_ter true' ter_true.pdb standard.pdb > ter_true.inp
    "$DECLASH" pack ter_false.inp -q && "$DECLASH" pack ter_true.inp -q
    [[ $(grep -c '^TER' ter_false.pdb) -eq 0 && $(grep -c '^TER' ter_true.pdb) -eq 20 ]] ||
        fail "add_amber_ter false|true: $(grep -c '^TER' ter_false.pdb) and $(grep -c '^TER' ter_true.pdb) TER records, expected 0 and 20"
    inp '' comma.pdb standard.pdb | sed 's/inside box 0. 0. 0. 14./inside box 0. 0. 0., 14./' > comma.inp
    grep -q '0\., 14\.' comma.inp || fail "comma: the input was not made"
    "$DECLASH" pack comma.inp -q
    cmp <(grep -v '^REMARK\|^TITLE' comma.pdb) <(grep -v '^REMARK\|^TITLE' standard.out.pdb) ||
        fail "a number ended by a comma: the output differs"
    echo "PASS [$CASE]"
    ;;
bad_input)
    # Each bad input: exit 2, its message, and nothing written.
    cd "$T"
    printf 'HETATM    1  O   HOH     1       0.000   0.000   0.000\nHETATM    2  H   HOH     1       0.957   0.000   0.000\nHETATM    3  H   HOH     1      -0.240   0.927   0.000\nEND\n' > w.pdb
    printf 'HETATM    1  O   HOH     1       0.000   0.000\n' > truncated.pdb
    printf 'HETATM    1  O   HOH     1         nan   0.000   0.000\n' > nan.pdb
    : > empty.pdb
    body() { printf 'tolerance 2.0\noutput out.pdb\nstructure %s\n  number %s\n  %s\nend structure\n' "$1" "$2" "$3"; }
    check_bad() { # NAME MESSAGE_REGEX (input on stdin)
        local name=$1 regex=$2 rc=0
        cat > "$name.inp"
        "$DECLASH" pack "$name.inp" -q > out.txt 2> err.txt || rc=$?
        [[ $rc -eq 2 ]] || fail "$name: exit $rc, expected 2 ($(cat err.txt))"
        grep -Eq "$regex" err.txt || fail "$name: message '$(cat err.txt)' does not match /$regex/"
        [[ ! -e out.pdb && ! -e out.pdb_FORCED ]] || fail "$name: something was written"
    }
    body w.pdb 10 'inside box 0 0 0 20 20 20' | sed 's/^tolerance 2.0/tolerance 2.0\nfrobnicate 3/' |
        check_bad unknown_keyword "line 2: unknown keyword 'frobnicate'"
    body w.pdb 10 'inside box 0 0 0 20 20 20' | sed 's/^tolerance 2.0/tolerance 2.0\nuse_compression 0.5/' |
        check_bad use_compression "line 2: 'use_compression' \(Packmol.jl's packing at a fraction of the density.*\) is not supported"
    body w.pdb 10 'inside box 0 0 0 20 20 20' | sed 's/^tolerance 2.0/tolerance 2.0\ntolerance_precision 0.01/' |
        check_bad tolerance_precision "line 2: 'tolerance_precision' \(Packmol.jl's split of Packmol's success threshold\) is not supported"
    body w.pdb 10 'end repeat' | check_bad end_repeat "line 5: 'end repeat' \(Packmol.jl's polymers of fragments\) is not supported"
    body missing.pdb 10 'inside box 0 0 0 20 20 20' | check_bad missing_file "line 3: .*does not exist"
    body w.pdb 0 'inside box 0 0 0 20 20 20' | check_bad number_zero "line 4: 'number' must be at least 1"
    body w.pdb 10 'inside sphere 0 0 0 -5' | check_bad negative_radius "line 5: the sphere's radius must be positive"
    body w.pdb 10 'inside box 0 0 0 -20 20 20' | check_bad empty_box "line 5: the box is empty"
    body w.pdb 100 'inside box 0 0 0 4 4 4' | check_bad box_too_small "infeasible"
    body truncated.pdb 10 'inside box 0 0 0 20 20 20' | check_bad truncated_file "no coordinates in columns 31-54"
    body nan.pdb 10 'inside box 0 0 0 20 20 20' | check_bad nan_coordinate "not finite|no coordinates"
    body empty.pdb 10 'inside box 0 0 0 20 20 20' | check_bad empty_file "has no atoms"
    body w.pdb 10 'inside box 0 0 0 20 20 abc' | check_bad not_a_number "'abc' is not a number"
    body w.pdb 10 'over plane 0 0 1 5' | check_bad unbounded_region "unbounded"
    printf 'tolerance 2.0\noutput out.pdb\nstructure w.pdb\n  number 3\n  inside box 0 0 0 9 9 9\n' |
        check_bad unclosed_structure "not closed by 'end structure'"
    printf 'tolerance 2.0\noutput out.pdb\nstructure w.pdb\n  number 2\n  atoms 1 7\n  inside box 0 0 0 9 9 9\n  end atoms\nend structure\n' |
        check_bad atom_index "names atom 7, but 'w.pdb' has 3 atoms"
    printf 'tolerance 2.0\noutput out.pdb\n' | check_bad no_structure "no 'structure' block"
    printf 'tolerance 2.0\noutput out.pdb\nstructure w.pdb\n  number 2\n  fixed 0 0 0 0 0 0\nend structure\n' |
        check_bad fixed_number "fixed structure must have 'number 1'"
    printf 'tolerance 2.0\noutput out.pdb\npbc 10 10\nstructure w.pdb\n  number 2\nend structure\n' |
        check_bad pbc_numbers "'pbc' is incomplete|'pbc' takes 3 numbers"
    # mmCIF structure files (gemmi reads them): malformed, without atoms, non-finite; a file
    # whose extension is none of the formats is read as the filetype and refused if it is not;
    # an output name whose extension declash does not write.
    printf 'data_x\nloop_\n_atom_site.id\n_atom_site.Cartn_x\n1 2 3\n' > malformed.cif
    printf 'data_x\n_entry.id x\n' > nomodel.cif
    printf 'data_x\nloop_\n_atom_site.group_PDB\n_atom_site.id\n_atom_site.type_symbol\n_atom_site.label_atom_id\n_atom_site.label_alt_id\n_atom_site.label_comp_id\n_atom_site.label_asym_id\n_atom_site.label_seq_id\n_atom_site.Cartn_x\n_atom_site.Cartn_y\n_atom_site.Cartn_z\n_atom_site.occupancy\n_atom_site.B_iso_or_equiv\n_atom_site.auth_seq_id\n_atom_site.auth_asym_id\nHETATM 1 O O . HOH A 1 0.0 nan 0.0 1 0 1 A\n' > nan.cif
    printf '@<TRIPOS>MOLECULE\nwater\n' > w.mol2
    body malformed.cif 10 'inside box 0 0 0 20 20 20' | check_bad malformed_mmcif "line 3: malformed.cif: cannot read as PDB or mmCIF: .*Wrong number of values"
    body nomodel.cif 10 'inside box 0 0 0 20 20 20' | check_bad mmcif_without_atoms "line 3: nomodel.cif: no atoms found"
    body nan.cif 10 'inside box 0 0 0 20 20 20' | check_bad nan_mmcif "line 3: 'nan.cif': atom 1 .*not finite"
    body w.mol2 10 'inside box 0 0 0 20 20 20' | check_bad unknown_extension "line 3: the structure file 'w.mol2' has no atoms \(read as PDB, the input's filetype: its extension is not"
    body w.pdb 10 'inside box 0 0 0 20 20 20' | sed 's/^output out.pdb/output out.gro/' |
        check_bad unknown_output_extension "out.gro: the output's extension '.gro' is not one declash pack writes"
    # An existing output is kept without --overwrite.
    body w.pdb 4 'inside box 0 0 0 20 20 20' > ok.inp
    echo keep > out.pdb
    rc=0
    "$DECLASH" pack ok.inp -q 2> err.txt || rc=$?
    expect_eq "existing output: exit" "$rc" 2
    grep -q "exists already" err.txt || fail "existing output: message $(cat err.txt)"
    expect_eq "existing output kept" "$(cat out.pdb)" keep
    "$DECLASH" pack ok.inp -q --overwrite || fail "--overwrite: exit $?"
    grep -q '^HETATM' out.pdb || fail "--overwrite did not write the packing"
    # Tuning keywords are accepted with a note, never an error.
    sed 's/^tolerance 2.0/tolerance 2.0\nmovefrac 0.05\ndiscale 1.5/' ok.inp > tune.inp
    "$DECLASH" pack tune.inp -o tune.pdb 2> err.txt || fail "tuning keywords: exit $?"
    grep -q "'movefrac' tunes Packmol's optimiser" err.txt || fail "tuning keywords: no note"
    echo "PASS [$CASE]"
    ;;
formats_*)
    # The same packings from PDB structure files, from mmCIF files that gemmi converts them to
    # here (with a _struct_conn row per CONECT bond; one input gzipped) and from xyz files:
    # identical coordinates. The mmCIF output (from either) passes the independent checker, and
    # per atom it holds the PDB output's coordinates, names, elements, chains and residue
    # numbers, and its bonds as _struct_conn rows (tests/cli/pack_formats_check.py: by gemmi's
    # CIF parser, and OpenMM's PDBxFile where atom names are unique within residues).
    need_suite
    need_checker
    [[ $CASE != formats_benzene2 ]] || "$PYTHON" -c 'import importlib.util, sys; sys.exit(importlib.util.find_spec("openmm") is None)' ||
        skip "the check needs python3-simtk (OpenMM)"
    FORMATS="$HERE/pack_formats_check.py"
    CONVERT="$HERE/convert_structures.py"
    # One input per case (each within the suite's time): formats_benzene2 (bonds atom by atom,
    # then the output's format rules), formats_mixture (two structures), formats_solvprotein (a
    # fixed protein: its file's chain; resnumbers 2; gzipped mmCIF), formats_water_box_pbc (_cell).
    for name in ${CASE#formats_}; do
        [[ -f $SUITE/input_files/$name.inp ]] || fail "no suite input $name"
        mkdir -p "$T/$name"
        # solvprotein takes its seed from the clock (seed -1): a fixed one, so runs compare.
        sed 's/^seed -1/seed 5/' "$SUITE/input_files/$name.inp" > "$T/$name/pdb.inp"
        zip=""
        [[ $name == solvprotein ]] && zip=--gzip
        (cd "$SUITE" && "$PYTHON" "$CONVERT" "$T/$name/pdb.inp" . "$T/$name" $zip)
        for from in pdb cif; do
            for to in pdb cif; do
                (cd "$SUITE" && "$DECLASH" pack "$T/$name/$from.inp" -o "$T/$name/$from.$to" -q) ||
                    fail "$name: $from structure files to .$to: exit $?"
            done
        done
        cmp -s <(grep -E '^(ATOM|HETATM)' "$T/$name/pdb.pdb" | cut -c31-54) \
               <(grep -E '^(ATOM|HETATM)' "$T/$name/cif.pdb" | cut -c31-54) ||
            fail "$name: the coordinates from mmCIF structure files differ from those from PDB"
        if [[ $name != mixture ]]; then # (not mixture: within the time)
            for from in pdb xyz; do
                (cd "$SUITE" && "$DECLASH" pack "$T/$name/$from.inp" -o "$T/$name/$from.xyz" -q) ||
                    fail "$name: $from structure files to .xyz: exit $?"
            done
            # (the coordinates: the xyz files name gemmi's elements, the PDB files may have none)
            cmp -s <(tail -n +3 "$T/$name/pdb.xyz" | awk '{print $2, $3, $4}') <(tail -n +3 "$T/$name/xyz.xyz" | awk '{print $2, $3, $4}') ||
                fail "$name: the packing from xyz structure files differs from that from PDB"
        fi
        exact=()
        # unique atom names: bonds atom by atom, and _struct_conn read back as the PDB's CONECT
        # pairs (a PDB's repeated CONECT of a double bond has no _struct_conn row of its own)
        [[ $name == benzene2 ]] && exact=(--exact-bonds --same-conect "$T/$name/pdb.pdb" "$T/$name/cif.pdb")
        for from in pdb cif; do
            (cd "$SUITE" && "$PYTHON" "$CHECKER" "$T/$name/$from.inp" "$T/$name/$from.cif" --coord-slack 0 --check-resnumbers > "$T/$name/check") ||
                { cat "$T/$name/check" >&2; fail "$name: the independent checker rejects the mmCIF from $from structure files"; }
        done
        "$PYTHON" "$FORMATS" "${exact[@]}" "$T/$name/pdb.cif" "$T/$name/pdb.pdb" "$T/$name/cif.cif" "$T/$name/cif.pdb" > "$T/$name/formats" ||
            fail "$name: the mmCIF does not hold the PDB's labels and bonds"
        echo "$name: $(cat "$T/$name/formats")"
    done
    [[ $CASE == formats_benzene2 ]] || { echo "PASS [$CASE]"; exit 0; }
    # An output name without an extension: the format of the input's filetype (Packmol), else
    # of the structure files.
    sed '/^filetype/d' "$T/benzene2/cif.inp" > "$T/benzene2/noft.inp"
    (cd "$SUITE" && "$DECLASH" pack "$T/benzene2/noft.inp" -o "$T/benzene2/noext" -q) || fail "no extension: exit $?"
    head -1 "$T/benzene2/noext" | grep -q '^data_' || fail "no extension, mmCIF structure files: not written as mmCIF"
    sed 's/^filetype pdb/filetype xyz/' "$T/benzene2/cif.inp" > "$T/benzene2/ft.inp"
    (cd "$SUITE" && "$DECLASH" pack "$T/benzene2/ft.inp" -o "$T/benzene2/ft" -q) || fail "filetype xyz: exit $?"
    expect_eq "filetype xyz: the output is xyz" "$(head -1 "$T/benzene2/ft")" 24
    echo "PASS [$CASE]"
    ;;
triclinic)
    # Non-orthogonal cells: 'unitcell a b c alpha beta gamma' and 'pbc dodecahedron D' (inputs
    # written here; the suite's water): exit 0, the independent checker's verdict (its own
    # minimum image over lattice shifts and inside-cell penalty), the cell read back by gemmi
    # from CRYST1 and _cell, the same bytes with 1 and 2 threads, and refusals (exit 2).
    need_suite
    need_checker
    cd "$T"
    cp "$SUITE/structure_files/water.pdb" .
    cell_input() { # NAME CELL_LINE COUNT EXT
        printf 'tolerance 2.0\noutput %s.%s\n%s\nseed 7\nstructure water.pdb\n  number %s\nend structure\n' "$1" "$4" "$2" "$3" > "$1.inp"
    }
    read_cell() { "$PYTHON" -c 'import gemmi, sys; c = gemmi.read_structure(sys.argv[1]).cell; print("%.2f %.2f %.2f %.2f %.2f %.2f" % (c.a, c.b, c.c, c.alpha, c.beta, c.gamma))' "$1"; }
    for ext in pdb cif; do
        cell_input tric_$ext 'unitcell 42 40 38 80 100 75' 1100 $ext
        cell_input dodec_$ext 'pbc dodecahedron 40' 900 $ext
        for name in tric_$ext dodec_$ext; do
            rc=0
            "$DECLASH" pack $name.inp --threads 2 --report $name.json -q || rc=$?
            expect_eq "$name: exit status" "$rc" 0
            expect_eq "$name: report success" "$(json_get $name.json success)" true
            "$PYTHON" "$CHECKER" $name.inp $name.$ext --coord-slack 0 > $name.check ||
                { cat $name.check >&2; fail "$name: the independent checker rejects the output"; }
        done
        expect_eq "tric_$ext: the cell" "$(read_cell tric_$ext.$ext)" "42.00 40.00 38.00 80.00 100.00 75.00"
        expect_eq "dodec_$ext: the cell" "$(read_cell dodec_$ext.$ext)" "40.00 40.00 40.00 60.00 60.00 90.00"
    done
    # The truncated octahedron: 70.53 109.47 70.53.
    cell_input oct 'pbc octahedron 38' 800 pdb
    "$DECLASH" pack oct.inp --threads 2 -q || fail "oct: exit $?"
    "$PYTHON" "$CHECKER" oct.inp oct.pdb --coord-slack 0 > oct.check || { cat oct.check >&2; fail "oct: the independent checker rejects the output"; }
    expect_eq "oct: the cell" "$(read_cell oct.pdb)" "38.00 38.00 38.00 70.53 109.47 70.53"
    # A skewed cell given unreduced: packed in the same lattice's reduced cell (docs/pack.md),
    # which the checker derives by itself.
    cell_input skew 'unitcell 30 34 32 60 128 125' 600 pdb
    "$DECLASH" pack skew.inp --threads 2 -q || fail "skew: exit $?"
    "$PYTHON" "$CHECKER" skew.inp skew.pdb --coord-slack 0 > skew.check || { cat skew.check >&2; fail "skew: the independent checker rejects the output"; }
    # Determinism: OMP_NUM_THREADS 1 and 2 (and --threads) give the same bytes.
    cell_input det 'unitcell 42 40 38 80 100 75' 1100 pdb
    OMP_NUM_THREADS=1 "$DECLASH" pack det.inp -o det1.pdb -q || fail "det 1: exit $?"
    OMP_NUM_THREADS=2 "$DECLASH" pack det.inp -o det2.pdb --threads 2 -q || fail "det 2: exit $?"
    cmp -s det1.pdb det2.pdb || fail "triclinic: 1 and 2 threads differ"
    # declash check --periodic on the packed files against tools/independent_check.py (its own
    # minimum image over the 27 shifted copies of the wrapped atoms), at a tolerance that finds
    # clashes; a file without a cell is refused.
    for f in tric_pdb.pdb dodec_cif.cif oct.pdb; do
        rc=0
        "$DECLASH" check $f --periodic --tolerance 2.6 --report $f.json > /dev/null 2>&1 || rc=$?
        expect_eq "check $f: exit status" "$rc" 1
        "$PYTHON" "$HERE/../../tools/independent_check.py" $f --periodic --tolerance 2.6 > $f.indep
        "$PYTHON" - $f.json $f.indep <<'PY' || fail "check $f: declash check and independent_check.py differ"
import json, sys
a, b = json.load(open(sys.argv[1])), json.load(open(sys.argv[2]))
assert a["clash_pairs"] > 100, a["clash_pairs"]
assert abs(a["clash_pairs"] - b["clash_pairs"]) <= b["near_limit_pairs"], (a["clash_pairs"], b["clash_pairs"])
assert abs(a["min_distance"] - b["min_distance"]) < 1e-3, (a["min_distance"], b["min_distance"])
assert a["clashscore"]["serious_overlaps"] == b["serious_overlaps"]
PY
    done
    rc=0
    "$DECLASH" check water.pdb --periodic 2> nocell.err || rc=$?
    expect_eq "check --periodic without a cell: exit status" "$rc" 2
    grep -q "needs a unit cell in the file" nocell.err || fail "check --periodic without a cell: $(cat nocell.err)"
    # Refusals.
    bad_cell() { # NAME CELL_LINE MESSAGE_REGEX
        cell_input "$1" "$2" 5 pdb
        expect_refused "$1" "$3"
    }
    bad_cell angles 'unitcell 20 20 20 30 30 100' 'line 3: no cell has the angles alpha 30 beta 30 gamma 100'
    bad_cell angle180 'unitcell 20 20 20 90 180 90' 'line 3: the cell angle beta \(180\) must be between 0 and 180'
    bad_cell nan 'unitcell 20 20 nan 90 90 90' "line 3: 'unitcell': 'nan' is not a number"
    bad_cell words 'unitcell 20 20 20 90 90' "line 3: 'unitcell' takes 6 numbers"
    bad_cell length 'pbc octahedron -5' "line 3: the octahedron's image distance \(-5\) must be a positive"
    bad_cell small 'pbc dodecahedron 5' 'smallest width between opposite faces \(3.53.* must be at least twice the largest contact distance'
    bad_cell twice 'unitcell 30 30 30 90 90 90
pbc 30 30 30' 'line 4: the periodic cell is given twice'
    echo "PASS [$CASE]"
    ;;
flexible)
    # Flexible molecules (issue 21 item 4): 500 decanes (tests/data/flexible/make_alkane.py) at
    # 0.83 g/cm3 in a 51.5 A box, turning about their 7 inner C-C bonds. As rigid copies this
    # packing stalls with about 95 molecules in clash (docs/pack.md, measured; not rerun here for
    # time); with the library of torsion conformers it packs. The independent checker verifies
    # the distances and the region, that every rigid piece between rotatable bonds is the file's
    # own (so bond lengths and angles are kept) and that no two atoms three or more bonds apart
    # come closer than 0.75 of their Bondi sum; the shapes must differ (the library is used); the
    # same bytes with 1 and 2 threads; refusals.
    need_checker
    cd "$T"
    cp "$HERE/../data/flexible/decane.pdb" .
    flex_input() { # NAME EXTRA_LINE [COUNT SIDE]
        printf 'tolerance 2.0\noutput %s.pdb\nseed 11\nstructure decane.pdb\n  number %s\n  inside box 0. 0. 0. %s %s %s\n%s\nend structure\n' \
            "$1" "${3:-500}" "${4:-51.5}" "${4:-51.5}" "${4:-51.5}" "$2" > "$1.inp"
    }
    rotatable='  rotatable 2 3 3 4 4 5 5 6 6 7 7 8 8 9'
    flex_input flex "$rotatable"
    rc=0
    "$DECLASH" pack flex.inp --report flex.json > flex.log 2>&1 || rc=$?
    expect_eq "flex: exit status" "$rc" 0
    expect_eq "flex: report success" "$(json_get flex.json success)" true
    grep -q "100 torsion conformers about 7 rotatable bonds (31 bonds from CONECT" flex.log || fail "flex: no library note: $(grep note flex.log)"
    "$PYTHON" "$CHECKER" flex.inp flex.pdb --json > flex.check || { cat flex.check >&2; fail "flex: the independent checker rejects the output"; }
    "$PYTHON" - flex.check flex.pdb decane.pdb <<'PY' || fail "flex: the checker's measures"
import json, sys
import numpy as np
import gemmi
r = json.load(open(sys.argv[1]))
f = r["flexible"][0]
assert r["passed"] and f["rotatable"] == 7 and f["fragments"] == 8 and f["bonds"] == 31, r
assert f["internal_contacts"] == 0 and f["max_piece_rmsd"] < 0.002, f
# The end-to-end C1-C10 distance of the file's all-trans chain is 11.6 A; conformers with gauche
# bonds are shorter, so the packing must hold many lengths.
def ends(path):
    s = gemmi.read_structure(path)
    atoms = [a for r in s[0][0] for a in r]
    c1 = np.array([[a.pos.x, a.pos.y, a.pos.z] for a in atoms if a.name == "C1"])
    c10 = np.array([[a.pos.x, a.pos.y, a.pos.z] for a in atoms if a.name == "C10"])
    return np.linalg.norm(c1 - c10, axis=1)
trans = ends(sys.argv[3])[0]
d = ends(sys.argv[2])
assert len(d) == 500
folded = int((d < trans - 0.5).sum())
assert folded > 250, (trans, folded)
print(f"C1-C10: file {trans:.2f} A; {folded} of 500 molecules folded; min {d.min():.2f} A")
PY
    # Determinism, on 150 of them at the same density.
    flex_input det "$rotatable" 150 34.5
    OMP_NUM_THREADS=1 "$DECLASH" pack det.inp -o det1.pdb --threads 1 -q || fail "det 1 thread: exit $?"
    OMP_NUM_THREADS=2 "$DECLASH" pack det.inp -o det2.pdb --threads 2 -q || fail "det 2 threads: exit $?"
    cmp -s det1.pdb det2.pdb || fail "flexible: 1 and 2 threads differ"
    # The checker rejects the flexible packing judged as rigid copies (the check can fail).
    flex_input rigidjudge ''
    rc=0
    "$PYTHON" "$CHECKER" rigidjudge.inp flex.pdb > rigidjudge.check || rc=$?
    expect_eq "rigid judge of the flexible packing: exit status" "$rc" 1
    grep -q "rigidity: max RMSD" rigidjudge.check || fail "rigid judge: $(cat rigidjudge.check)"
    # Refusals: exit 2, a message with the line, nothing written.
    bad_flex() { # NAME EXTRA_LINE MESSAGE_REGEX
        flex_input "$1" "$2"
        sed -i 's/number 500/number 5/' "$1.inp"
        expect_refused "$1" "$3"
    }
    bad_flex notbond '  rotatable 2 4' "line 7: 'decane.pdb': rotatable bond 2-4: these atoms are not bonded"
    bad_flex range '  rotatable 2 99' "line 7: 'decane.pdb': rotatable bond 2-99: the molecule has 32 atoms"
    bad_flex odd '  rotatable 2 3 4' 'line 7: rotatable I J \[I J ...\]: pairs of bonded atoms'
    bad_flex twice '  rotatable 2 3 3 2' 'rotatable bond 3-2 is named twice'
    bad_flex fragment '  fragment 10' "'fragment' \(Packmol.jl's polymers of fragments\) is not supported"
    bad_flex rotation '  rotatable 2 3
  constrain_rotation x 0 20' "'rotatable' and 'constrain_rotation' cannot be combined"
    bad_flex conformers '  conformers 0' "'conformers' must be 1 to 10000"
    echo "PASS [$CASE]"
    ;;
surface)
    # inside|outside surface FILE [offset] with closed meshes written here (tests/cli/
    # surface_meshes.py): an icosphere of radius 18 (inscribed in the sphere: inside the mesh is
    # inside the analytic sphere) as OBJ, binary PLY and binary STL, and a cube as ASCII STL,
    # with an offset and in an atoms block. Each packing: exit 0, the report's success, the
    # independent checker (its own mesh readers, brute-force distance, winding-number side) and
    # the analytic shape; the same bytes with 1 and 2 threads; bad meshes refused (exit 2). (That
    # the checker fails a packing outside its surface: tools/test_pack_check.py.)
    need_suite
    need_checker
    cd "$T"
    cp "$SUITE/structure_files/water.pdb" .
    MESH="$HERE/surface_meshes.py"
    "$PYTHON" "$MESH" sphere 18 sphere.obj --subdivisions 2
    "$PYTHON" "$MESH" sphere 18 sphere.ply.bin --subdivisions 2
    "$PYTHON" "$MESH" sphere 18 sphere.stl.bin --subdivisions 2
    "$PYTHON" "$MESH" cube 12 cube.stl
    "$PYTHON" "$MESH" open_sphere 18 open.obj --subdivisions 2
    mkdir -p meshes && mv sphere.ply meshes/ # found in the input's folder, as structure files are
    outputs=()
    for mesh in sphere.obj meshes/sphere.ply sphere.stl; do
        name=in_$(basename "$mesh" | tr . _)
        printf 'tolerance 2.0\nseed 3\noutput %s.pdb\nstructure water.pdb\n  number 400\n  inside surface %s\nend structure\n' "$name" "$(basename "$mesh")" > "$name.inp"
        [[ $mesh == meshes/* ]] && mv "$name.inp" meshes/ && name=meshes/$name
        rc=0
        "$DECLASH" pack "$name.inp" -o "$name.pdb" --threads 1 --report "$name.json" -q || rc=$?
        expect_eq "$name: exit status" "$rc" 0
        [[ $mesh == *.stl ]] && expect_eq "$name: report success" "$(json_get "$name.json" success)" true
        # The checker's own readers of OBJ and PLY (its STL reader: the cube below).
        [[ $mesh == *.stl ]] || "$PYTHON" "$CHECKER" "$name.inp" "$name.pdb" > "$name.check" ||
            { cat "$name.check" >&2; fail "$name: the independent checker rejects the output"; }
        outputs+=("$name.pdb")
    done
    # Determinism: 2 threads give the bytes of 1.
    "$DECLASH" pack in_sphere_obj.inp -o two.pdb --threads 2 -q || fail "2 threads: exit $?"
    cmp -s in_sphere_obj.pdb two.pdb || fail "surface: 1 and 2 threads differ"
    # Outside a cube (ASCII STL) by 1 A, the oxygens (atom 3, an atoms block) by 2.5 A, in a box.
    cat > out_cube.inp <<'INP'
tolerance 2.0
seed 5
output out_cube.pdb
structure water.pdb
  number 130
  inside box -10 -10 -10 10 10 10
  outside surface cube.stl 1.0
  atoms 3
    outside surface cube.stl 2.5
  end atoms
end structure
INP
    rc=0
    "$DECLASH" pack out_cube.inp -q || rc=$?
    expect_eq "out_cube: exit status" "$rc" 0
    "$PYTHON" "$CHECKER" out_cube.inp out_cube.pdb > out_cube.check ||
        { cat out_cube.check >&2; fail "out_cube: the independent checker rejects the output"; }
    # The analytic shapes: inside, every atom within radius 18 (+ the PDB's rounding); outside,
    # every atom at least 1 A from the cube [-6, 6]^3, every oxygen 2.5 A.
    "$PYTHON" - out_cube.pdb "${outputs[@]}" <<'PY' || fail "an atom beyond its analytic surface (see above)"
import gemmi, sys, numpy as np
for f in sys.argv[2:]:
    s = gemmi.read_structure(f)
    r = np.array([np.linalg.norm([a.pos.x, a.pos.y, a.pos.z]) for res in s[0][0] for a in res])
    assert len(r) == 1200 and r.max() <= 18.0005, (f, len(r), r.max())
    assert r.max() > 16.5, (f, "no atom near the surface", r.max())
s = gemmi.read_structure(sys.argv[1])
atoms = [(a.name, np.array([a.pos.x, a.pos.y, a.pos.z])) for r in s[0][0] for a in r]
def box_distance(x):
    q = np.abs(x) - 6.0
    out = np.linalg.norm(np.maximum(q, 0.0))
    return out if out > 0 else q.max()
d = np.array([box_distance(x) for _, x in atoms])
o = np.array([box_distance(x) for n, x in atoms if n == "O"])
assert len(atoms) == 390 and len(o) == 130, (len(atoms), len(o))
assert d.min() >= 1.0 - 5e-4, d.min()
assert o.min() >= 2.5 - 5e-4, o.min()
assert (o < 2.7).sum() > 5, "no oxygen near its level: the test would not see it crossed"
PY
    # Bad meshes: exit 2, the line and the reason, nothing written.
    printf 'ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n' > flat.ply
    printf '1 2 3 0 0 1\n' > points.dat
    bad_mesh() { # NAME SURFACE_WORDS MESSAGE_REGEX
        printf 'tolerance 2.0\noutput %s.pdb\nstructure water.pdb\n  number 5\n  inside box 0 0 0 20 20 20\n  %s\nend structure\n' "$1" "$2" > "$1.inp"
        expect_refused "$1" "$3"
    }
    bad_mesh open 'inside surface open.obj' "line 6: surface 'open.obj': the mesh is not closed: 3 edges border only one triangle"
    bad_mesh flat 'outside surface flat.ply' "line 6: surface 'flat.ply': the mesh is not closed"
    bad_mesh missing 'inside surface nowhere.stl' "line 6: the surface file 'nowhere.stl' does not exist"
    bad_mesh points 'inside surface points.dat' "line 6: surface 'points.dat': .*OBJ, PLY or STL.*point files\) are not supported"
    bad_mesh noword 'inside surface' "line 6: 'inside' is incomplete; usage: inside\|outside surface FILE \[offset\]"
    bad_mesh offset 'inside surface sphere.obj x' "line 6: 'inside': 'x' is not a number"
    bad_mesh within 'within surface sphere.obj 2.0' "line 6: 'within surface' .* is not supported by declash"
    echo "PASS [$CASE]"
    ;;
lipid_layers)
    # Rigid all-atom lipids with head and tail rules (issue 19 items 2 and 4): 64 + 64 copies of
    # one compact POPC (residue 69 of Debian's equilibrated POPC.pdb patch) in a 64 x 64 A
    # bilayer, 64 A^2 per lipid, the P atom over z = 17 and the tail ends below z = 2 (the
    # other leaflet mirrored), the tail rules overlapping in a band of 4 A: once in a closed box,
    # once periodic. Debian's Packmol 20.14 left the closed box at a 3.9 A distance violation
    # after its 900 s limit (docs/benchmarks.md); before the layers and the axis trials
    # declash needed 2,560 iterations for the box and did not pack the periodic one. The
    # independent checker judges the outputs; 1 and 2 threads give the same bytes.
    need_checker
    POPC=/usr/lib/python3/dist-packages/openmm/app/data/POPC.pdb
    [[ -f $POPC ]] || skip "OpenMM's POPC.pdb (python3-simtk) is absent"
    cd "$T"
    "$PYTHON" - "$POPC" <<'PY'
import sys
lines = [l for l in open(sys.argv[1]) if l.startswith(("ATOM", "HETATM")) and l[17:20] == "POP"]
residues = []
for l in lines:
    if not residues or residues[-1] != l[22:26]:
        residues.append(l[22:26])
with open("popc.pdb", "w") as out:
    for i, l in enumerate(l for l in lines if l[22:26] == residues[68]):
        out.write(l[:6] + "%5d" % (i + 1) + l[11:])
    out.write("END\n")
PY
    layers_input() { # NAME REGION_LINE [PBC_LINE]
        printf 'tolerance 2.0\nfiletype pdb\noutput %s.pdb\n%s\n' "$1" "${3:-}" > "$1.inp"
        printf 'structure popc.pdb\n  number 64\n%s\n  atoms 20\n    over plane 0. 0. 1. 17.\n  end atoms\n  atoms 88 131\n    below plane 0. 0. 1. 2.\n  end atoms\nend structure\n' "$2" >> "$1.inp"
        printf 'structure popc.pdb\n  number 64\n%s\n  atoms 20\n    below plane 0. 0. 1. -17.\n  end atoms\n  atoms 88 131\n    over plane 0. 0. 1. -2.\n  end atoms\nend structure\n' "$2" >> "$1.inp"
    }
    layers_input closed '  inside box 0. 0. -40. 64. 64. 40.'
    layers_input periodic '' 'pbc 0. 0. -40. 64. 64. 40.'
    for name in closed periodic; do
        rc=0
        "$DECLASH" pack "$name.inp" --report "$name.json" -q --threads 2 || rc=$?
        expect_eq "$name: exit status" "$rc" 0
        expect_eq "$name: report success" "$(json_get "$name.json" success)" true
        "$PYTHON" "$CHECKER" "$name.inp" "$name.pdb" > "$name.check" || { cat "$name.check" >&2; fail "$name: the independent checker rejects the output"; }
        "$DECLASH" pack "$name.inp" -o "$name.1.pdb" -q --threads 1 || fail "$name, 1 thread: exit $?"
        cmp -s "$name.pdb" "$name.1.pdb" || fail "$name: 1 and 2 threads differ"
        echo "$name: $(json_get "$name.json" iterations) iterations"
    done
    echo "PASS [$CASE]"
    ;;
*)
    echo "unknown case: $CASE" >&2
    exit 2
    ;;
esac
