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
if ours["clash_pairs"] != theirs["clash_pairs"]:
    problems.append(f"clash_pairs {ours['clash_pairs']} vs {theirs['clash_pairs']}")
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
    expect_eq "report clashes_before.pairs = independent count" \
        "$("$PYTHON" -c 'import json,sys; print(json.load(open(sys.argv[1]))["clashes_before"]["pairs"])' r.json)" \
        "$(json_get ind_before.json clash_pairs)"
    resolve_clean resolved.pdb --radii vdw --rigid chain
    # Every copy within a few Å of its pose: centroid displacement < 6 Å, no atom moved > 12 Å.
    "$PYTHON" - r.json <<'PY' || fail "bodies moved too far"
import json, sys
r = json.load(open(sys.argv[1]))
assert r["displacement"]["max"] < 6.0, r["displacement"]
assert r["max_atom_shift"] < 12.0, r["max_atom_shift"]
assert len(r["per_body"]) == 8 and all(b["displacement"] > 0 for b in r["per_body"])
print("ok: displacement", r["displacement"], "rotation", r["rotation_degrees"],
      "iterations", r["iterations"])
PY
    "$PYTHON" "$COMPARE" crowded.pdb resolved.pdb >cmp.json || fail "resolved.pdb differs beyond coordinates"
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
