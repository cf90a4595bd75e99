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
