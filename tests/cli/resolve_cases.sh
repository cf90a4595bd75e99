# End-to-end cases of per-element radii in `declash check` and of `declash resolve`; sourced by
# cli_test.sh (its helpers, $DECLASH, $CHECKER, $PYTHON and the case directory $T).
DATA="$HERE/../../../shared/data"
BPTI="$DATA/openmm_bpti.pdb"
LYSOZYME="$DATA/openmm_lysozyme-implicit.pdb"

# compare_with_checker FILE ARGS...: `declash check FILE ARGS` and the independent checker agree
# on the clash count, the number of bodies, the minimum distance and the worst overlap.
compare_with_checker() {
    local file=$1 rc
    shift
    run_rc rc "$DECLASH" check "$file" "$@" --report "$T/c.json" --overwrite
    [[ $rc -eq 0 || $rc -eq 1 ]] || fail "check $file $* exited $rc: $(cat err.txt)"
    "$PYTHON" "$CHECKER" "$file" "$@" >ind.json || fail "independent checker exited $? on $file $*"
    "$PYTHON" - "$T/c.json" ind.json "$rc" "$file $*" <<'PY' || fail "check and checker disagree on $file $*"
import json, sys
ours, theirs = json.load(open(sys.argv[1])), json.load(open(sys.argv[2]))
rc, what = int(sys.argv[3]), sys.argv[4]
problems = []
if abs(ours["clash_pairs"] - theirs["clash_pairs"]) > theirs["near_limit_pairs"]:
    problems.append(f"clash_pairs {ours['clash_pairs']} vs {theirs['clash_pairs']} "
                    f"({theirs['near_limit_pairs']} pairs at the limit)")
if ours["molecules"] != theirs["bodies"]:
    problems.append(f"bodies {ours['molecules']} vs {theirs['bodies']}")
if (ours["min_distance"] is None) != (theirs["min_distance"] is None) or (
        ours["min_distance"] is not None and abs(ours["min_distance"] - theirs["min_distance"]) > 1e-3):
    problems.append(f"min_distance {ours['min_distance']} vs {theirs['min_distance']}")
worst = ours["closest_pairs"][0]["overlap"] if ours["closest_pairs"] else None
if (worst is None) != (theirs["max_overlap"] is None) or (
        worst is not None and abs(worst - theirs["max_overlap"]) > 1e-3):
    problems.append(f"worst overlap {worst} vs {theirs['max_overlap']}")
if rc != (1 if ours["clash_pairs"] else 0):
    problems.append(f"exit code {rc} with {ours['clash_pairs']} clashes")
if problems:
    print(what + ": " + "; ".join(problems), file=sys.stderr)
    sys.exit(1)
print(f"ok: {what}: {ours['clash_pairs']} clashes in {ours['molecules']} bodies, "
      f"worst overlap {worst}")
PY
}

# check_vdw_radii: with per-element van der Waals radii (several scales and tolerances, residue
# and chain bodies), `declash check` counts exactly the clashes the independent checker counts,
# on real proteins with hydrogens (BPTI; lysozyme has no element column) and the POPC patch.
case_check_vdw_radii() {
    need_checker
    local files=() f
    [[ -r $BPTI ]] && files+=("$BPTI")
    [[ -r $LYSOZYME ]] && files+=("$LYSOZYME")
    have_popc && files+=("$POPC")
    [[ ${#files[@]} -gt 0 ]] || skip "none of $BPTI, $LYSOZYME, $POPC is present"
    for f in "${files[@]}"; do
        compare_with_checker "$f" --radii vdw
        compare_with_checker "$f" --radii vdw --rigid chain
        compare_with_checker "$f" --radii vdw --radius-scale 0.8 --tolerance 0
        compare_with_checker "$f" --radii vdw --radius-scale 1.2 --tolerance 0.6
        compare_with_checker "$f" --tolerance 1.5 --rigid chain
    done
    no_stray_files
}

# ---- declash resolve -----------------------------------------------------------------------

MAKE_COPIES="$HERE/make_crowded_copies.py"
COMPARE="$HERE/compare_structures.py"

need_bpti() { [[ -r $BPTI ]] || skip "$BPTI is absent (../shared/data)"; }

# resolve_clean FILE ARGS...: after `declash resolve`, FILE is clash-free by `declash check` and
# by the independent checker, with the same --radii/--rigid arguments ARGS.
resolve_clean() {
    local file=$1 rc
    shift
    run_rc rc "$DECLASH" check "$file" "$@" --report "$T/after.json" --overwrite
    expect_eq "declash check on $file: exit" "$rc" 0
    expect_eq "declash check on $file: clash_pairs" "$(json_get "$T/after.json" clash_pairs)" 0
    "$PYTHON" "$CHECKER" "$file" "$@" >ind_after.json || fail "independent checker exited $? on $file"
    expect_eq "independent checker on $file: clash_pairs" "$(json_get ind_after.json clash_pairs)" 0
}

# resolve_crowded_bpti: 8 copies of BPTI (hydrogens included) on a 2x2x2 lattice of 24 Å, closer
# than they fit (the protein is 24 x 31 x 42 Å), randomly turned. `declash resolve --rigid chain`
# makes it clash-free by vdW radii (checked by `declash check` and the independent checker),
# every copy within a few Å of its input pose, nothing but coordinates changed; the same for an
# mmCIF input with a unit cell written as .cif.gz, with chain A fixed; 1 and 2 threads agree.
case_resolve_crowded_bpti() {
    need_bpti
    need_checker
    "$PYTHON" "$MAKE_COPIES" "$BPTI" crowded.pdb --copies 8 --spacing 24 --seed 1 ||
        fail "could not write crowded.pdb"
    "$PYTHON" "$CHECKER" crowded.pdb --radii vdw --rigid chain >ind_before.json
    expect_py "the crowded copies clash (> 500 pairs)" 'int(a[0]) > 500' "$(json_get ind_before.json clash_pairs)"
    local rc
    run_rc rc "$DECLASH" resolve crowded.pdb -o resolved.pdb --rigid chain --report r.json --threads 2
    expect_eq "resolve exit (stderr: $(tail -n 3 err.txt))" "$rc" 0
    expect_eq "report clash_free" "$(json_get r.json clash_free)" true
    expect_iteration_log r.json
    expect_log_progress err.txt "$(json_get r.json seconds)"
    expect_eq "report clashes_before.pairs = independent count" \
        "$("$PYTHON" -c 'import json,sys; print(json.load(open(sys.argv[1]))["clashes_before"]["pairs"])' r.json)" \
        "$(json_get ind_before.json clash_pairs)"
    resolve_clean resolved.pdb --radii vdw --rigid chain
    # Every copy within a few Å of its pose: centroid displacement < 8 Å, no atom moved > 12 Å.
    "$PYTHON" - r.json <<'PY' || fail "bodies moved too far"
import json, sys
r = json.load(open(sys.argv[1]))
assert r["displacement"]["max"] < 8.0, r["displacement"]
assert r["max_atom_shift"] < 12.0, r["max_atom_shift"]
assert len(r["per_body"]) == 8 and all(b["displacement"] > 0 for b in r["per_body"])
print("ok: displacement", r["displacement"], "rotation", r["rotation_degrees"],
      "iterations", r["iterations"])
PY
    "$PYTHON" "$COMPARE" crowded.pdb resolved.pdb >cmp.json || fail "resolved.pdb differs beyond coordinates"
    # PDB to PDB is edited as text: every byte outside the coordinate columns 31-54 is kept.
    cmp <(cut -c1-30,55- crowded.pdb) <(cut -c1-30,55- resolved.pdb) ||
        fail "resolved.pdb differs from crowded.pdb outside the coordinate columns"
    echo "ok: only coordinates changed: $(cat cmp.json)"
    # Determinism: 1 thread writes the same file as 2.
    "$DECLASH" resolve crowded.pdb -o resolved1.pdb --rigid chain --threads 1 -q >/dev/null ||
        fail "resolve --threads 1 exited $?"
    cmp resolved.pdb resolved1.pdb || fail "--threads 1 and --threads 2 outputs differ"

    # mmCIF with a unit cell, chain A fixed, written gzipped; also converted to PDB.
    "$PYTHON" "$MAKE_COPIES" "$BPTI" crowded.cif --copies 8 --spacing 24 --seed 2 --cell ||
        fail "could not write crowded.cif"
    run_rc rc "$DECLASH" resolve crowded.cif -o resolved.cif.gz --rigid chain --fixed A --report r2.json
    expect_eq "resolve (mmCIF, --fixed A) exit (stderr: $(tail -n 3 err.txt))" "$rc" 0
    grep -qi 'unit cell' err.txt || fail "no note about the unit cell: $(cat err.txt)"
    expect_eq "report fixed_bodies" "$(json_get r2.json fixed_bodies)" 1
    resolve_clean resolved.cif.gz --radii vdw --rigid chain
    "$PYTHON" "$COMPARE" crowded.cif resolved.cif.gz --unchanged-chains A >cmp2.json ||
        fail "resolved.cif.gz differs beyond coordinates (or chain A moved)"
    echo "ok: mmCIF categories kept, chain A unmoved: $(cat cmp2.json)"
    run_rc rc "$DECLASH" resolve crowded.cif -o converted.pdb --rigid chain -q
    expect_eq "resolve mmCIF -> PDB exit" "$rc" 0
    "$PYTHON" "$COMPARE" crowded.cif converted.pdb >/dev/null || fail "converted.pdb differs beyond coordinates"
    no_stray_files
}

# resolve_remove_unresolved: --remove-unresolved after a run cut short. (a) 8 crowded BPTI copies,
# 3 iterations: the copies still in clash are removed, the rest is clash-free by `declash check`
# and the independent checker, the report's "removed" names exactly the chains gone, the atom
# count drops by theirs; PDB -> PDB (text), mmCIF -> mmCIF (rows left out) and PDB -> mmCIF
# (gemmi) alike. (b) BPTI with 3 waters buried in it and 1 far away (a chain each), CONECT records
# for the waters, chain A fixed, no iteration: the buried waters go, with their CONECT records; the far
# water and the disulfide CONECTs stay, every CONECT serial names an atom written. Without the
# flag the same run exits 1 with every atom written.
case_resolve_remove_unresolved() {
    need_bpti
    need_checker
    "$PYTHON" "$MAKE_COPIES" "$BPTI" crowded.pdb --copies 8 --spacing 24 --seed 1 || fail "could not write crowded.pdb"
    "$PYTHON" "$MAKE_COPIES" "$BPTI" crowded.cif --copies 8 --spacing 24 --seed 1 || fail "could not write crowded.cif"
    local rc in out
    for pair in crowded.pdb:kept.pdb crowded.cif:kept.cif crowded.pdb:converted.cif; do
        in=${pair%%:*} out=${pair##*:}
        run_rc rc "$DECLASH" resolve "$in" -o "$out" --rigid chain --max-iterations 3 --remove-unresolved --report "$out.json"
        expect_eq "$in -> $out: exit (stderr: $(tail -n 3 err.txt))" "$rc" 0
        grep -q "remove-unresolved: removed" err.txt || fail "$out: no note of the removal: $(cat err.txt)"
        resolve_clean "$out" --radii vdw --rigid chain
        "$PYTHON" - "$in" "$out" "$out.json" <<'PY' || fail "$out: the removed chains do not match the report"
import json, sys, gemmi
before, after, r = gemmi.read_structure(sys.argv[1]), gemmi.read_structure(sys.argv[2]), json.load(open(sys.argv[3]))
chains = lambda st: {c.name: c.count_atom_sites() for c in st[0]}
b, a = chains(before), chains(after)
gone = sorted(set(b) - set(a))
listed = sorted(x["chain"] for x in r["removed"])
assert gone and gone == listed, (gone, listed)
assert all(a[c] == b[c] for c in a), "a kept chain lost atoms"
assert r["removed_atoms"] == sum(b[c] for c in gone) == before[0].count_atom_sites() - after[0].count_atom_sites()
assert r["clash_free"] is True
print("ok: removed chains", gone, "of", len(b))
PY
    done
    run_rc rc "$DECLASH" resolve crowded.pdb -o unflagged.pdb --rigid chain --max-iterations 3
    expect_eq "without --remove-unresolved: exit" "$rc" 1
    expect_eq "without --remove-unresolved: atoms" "$(grep -c '^ATOM\|^HETATM' unflagged.pdb)" "$(grep -c '^ATOM\|^HETATM' crowded.pdb)"
    # (b) buried waters and CONECT records
    "$PYTHON" - "$BPTI" waters.pdb <<'PY' || fail "could not write waters.pdb"
import sys
lines = [l for l in open(sys.argv[1]) if not l.startswith(("END", "CONECT"))]
conect = [l for l in open(sys.argv[1]) if l.startswith("CONECT")]
ca = [l for l in lines if l.startswith("ATOM") and l[12:16] == " CA " and int(l[22:26]) in (10, 30, 45)]
serial, out, bonds = 900, [], []
spots = [(float(l[30:38]) + 0.3, float(l[38:46]), float(l[46:54])) for l in ca] + [(80.0, 80.0, 80.0)]
for k, (x, y, z) in enumerate(spots):
    ids = []
    for name, dx, dy, el in ((" OW ", 0, 0, "O"), (" HW1", 0.96, 0, "H"), (" HW2", -0.24, 0.93, "H")):
        out.append("HETATM%5d %s HOH %s%4d    %8.3f%8.3f%8.3f  1.00  0.00          %2s\n" % (serial, name, "WXYZ"[k], k + 1, x + dx, y + dy, z, el))
        ids.append(serial)
        serial += 1
    bonds.append("CONECT%5d%5d%5d\n" % tuple(ids))
    bonds.append("CONECT%5d%5d\n" % (ids[1], ids[0]))
open(sys.argv[2], "w").writelines(lines + out + ["TER\n"] + conect + bonds + ["END\n"])
PY
    run_rc rc "$DECLASH" resolve waters.pdb -o dry.pdb --rigid chain --fixed A --max-iterations 0 --remove-unresolved --report dry.json
    expect_eq "waters: exit (stderr: $(tail -n 3 err.txt))" "$rc" 0
    "$PYTHON" "$CHECKER" dry.pdb --radii vdw --rigid chain >dry_ind.json || fail "independent checker exited $? on dry.pdb"
    expect_eq "waters: independent clash pairs (chain bodies)" "$(json_get dry_ind.json clash_pairs)" 0
    "$PYTHON" - waters.pdb dry.pdb dry.json <<'PY' || fail "waters: wrong atoms or CONECT records"
import json, sys
def read(p):
    atoms = {int(l[6:11]): l for l in open(p) if l.startswith(("ATOM", "HETATM"))}
    conect = [[int(l[c:c + 5]) for c in range(6, 31, 5) if l[c:c + 5].strip()] for l in open(p) if l.startswith("CONECT")]
    return atoms, conect
a0, c0 = read(sys.argv[1])
a1, c1 = read(sys.argv[2])
r = json.load(open(sys.argv[3]))
waters = lambda atoms: sorted({int(l[22:26]) for l in atoms.values() if l[17:20] == "HOH"})
assert waters(a0) == [1, 2, 3, 4] and waters(a1) == [4], waters(a1)
assert sorted(int(x["first"]) for x in r["removed"]) == [1, 2, 3] and r["removed_atoms"] == 9, r["removed"]
assert len(a1) == len(a0) - 9
assert all(s in a1 for rec in c1 for s in rec), "a CONECT names an atom not written"
kept = [rec for rec in c0 if all(s in a1 for s in rec)]
assert c1 == kept, (c1, kept)  # the disulfides and the far water's, in their order
assert len(c1) == 6 + 2
print("ok: buried waters removed with their CONECT records;", len(c1), "CONECT records kept")
PY
    no_stray_files
}

# A small molecule of 6 atoms (residue LIG): name, element, x, y, z.
LIG_ATOMS='C1 C 0.000 0.000 0.000
C2 C 1.520 0.000 0.000
O1 O 2.100 1.200 0.000
N1 N -0.600 -1.300 0.300
H1 H -0.400 0.600 0.800
H2 H 1.900 -0.600 -0.800'

# a + b with 3 decimals (awk: part of every Debian system, unlike bc).
add() { awk -v a="$1" -v b="$2" 'BEGIN { printf "%.3f", a + b }'; }

# The molecule as PDB records, shifted: write_lig CHAIN SEQ DX DY DZ
write_lig() {
    local chain=$1 seq=$2 dx=$3 dy=$4 dz=$5 k=0 name el x y z
    while read -r name el x y z; do
        k=$((k + 1))
        printf 'HETATM%5d  %-3s LIG %s%4d    %8.3f%8.3f%8.3f  1.00 20.00          %2s\n' \
            $(( (seq - 1) * 6 + k )) "$name" "$chain" "$seq" \
            "$(add "$x" "$dx")" "$(add "$y" "$dy")" "$(add "$z" "$dz")" "$el"
    done <<<"$LIG_ATOMS"
}

# mmCIF _atom_site of LIG residues: write_lig_cif FILE then lines "CHAIN SEQ DX DY DZ".
write_lig_cif() {
    local file=$1 id=0 chain seq dx dy dz name el x y z
    {
        printf 'data_test\n_cell.length_a 5\n_cell.length_b 5\n_cell.length_c 5\n'
        printf '_cell.angle_alpha 90\n_cell.angle_beta 90\n_cell.angle_gamma 90\n'
        printf 'loop_\n'
        for c in group_PDB id type_symbol label_atom_id label_alt_id label_comp_id label_asym_id \
                 label_seq_id Cartn_x Cartn_y Cartn_z occupancy B_iso_or_equiv auth_seq_id \
                 auth_asym_id pdbx_PDB_model_num; do printf '_atom_site.%s\n' "$c"; done
        while read -r chain seq dx dy dz; do
            while read -r name el x y z; do
                id=$((id + 1))
                printf 'HETATM %d %s %s . LIG %s . %.3f %.3f %.3f 1 20 %d %s 1\n' "$id" "$el" "$name" \
                    "$chain" "$(add "$x" "$dx")" "$(add "$y" "$dy")" "$(add "$z" "$dz")" "$seq" "$chain"
            done <<<"$LIG_ATOMS"
        done
    } >"$file"
}

# resolve_bad_input: degenerate and bad inputs of `declash resolve`: each either works and
# says what it chose, or exits 2 with a message and writes nothing.
case_resolve_bad_input() {
    need_checker
    local rc
    # Two identical molecules at exactly the same place (distance zero) are still separated.
    { echo 'REMARK  99 TWO IDENTICAL MOLECULES'; write_lig A 1 0 0 0; write_lig A 2 0 0 0
      echo 'CONECT    1    2'; echo END; } >twins.pdb
    run_rc rc "$DECLASH" resolve twins.pdb -o twins_out.pdb --report tw.json
    expect_eq "identical molecules at one place: exit (stderr: $(tail -n 2 err.txt))" "$rc" 0
    expect_py "identical molecules: the input clashes" 'int(a[0]) > 0' \
        "$("$PYTHON" -c 'import json,sys; print(json.load(open(sys.argv[1]))["clashes_before"]["pairs"])' tw.json)"
    resolve_clean twins_out.pdb --radii vdw
    "$PYTHON" "$COMPARE" twins.pdb twins_out.pdb >/dev/null || fail "twins_out.pdb differs beyond coordinates"
    cmp <(cut -c1-30,55- twins.pdb) <(cut -c1-30,55- twins_out.pdb) ||
        fail "twins_out.pdb lost records (REMARK, CONECT) or changed columns other than coordinates"
    echo "ok: identical molecules at one place separated"

    # Three copies on top of each other, plus a distant molecule that must not move at all.
    { write_lig A 1 0 0 0; write_lig A 2 0 0 0; write_lig B 1 0 0 0; write_lig C 1 40 0 0; echo END; } >stack.pdb
    run_rc rc "$DECLASH" resolve stack.pdb -o stack_out.pdb
    expect_eq "three coincident molecules: exit" "$rc" 0
    resolve_clean stack_out.pdb --radii vdw
    "$PYTHON" "$COMPARE" stack.pdb stack_out.pdb --unchanged-chains C >/dev/null ||
        fail "the distant molecule moved (or records changed)"

    # Coordinates of 1e6 Å (mmCIF; PDB cannot hold them): resolved, precise to the file's
    # 0.001 Å (the solver works relative to the centre of the atoms); refused as PDB.
    printf 'A 1 1000000 1000000 1000000\nA 2 1000000.5 1000000 1000000\nB 1 1000000 1000001 1000000\nB 2 1000000.3 1000000.2 1000000\n' |
        write_lig_cif far.cif
    run_rc rc "$DECLASH" resolve far.cif -o far_out.cif
    expect_eq "coordinates of 1e6 Å: exit (stderr: $(tail -n 2 err.txt))" "$rc" 0
    resolve_clean far_out.cif --radii vdw
    "$PYTHON" "$COMPARE" far.cif far_out.cif >/dev/null || fail "far_out.cif differs beyond coordinates"
    expect_refused "1e6 Å written as PDB" "$T/far_out.pdb" 'PDB format|fit' \
        "$DECLASH" resolve far.cif -o "$T/far_out.pdb"
    expect_eq "1e6 Å as PDB: exit" "$LAST_RC" 2

    # A body larger than the whole (5 Å) unit cell: resolved without periodic images, said so.
    printf 'A 1 0 0 0\nA 2 0.5 0.5 0\nA 3 1 0 0.5\n' | write_lig_cif small_cell.cif
    run_rc rc "$DECLASH" resolve small_cell.cif -o small_cell_out.cif --rigid residue
    expect_eq "body larger than the cell: exit" "$rc" 0
    grep -qi 'periodic' err.txt || fail "no note about periodic images: $(cat err.txt)"
    resolve_clean small_cell_out.cif --radii vdw

    # No hydrogens: works, and says so.
    if [[ -r $BPTI ]]; then
        "$PYTHON" "$MAKE_COPIES" "$BPTI" noh.pdb --copies 2 --spacing 20 --seed 3 --no-hydrogens
        run_rc rc "$DECLASH" resolve noh.pdb -o noh_out.pdb --rigid chain
        expect_eq "no hydrogens: exit" "$rc" 0
        grep -qi 'no hydrogen' err.txt || fail "no note about missing hydrogens: $(cat err.txt)"
        resolve_clean noh_out.pdb --radii vdw --rigid chain
    fi

    # Every body fixed: nothing moves, the clashes stay (exit 1), said so; the file is written.
    run_rc rc "$DECLASH" resolve twins.pdb -o all_fixed.pdb --fixed A
    expect_eq "all bodies fixed: exit" "$rc" 1
    grep -qi 'every body is fixed' err.txt || fail "no note that every body is fixed: $(cat err.txt)"
    "$PYTHON" "$COMPARE" twins.pdb all_fixed.pdb >fx.json || fail "all_fixed.pdb differs beyond coordinates"
    expect_eq "all fixed: moved atoms" "$(json_get fx.json moved_atoms)" 0
    # Two fixed chains clashing with each other: reported apart; the free chain still resolves.
    { write_lig A 1 0 0 0; write_lig B 1 0.2 0 0; write_lig C 1 0.4 0.3 0; echo END; } >fixed2.pdb
    run_rc rc "$DECLASH" resolve fixed2.pdb -o fixed2_out.pdb --fixed A,B --report f2.json
    expect_eq "two clashing fixed bodies: exit" "$rc" 1
    expect_eq "clashes between fixed bodies" "$(json_get f2.json clash_pairs_between_fixed_bodies)" \
        "$("$PYTHON" -c 'import json,sys; print(json.load(open(sys.argv[1]))["clashes_after"]["pairs"])' f2.json)"
    "$PYTHON" "$COMPARE" fixed2.pdb fixed2_out.pdb --unchanged-chains A,B >/dev/null || fail "a fixed chain moved"

    # --fixed naming nothing that exists; malformed --fixed.
    expect_refused "--fixed Z (no such chain)" "$T/o.pdb" 'matches no' \
        "$DECLASH" resolve twins.pdb -o "$T/o.pdb" --fixed Z
    expect_eq "--fixed Z: exit" "$LAST_RC" 2
    expect_refused "--fixed A/99 (no such residue)" "$T/o.pdb" 'matches no' \
        "$DECLASH" resolve twins.pdb -o "$T/o.pdb" --fixed A/99
    expect_refused "--fixed A/x" "$T/o.pdb" 'CHAIN' "$DECLASH" resolve twins.pdb -o "$T/o.pdb" --fixed A/x

    # NaN coordinates, an empty file, a missing file, a truncated mmCIF: exit 2, nothing written.
    cat >"$T/nan.pdb" <<'PDB'
ATOM      1  C1  LIG A   1       0.000   0.000  10.000  1.00  0.00           C
ATOM      2  C1  LIG A   2         nan   5.000  10.000  1.00  0.00           C
END
PDB
    expect_refused "NaN coordinate (resolve)" "$T/o.pdb" 'nan|finite' "$DECLASH" resolve "$T/nan.pdb" -o "$T/o.pdb"
    expect_eq "NaN: exit" "$LAST_RC" 2
    : >"$T/empty.pdb"
    expect_refused "empty file (resolve)" "$T/o.pdb" 'empty' "$DECLASH" resolve "$T/empty.pdb" -o "$T/o.pdb"
    expect_refused "missing file (resolve)" "$T/o.pdb" 'no such' "$DECLASH" resolve "$T/missing.pdb" -o "$T/o.pdb"
    head -c 600 far.cif >"$T/truncated.cif"
    expect_refused "truncated mmCIF (resolve)" "$T/o.cif" 'truncated\.cif' \
        "$DECLASH" resolve "$T/truncated.cif" -o "$T/o.cif"

    # Output: an unknown extension, an existing file without --overwrite (left untouched).
    expect_refused "unknown output extension" "$T/o.xyz" 'extension' "$DECLASH" resolve twins.pdb -o "$T/o.xyz"
    echo precious >"$T/keep.pdb"
    expect_refused "existing output without --overwrite" "" 'exist|overwrite' \
        "$DECLASH" resolve twins.pdb -o "$T/keep.pdb"
    expect_eq "keep.pdb content" "$(cat "$T/keep.pdb")" precious
    no_stray_files
}
