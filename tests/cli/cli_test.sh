#!/usr/bin/env bash
# End-to-end tests of the declash command line.
# Usage: cli_test.sh PATH/TO/declash CASE
#   CASE: roundtrip | check_finds_clashes | determinism | bad_input | bench | simd, or one of
#         tests/cli/resolve_cases.sh (check_vdw_radii, resolve_*) or
#         tests/cli/mixed_cases.sh (mixed_vesicle, vesicle_water, vesicle_protein*, clashscore, reading_*) or
#         tests/cli/output_cases.sh (output_streaming) or
#         tests/cli/mpi_cases.sh (mpi_vesicle, mpi_vesicle_water, mpi_pack, mpi_bilayer, mpi_failures)
# Exit 0 pass, 1 fail, 77 skipped (a needed file or Python module is absent).
# Each case runs in a fresh temporary directory that is removed on exit.
set -euo pipefail

HERE=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
CHECKER="$HERE/../../tools/independent_check.py"
# e2e_start, fail, skip, json_get, expect_eq, expect_py; PYTHON, POPC, SKIP.
source "$HERE/../e2e_common.sh"
e2e_start "$@"
cd "$T"

have_popc() { [[ -r $POPC ]]; }
have_python() { [[ -x $PYTHON ]]; }
have_checker_deps() { have_python && "$PYTHON" -c 'import gemmi, scipy.spatial, numpy' 2>/dev/null; }

need_popc() { have_popc || skip "lipid file $POPC is absent (Debian package python3-simtk)"; }
need_python() { have_python || skip "$PYTHON is absent"; }
need_checker() {
    need_python
    have_checker_deps || skip "python3 modules gemmi/scipy/numpy are absent (python3-gemmi, python3-scipy)"
}

# run_rc VAR CMD...: runs CMD with stdout to out.txt, stderr to err.txt, stores its exit code in VAR.
run_rc() {
    local __var=$1
    shift
    local __rc=0
    "$@" >out.txt 2>err.txt || __rc=$?
    printf -v "$__var" '%s' "$__rc"
}

# No temporary files (names starting with '.') may be left behind in the case directory.
no_stray_files() {
    local stray
    stray=$(find "$T" -maxdepth 1 -name '.*' ! -path "$T" -printf '%f\n')
    [[ -z $stray ]] || fail "stray temporary files left in the output directory: $stray"
}

# ---- cases -----------------------------------------------------------------------------------

# roundtrip: build a POPC vesicle of about 50k atoms at the default 65 Å² per lipid; its report
# (converged, no clash, every lipid within its leeways), `declash check` and the independent
# checker agree that the written file is clash-free at 2 Å. The report's iteration_log has an
# entry per iteration and the final one; stderr (not a terminal) has a progress line per 10 s
# and the final line, which shows the last iteration.
case_roundtrip() {
    need_popc
    need_checker
    local rc
    run_rc rc "$DECLASH" vesicle --atoms 50000 --seed 3 -o "$T/v.cif" --report "$T/r.json"
    [[ $rc -eq 0 ]] || fail "declash vesicle exited $rc: $(tail -n 5 err.txt)"
    [[ -s $T/v.cif && -s $T/r.json ]] || fail "vesicle did not write v.cif and r.json"
    local file_atoms
    file_atoms=$(grep -cE '^(ATOM|HETATM) ' "$T/v.cif")
    expect_eq "report converged" "$(json_get r.json converged)" true
    expect_eq "report clashes_remaining" "$(json_get r.json clashes_remaining)" 0
    expect_eq "report molecules_out_of_place" "$(json_get r.json molecules_out_of_place)" 0
    expect_eq "report atoms vs atom records in v.cif" "$(json_get r.json atoms)" "$file_atoms"
    expect_iteration_log r.json colliding_molecules
    expect_py "more than 5 iterations (else the progress check below proves little)" \
        'int(a[0]) > 5' "$(json_get r.json iterations)"
    expect_log_progress err.txt "$(json_get r.json seconds)"
    expect_py "the last progress line shows iteration $(json_get r.json iterations)" \
        'a[0].split()[1] == a[1]' "$(grep '^iteration ' err.txt | tail -n 1)" "$(json_get r.json iterations)"

    "$DECLASH" check "$T/v.cif" --report "$T/c.json" || fail "declash check exited $?"
    expect_eq "check clash_pairs" "$(json_get c.json clash_pairs)" 0
    expect_eq "check atoms" "$(json_get c.json atoms)" "$file_atoms"

    "$PYTHON" "$CHECKER" "$T/v.cif" >ind.json || fail "independent checker exited $?"
    expect_eq "independent clash_pairs" "$(json_get ind.json clash_pairs)" 0
    expect_eq "independent atoms" "$(json_get ind.json atoms)" "$file_atoms"
    # 2.0 Å less a little for the precision of the written coordinates.
    expect_py "independent min_distance >= 1.998" 'a[0] != "null" and float(a[0]) >= 1.998' \
        "$(json_get ind.json min_distance)"
    echo "ok: $file_atoms atoms, clash-free; independent check: $(cat ind.json)"
    no_stray_files
}

# check_finds_clashes: the equilibrated POPC patch (lipids + water) has contacts under 2 Å;
# `declash check` reports them (exit 1) and its counts match the independent checker's.
case_check_finds_clashes() {
    need_popc
    need_checker
    local tol rc
    for tol in 2.0 1.0; do
        run_rc rc "$DECLASH" check "$POPC" --tolerance "$tol" --report "$T/c$tol.json"
        "$PYTHON" "$CHECKER" "$POPC" --tolerance "$tol" >"ind$tol.json" ||
            fail "independent checker exited $? at tolerance $tol"
        local ours theirs
        ours=$(json_get "c$tol.json" clash_pairs)
        theirs=$(json_get "ind$tol.json" clash_pairs)
        expect_eq "clash_pairs at tolerance $tol (declash vs independent)" "$ours" "$theirs"
        expect_eq "atoms (declash vs independent)" "$(json_get "c$tol.json" atoms)" \
            "$(json_get "ind$tol.json" atoms)"
        expect_py "min_distance agrees within 1e-3 at tolerance $tol" \
            '"null" not in a and abs(float(a[0]) - float(a[1])) <= 1e-3' \
            "$(json_get "c$tol.json" min_distance)" "$(json_get "ind$tol.json" min_distance)"
        # Exit 1 exactly when there are clashes.
        if [[ $ours -gt 0 ]]; then expect_eq "check exit code at $tol" "$rc" 1
        else expect_eq "check exit code at $tol" "$rc" 0; fi
        echo "ok: tolerance $tol: $ours clashing pairs, exit $rc," \
            "min distance $(json_get "c$tol.json" min_distance) / $(json_get "ind$tol.json" min_distance)"
    done
    # The brief's fact: at 2 Å the patch does have clashes.
    expect_py "POPC.pdb has clashes at 2 Å" 'int(a[0]) > 0' "$(json_get c2.0.json clash_pairs)"
    # A gzipped copy reads the same.
    gzip -c "$POPC" >"$T/patch.pdb.gz"
    run_rc rc "$DECLASH" check "$T/patch.pdb.gz" --report "$T/gz.json"
    expect_eq "check exit code on .pdb.gz" "$rc" 1
    expect_eq "clash_pairs of .pdb.gz vs .pdb" "$(json_get gz.json clash_pairs)" \
        "$(json_get c2.0.json clash_pairs)"
    no_stray_files
}

# determinism: the same run with 1 and 2 threads writes byte-identical mmCIF. A dense vesicle
# (default 65 Å² per lipid) stopped before rest, so pushes and pose trials are both at work.
# -q prints nothing; the report's iteration_log ends with the measure-only step after the cap.
case_determinism() {
    need_popc
    local n rc
    for n in 1 2; do
        rc=0
        "$DECLASH" vesicle --atoms 100000 --seed 5 --max-iterations 20 --threads "$n" \
            -q -o "$T/t$n.cif" --report "$T/t$n.json" 2>"$T/err$n.txt" || rc=$?
        # 20 iterations do not converge (exit 1); anything else is an error.
        [[ $rc -eq 0 || $rc -eq 1 ]] || fail "vesicle --threads $n exited $rc: $(cat "$T/err$n.txt")"
        [[ -s $T/t$n.cif ]] || fail "vesicle --threads $n wrote no file"
        [[ ! -s $T/err$n.txt ]] || fail "-q printed on stderr: $(head -c 2000 "$T/err$n.txt")"
    done
    cmp "$T/t1.cif" "$T/t2.cif" || fail "--threads 1 and --threads 2 outputs differ"
    expect_eq "report iterations at the cap" "$(json_get t1.json iterations)" 20
    expect_iteration_log t1.json colliding_molecules
    echo "ok: --threads 1 and 2 wrote identical files ($(wc -c <"$T/t1.cif") bytes)"
    no_stray_files
}

# bad_input: each bad request exits non-zero, says why on stderr, and writes nothing.
# Sub-checks that need the POPC file are skipped (and the case reports a skip) when it is absent.
BAD_SKIPPED=()
SMALL=(--lipids 600 --apl 130 --max-iterations 5 -q)

# expect_refused NAME OUT_FILE WORD_REGEX CMD...: CMD exits non-zero, stderr matches the
# (case-insensitive, extended) regex, and OUT_FILE was not created. Sets LAST_RC.
LAST_RC=
expect_refused() {
    local name=$1 out=$2 words=$3
    shift 3
    local rc
    run_rc rc "$@"
    LAST_RC=$rc
    [[ $rc -ne 0 ]] || fail "$name: exited 0"
    grep -qiE -- "$words" err.txt || fail "$name: stderr does not mention /$words/: $(cat err.txt)"
    [[ -z $out || ! -e $out ]] || fail "$name: created $out"
    no_stray_files
    echo "ok: $name (exit $rc): $(head -n 1 err.txt)"
}

case_bad_input() {
    # A lipid file that does not exist.
    expect_refused "missing lipid file" "$T/o.cif" 'nonexistent\.pdb.*(no such|not found|exist)' \
        "$DECLASH" vesicle --lipid /nonexistent.pdb "${SMALL[@]}" -o "$T/o.cif"

    # A "PDB" of garbage lines.
    printf 'this is not a PDB file\nnor is this line\n%% 12 34 56 $$$\n' >"$T/garbage.pdb"
    expect_refused "malformed PDB" "$T/o.cif" 'garbage\.pdb.*(molecule|atom|residue|parse|read|format)' \
        "$DECLASH" vesicle --lipid "$T/garbage.pdb" "${SMALL[@]}" -o "$T/o.cif"

    # No residue of the requested name.
    if have_popc; then
        expect_refused "no residue named XYZ" "$T/o.cif" 'XYZ' \
            "$DECLASH" vesicle --lipid "$POPC:XYZ" "${SMALL[@]}" -o "$T/o.cif"
    else BAD_SKIPPED+=("no residue named XYZ"); fi

    # A NaN coordinate: two residues, the x field (columns 31-38) of one atom is "nan".
    cat >"$T/nan.pdb" <<'EOF'
ATOM      1  P   LIP A   1       0.000   0.000  10.000  1.00  0.00           P
ATOM      2  C1  LIP A   1       0.000   0.000   0.000  1.00  0.00           C
ATOM      3  P   LIP A   2         nan   5.000  10.000  1.00  0.00           P
ATOM      4  C1  LIP A   2       5.000   5.000   0.000  1.00  0.00           C
END
EOF
    [[ $(cut -c31-38 "$T/nan.pdb" | sed -n 3p) == "     nan" ]] || fail "nan.pdb is mis-formatted"
    expect_refused "NaN coordinate (vesicle)" "$T/o.cif" 'nan|finite|coordinate' \
        "$DECLASH" vesicle --lipid "$T/nan.pdb" "${SMALL[@]}" -o "$T/o.cif"
    expect_refused "NaN coordinate (check)" "$T/c.json" 'nan|finite|coordinate' \
        "$DECLASH" check "$T/nan.pdb" --report "$T/c.json"
    expect_eq "check on a NaN coordinate: exit" "$LAST_RC" 2

    # A radius too small for any lipid.
    if have_popc; then
        expect_refused "radius 10" "$T/o.cif" 'radius' \
            "$DECLASH" vesicle --radius 10 "${SMALL[@]}" -o "$T/o.cif"
    else BAD_SKIPPED+=("radius 10"); fi

    # A placement that does not exist.
    expect_refused "unknown placement" "$T/o.cif" 'placement.*grid|grid.*(spiral|random)' \
        "$DECLASH" vesicle --placement grid "${SMALL[@]}" -o "$T/o.cif"

    expect_refused "conformer share 0" "$T/o.cif" 'conformer-share' \
        "$DECLASH" vesicle --conformer-share 0 "${SMALL[@]}" -o "$T/o.cif"

    # A directory as the output.
    expect_refused "directory as output" "" 'director' \
        "$DECLASH" vesicle "${SMALL[@]}" -o "$T"

    # An existing output file without --overwrite is left untouched.
    echo precious >"$T/keep.cif"
    expect_refused "existing output without --overwrite" "" 'exist|overwrite' \
        "$DECLASH" vesicle "${SMALL[@]}" -o "$T/keep.cif"
    expect_eq "keep.cif content" "$(cat "$T/keep.cif")" precious

    # `declash check` on a missing file and on an empty file: exit 2 exactly.
    local rc
    run_rc rc "$DECLASH" check "$T/missing.pdb"
    expect_eq "check on a missing file: exit" "$rc" 2
    grep -qiE 'missing\.pdb.*(no such|not found|exist)' err.txt ||
        fail "check on a missing file: stderr: $(cat err.txt)"
    : >"$T/empty.pdb"
    run_rc rc "$DECLASH" check "$T/empty.pdb"
    expect_eq "check on an empty file: exit" "$rc" 2
    grep -qiE 'empty' err.txt || fail "check on an empty file: stderr: $(cat err.txt)"
    no_stray_files

    # An over-full request is refused, pointing at --force.
    if have_popc; then
        expect_refused "over-full vesicle" "$T/o.cif" '--force' \
            "$DECLASH" vesicle --radius 60 --lipids 100000 --apl 130 --max-iterations 5 -q -o "$T/o.cif"
    else BAD_SKIPPED+=("over-full vesicle"); fi

    # A vesicle that needs more memory than any test machine has (4.0e9 atoms, ~500 GB) is
    # refused before any work, pointing at --force; past 2^32 atoms it is refused outright.
    if have_popc; then
        expect_refused "vesicle larger than memory" "$T/o.cif" 'memory.*--force' \
            "$DECLASH" vesicle --radius 30000 --lipids 30000000 -q -o "$T/o.cif"
        expect_refused "vesicle past 32-bit atom indices" "$T/o.cif" '32-bit' \
            "$DECLASH" vesicle --radius 30000 --lipids 40000000 --force -q -o "$T/o.cif"
    else BAD_SKIPPED+=("vesicle larger than memory"); fi

    # A preset with a misspelt key is refused, naming the key.
    echo '{"leeway_angel": 3}' >"$T/bad_preset.json"
    expect_refused "misspelt preset key" "$T/o.cif" 'leeway_angel' \
        "$DECLASH" vesicle --preset "$T/bad_preset.json" "${SMALL[@]}" -o "$T/o.cif"

    if [[ ${#BAD_SKIPPED[@]} -gt 0 ]]; then
        skip "lipid file $POPC is absent; not run: ${BAD_SKIPPED[*]}"
    fi
}

# declash bench on small sizes: the tables are printed, the CSV has the issue's leading columns
# and one row per size with the brute force and the real run exactly where asked, and the plot is
# a PNG. The real run's columns are checked against answers found without the bench: the same
# vesicle run by `declash vesicle` (its report's iterations and solver_bytes_per_atom), the
# printed solve seconds (amortised_ms x iterations), and the same bench on 1 thread (the same
# iterations and bytes). Timings are never asserted.
case_bench() {
    need_popc
    need_python
    run_rc rc "$DECLASH" bench --atoms 30k,40k --brute-max 30k --amortised-max 30k --iterations 2 \
        --warmup 1 --brute-iterations 1 --stages-at 40k --threads 2 --csv b.csv --plot b.png -q
    [[ $rc -eq 0 ]] || fail "bench exited $rc: $(cat err.txt)"
    cp out.txt bench_out.txt
    grep -q "Table 5.1" out.txt || fail "no Table 5.1 in the output"
    grep -q "Table 5.2" out.txt || fail "no Table 5.2 in the output"
    grep -q "Real runs from the vesicle's start" out.txt || fail "no table of the real runs"
    grep -q "machine:" out.txt || fail "the machine is not printed"
    # The same vesicle as `declash vesicle` builds and solves it (the bench's seed 1, 2 threads).
    run_rc rc "$DECLASH" vesicle --atoms 30000 --seed 1 --threads 2 --force -o v.cif --report r.json -q
    [[ $rc -eq 0 ]] || fail "declash vesicle --atoms 30000 exited $rc: $(cat err.txt)"
    run_rc rc "$DECLASH" bench --atoms 30k --brute-max 0 --stages-at 0 --iterations 1 --warmup 0 \
        --amortised-max 30k --threads 1 --csv b1.csv -q
    [[ $rc -eq 0 ]] || fail "bench --threads 1 exited $rc: $(cat err.txt)"
    "$PYTHON" - b.csv r.json bench_out.txt b1.csv out.txt <<'PY' || fail "CSV content"
import csv, json, sys
rows = list(csv.reader(open(sys.argv[1])))
lead = ("atoms,molecules,grid_ms_median,grid_ms_min,grid_ms_max,brute_ms_median,brute_over_grid,"
        "peak_rss_bytes,bytes_per_atom_rss,solver_bytes_per_atom,thesis_grid_ms,thesis_brute_ms,"
        "threads,model,grid_cpu_ms_median,backend").split(",")
assert rows[0] == lead + ["amortised_ms", "bytes_per_atom"], rows[0]
col = {name: i for i, name in enumerate(rows[0])}
assert len(rows) == 3, rows
small, large = rows[1], rows[2]
assert all(len(r) == len(rows[0]) for r in rows[1:]), rows
assert 28000 <= int(small[0]) <= 32000 and 38000 <= int(large[0]) <= 42000, (small[0], large[0])
for r in (small, large):
    assert float(r[3]) <= float(r[2]) <= float(r[4]), r   # min <= median <= max
    assert int(r[7]) > 0
assert small[5] != "" and float(small[6]) > 0     # brute force run at 30k
assert large[5] == "" and large[6] == ""          # ... and not beyond --brute-max
# The real run: at 30k, not beyond --amortised-max.
assert large[col["amortised_ms"]] == "" and large[col["bytes_per_atom"]] == "", large
amortised, bpa = float(small[col["amortised_ms"]]), float(small[col["bytes_per_atom"]])
report = json.load(open(sys.argv[2]))
assert report["atoms"] == int(small[0]), (report["atoms"], small[0])
assert abs(bpa - report["solver_bytes_per_atom"]) < 1e-3, (bpa, report["solver_bytes_per_atom"])
# The printed row of the real run: atoms iterations at-rest solve-s amortised-ms full-pass-ms B/atom.
def real_run_row(path, atoms):
    out = open(path).read().splitlines()
    start = next(i for i, l in enumerate(out) if l.startswith("Real runs from the vesicle's start"))
    printed = [l.split() for l in out[start + 2:] if l.split() and l.split()[0] == atoms]
    assert len(printed) == 1, out[start:start + 5]
    return printed[0]
atoms, iterations, at_rest, seconds, ms, full_ms, bytes_printed = real_run_row(sys.argv[3], small[0])
assert int(iterations) == report["iterations"], (iterations, report["iterations"])
assert at_rest == ("yes" if report["converged"] else "no"), (at_rest, report["converged"])
assert float(ms) == amortised and float(bytes_printed) == bpa, (printed, small)
assert float(full_ms) == float(small[col["grid_ms_median"]]), (full_ms, small)
# amortised_ms x iterations = the solve seconds (printed to 1 ms: 0.5 ms of rounding, plus the
# amortised figure's own rounding of 0.00005 ms per iteration).
assert abs(amortised * int(iterations) - float(seconds) * 1e3) <= 0.5 + 5e-5 * int(iterations) + 1e-9, \
    (amortised, iterations, seconds)
# One thread: the same run, so the same iterations (printed) and the same solver bytes per atom.
one = list(csv.reader(open(sys.argv[4])))
assert one[0] == rows[0] and len(one) == 2 and one[1][0] == small[0], one
assert abs(float(one[1][col["bytes_per_atom"]]) - bpa) < 1e-3, (one[1], small)
assert one[1][col["threads"]] == "1" and small[col["threads"]] == "2"
assert real_run_row(sys.argv[5], small[0])[1] == iterations
PY
    if command -v gnuplot >/dev/null; then
        head -c 8 b.png | od -An -tx1 | tr -d ' \n' | grep -q 89504e470d0a1a0a || fail "b.png is not a PNG"
    fi
    # Existing outputs are kept without --overwrite; bad sizes are refused.
    run_rc rc "$DECLASH" bench --atoms 30k --brute-max 0 --stages-at 0 --iterations 1 --csv b.csv -q
    [[ $rc -eq 2 ]] || fail "overwrote b.csv without --overwrite (exit $rc)"
    run_rc rc "$DECLASH" bench --atoms 3x -q
    [[ $rc -eq 2 ]] || fail "accepted --atoms 3x (exit $rc)"
    grep -q "not an atom count" err.txt || fail "unclear message for --atoms 3x: $(cat err.txt)"
    run_rc rc "$DECLASH" bench --atoms 30k --amortised-max 3x -q
    [[ $rc -eq 2 ]] || fail "accepted --amortised-max 3x (exit $rc)"
    grep -q "'3x' is not an atom count" err.txt || fail "unclear message for --amortised-max 3x: $(cat err.txt)"
    run_rc rc "$DECLASH" bench --atoms 30k --amortised-cap 0 -q
    [[ $rc -eq 2 ]] || fail "accepted --amortised-cap 0 (exit $rc)"
    grep -q -- "--amortised-cap" err.txt || fail "unclear message for --amortised-cap 0: $(cat err.txt)"
}

# simd: DECLASH_SIMD forces the kernels' SIMD path (docs/cli.md). Every path this CPU runs writes
# the same bytes as the default (the best) path, its report names it ("simd"), and bench prints
# it; an unknown name, or a path this CPU cannot run, exits 2 with the variable named and writes
# nothing.
case_simd() {
    need_popc
    need_python
    local flags paths=(scalar) p rc best=scalar
    flags=$(grep -m1 '^flags' /proc/cpuinfo || true)
    if [[ " $flags " == *" avx2 "* ]]; then paths+=(avx2); best=avx2; fi
    if [[ " $flags " == *" avx512f "* && " $flags " == *" bmi2 "* ]]; then paths+=(avx512); best=avx512; fi
    local run=(vesicle --lipids 400 --seed 3 --max-iterations 30 --threads 2 -q)
    rc=0
    env -u DECLASH_SIMD "$DECLASH" "${run[@]}" -o best.cif --report best.json 2>err.txt || rc=$?
    [[ $rc -eq 0 || $rc -eq 1 ]] || fail "default path exited $rc: $(cat err.txt)"
    expect_eq "default report simd" "$(json_get best.json simd)" "$best"
    for p in "${paths[@]}"; do
        rc=0
        DECLASH_SIMD=$p "$DECLASH" "${run[@]}" -o "$p.cif" --report "$p.json" 2>err.txt || rc=$?
        [[ $rc -eq 0 || $rc -eq 1 ]] || fail "DECLASH_SIMD=$p exited $rc: $(cat err.txt)"
        expect_eq "DECLASH_SIMD=$p report simd" "$(json_get "$p.json" simd)" "$p"
        cmp best.cif "$p.cif" || fail "DECLASH_SIMD=$p wrote other bytes than the default path ($best)"
        echo "ok: DECLASH_SIMD=$p: the same $(wc -c <"$p.cif") bytes as $best"
    done
    for p in avx2 avx512; do
        [[ " ${paths[*]} " == *" $p "* ]] && continue
        expect_refused "DECLASH_SIMD=$p on a CPU without it" "$T/no.cif" "DECLASH_SIMD=$p.*cannot run" \
            env DECLASH_SIMD=$p "$DECLASH" "${run[@]}" -o "$T/no.cif"
        [[ $LAST_RC -eq 2 ]] || fail "DECLASH_SIMD=$p: exit $LAST_RC, not 2"
    done
    for p in sse AVX512 avx-512; do
        expect_refused "DECLASH_SIMD=$p" "$T/no.cif" "DECLASH_SIMD=$p: unknown SIMD path" \
            env DECLASH_SIMD=$p "$DECLASH" "${run[@]}" -o "$T/no.cif"
        [[ $LAST_RC -eq 2 ]] || fail "DECLASH_SIMD=$p: exit $LAST_RC, not 2"
    done
    DECLASH_SIMD=scalar "$DECLASH" bench --atoms 30k --brute-max 0 --stages-at 0 --iterations 1 \
        >out.txt 2>err.txt || fail "bench under DECLASH_SIMD=scalar failed: $(cat err.txt)"
    grep -q "SIMD path scalar" out.txt || fail "bench does not print its SIMD path: $(head -n 3 out.txt)"
    no_stray_files
}

# The cases of `declash resolve` and of per-element radii (same helpers, own file).
source "$HERE/resolve_cases.sh"
# Mixed membranes, clashscores and reading bad input (same helpers, own file).
source "$HERE/mixed_cases.sh"
# The streamed structure writers: threads, read-back, failed writes (same helpers, own file).
source "$HERE/output_cases.sh"
# Runs over several processes under mpirun (same helpers, own file).
source "$HERE/mpi_cases.sh"

if declare -F "case_$CASE" >/dev/null; then "case_$CASE"
else echo "unknown case '$CASE'" >&2; exit 2; fi
echo "PASS [$CASE]"
