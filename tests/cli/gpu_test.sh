#!/usr/bin/env bash
# End-to-end tests of `declash --backend gpu` (OpenGL 4.5 compute through a headless EGL context;
# in CI Mesa's llvmpipe, there being no GPU).
# Usage: gpu_test.sh PATH/TO/declash CASE
#   CASE: gpu_vesicle | gpu_no_device | gpu_refused | gpu_bench
# Exit 0 pass, 1 fail, 77 skipped (no EGL device, lipid file or checker modules; under CI=true
# these fail instead, see tests/e2e_common.sh).
set -euo pipefail

HERE=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
CHECKER="$HERE/../../tools/independent_check.py"
source "$HERE/../e2e_common.sh"
e2e_start "$@"
cd "$T"

run_rc() {
    local __var=$1
    shift
    local __rc=0
    "$@" >out.txt 2>err.txt || __rc=$?
    printf -v "$__var" '%s' "$__rc"
}
need_popc() { [[ -r $POPC ]] || skip "lipid file $POPC is absent (Debian package python3-simtk)"; }
need_checker() {
    [[ -x $PYTHON ]] && "$PYTHON" -c 'import gemmi, scipy.spatial, numpy' 2>/dev/null ||
        skip "python3 modules gemmi/scipy/numpy are absent (python3-gemmi, python3-scipy)"
}
# The GPU backend must be able to start here (llvmpipe through EGL in CI).
need_gpu() {
    local rc
    run_rc rc "$DECLASH" vesicle --backend gpu --plan-only -q
    [[ $rc -eq 0 ]] || fail "--backend gpu --plan-only exited $rc: $(cat err.txt)"
    run_rc rc "$DECLASH" bench --backend gpu --atoms 30k --brute-max 0 --stages-at 0 --iterations 1 --warmup 0 -q
    if [[ $rc -ne 0 ]]; then
        grep -q "no OpenGL 4.5 compute-capable device" err.txt &&
            skip "no OpenGL 4.5 compute device through EGL: $(cat err.txt)"
        fail "bench --backend gpu exited $rc: $(cat err.txt)"
    fi
}

# gpu_vesicle: a ~30k-atom POPC vesicle resolved on the GPU backend is clash-free by the
# independent checker, its report says the backend and that pose trials were off, and a second
# identical run writes a byte-identical file.
case_gpu_vesicle() {
    need_popc
    need_checker
    need_gpu
    local k
    for k in 1 2; do
        "$DECLASH" vesicle --backend gpu --atoms 30000 --seed 3 -o "$T/v$k.cif" --report "$T/r$k.json" \
            2>"err$k.txt" || fail "declash vesicle --backend gpu exited $?: $(cat "err$k.txt")"
    done
    grep -q "pose trials are not implemented on the GPU" err1.txt || fail "no note that pose trials are off"
    expect_eq "report backend" "$(json_get r1.json backend)" gpu
    expect_eq "report converged" "$(json_get r1.json converged)" true
    expect_eq "report clashes_remaining" "$(json_get r1.json clashes_remaining)" 0
    expect_eq "report molecules_out_of_place" "$(json_get r1.json molecules_out_of_place)" 0
    expect_iteration_log r1.json colliding_molecules
    "$PYTHON" -c 'import json, sys; s = json.load(open(sys.argv[1]))["settings"]; sys.exit(s["overlap"]["trial_interval"] != 0)' r1.json ||
        fail "the report's settings do not say trial_interval 0"
    local file_atoms
    file_atoms=$(grep -cE '^(ATOM|HETATM) ' "$T/v1.cif")
    "$PYTHON" "$CHECKER" "$T/v1.cif" >ind.json || fail "independent checker exited $?"
    expect_eq "independent clash_pairs" "$(json_get ind.json clash_pairs)" 0
    expect_eq "independent atoms" "$(json_get ind.json atoms)" "$file_atoms"
    expect_py "independent min_distance >= 1.998" 'a[0] != "null" and float(a[0]) >= 1.998' \
        "$(json_get ind.json min_distance)"
    cmp -s v1.cif v2.cif || fail "two identical GPU runs wrote different files"
    expect_eq "iterations of the two runs" "$(json_get r1.json iterations)" "$(json_get r2.json iterations)"
    echo "ok: $file_atoms atoms, $(json_get r1.json iterations) iterations on the GPU backend, clash-free, identical twice; independent check: $(cat ind.json)"
}

# gpu_no_device: with no usable driver --backend gpu says so plainly and exits 2 without writing
# anything; it never falls back to the CPU. Three ways to have none: no EGL vendor library
# (glvnd finds nothing), Mesa pointed at an empty driver directory, and a driver that offers
# only OpenGL 3.3.
case_gpu_no_device() {
    need_popc
    local rc setting
    mkdir empty
    for setting in "__EGL_VENDOR_LIBRARY_DIRS=$T/empty" "LIBGL_DRIVERS_PATH=$T/empty" \
                   "MESA_GL_VERSION_OVERRIDE=3.3"; do
        run_rc rc env "$setting" "$DECLASH" vesicle --backend gpu --atoms 30000 -o "$T/o.cif"
        expect_eq "exit code with $setting" "$rc" 2
        grep -q "^declash: --backend gpu: no OpenGL 4.5 compute-capable device found (EGL: " err.txt ||
            fail "unclear message with $setting: $(cat err.txt)"
        [[ ! -e o.cif ]] || fail "wrote o.cif with $setting"
        echo "ok: $setting: $(grep '^declash:' err.txt)"
        run_rc rc env "$setting" "$DECLASH" bench --backend gpu --atoms 30k -q
        expect_eq "bench exit code with $setting" "$rc" 2
        grep -q "no OpenGL 4.5 compute-capable device found" err.txt ||
            fail "bench: unclear message with $setting: $(cat err.txt)"
    done
}

# gpu_refused: settings the GPU backend does not run are refused with exit 2 and a message.
case_gpu_refused() {
    need_popc
    need_gpu
    local rc
    "$DECLASH" vesicle --plan-only --save-preset p.json -q || fail "could not write a preset"
    "$PYTHON" -c 'import json; p = json.load(open("p.json")); p["radii"]["mode"] = "vdw"; json.dump(p, open("vdw.json", "w"))'
    run_rc rc "$DECLASH" vesicle --backend gpu --preset vdw.json --atoms 30000 -o "$T/o.cif"
    expect_eq "exit code for vdw radii on the GPU" "$rc" 2
    grep -q "uniform contact distance" err.txt || fail "unclear message for vdw radii: $(cat err.txt)"
    [[ ! -e o.cif ]] || fail "wrote o.cif for refused settings"
    run_rc rc "$DECLASH" vesicle --backend tpu --atoms 30000 -o "$T/o.cif"
    expect_eq "exit code for --backend tpu" "$rc" 2
    echo "ok"
}

# gpu_bench: declash bench --backend gpu prints both tables, names the renderer and runs the
# real run (amortised_ms) on the GPU too.
case_gpu_bench() {
    need_popc
    need_gpu
    local rc
    run_rc rc "$DECLASH" bench --backend gpu --atoms 30k --stages-at 30k --iterations 2 --warmup 1 --csv b.csv -q
    [[ $rc -eq 0 ]] || fail "bench --backend gpu exited $rc: $(cat err.txt)"
    grep -q "Table 5.1" out.txt || fail "no Table 5.1"
    grep -q "Table 5.2" out.txt || fail "no Table 5.2"
    grep -q -- "--backend gpu on '" out.txt || fail "the renderer is not named: $(cat out.txt)"
    # The backend column says gpu; the real run ran on it (amortised_ms), and the solver bytes are
    # empty (the GPU's buffers are not counted).
    "$PYTHON" - b.csv <<'PY' || fail "CSV content: $(cat b.csv)"
import csv, sys
rows = list(csv.DictReader(open(sys.argv[1])))
assert len(rows) == 1 and rows[0]["backend"] == "gpu", rows
assert float(rows[0]["amortised_ms"]) > 0 and rows[0]["bytes_per_atom"] == "", rows
PY
    echo "ok"
}

if declare -F "case_$CASE" >/dev/null; then "case_$CASE"
else echo "unknown case '$CASE'" >&2; exit 2; fi
echo "PASS [$CASE]"
