# Helpers of the end-to-end test scripts (tests/cli/*.sh, tests/view/view_test.sh), sourced by
# them; a script then calls e2e_start with its arguments.

PYTHON=/usr/bin/python3
SKIP=77 # the exit status ctest reads as skipped (SKIP_RETURN_CODE)
# The lipid file `declash vesicle` reads by default (Debian package python3-simtk).
POPC=/usr/lib/python3/dist-packages/openmm/app/data/POPC.pdb

# e2e_start ARGS...: the arguments are the programs under test, then CASE. Checks their count
# (E2E_PROGRAMS, default 1: PATH/TO/declash), sets DECLASH (the last program), PROGRAMS (all of
# them, absolute) and CASE, and makes the case's temporary directory T, removed on exit.
e2e_start() {
    local n=${E2E_PROGRAMS:-1}
    if [[ $# -ne $((n + 1)) ]]; then
        echo "usage: $0 ${E2E_USAGE:-PATH/TO/declash} CASE" >&2
        exit 2
    fi
    PROGRAMS=()
    local i
    for ((i = 1; i <= n; ++i)); do PROGRAMS+=("$(realpath "${!i}")"); done
    DECLASH=${PROGRAMS[n - 1]}
    CASE=${!#}
    T=$(mktemp -d)
    trap 'rm -rf "$T"' EXIT
}

fail() { echo "FAIL [$CASE]: $*" >&2; exit 1; }
# A case whose data or tools are absent skips, except in CI (CI=true), where everything must be
# there: a skip would let CI pass without testing anything, so it fails instead.
skip() {
    [[ ${CI:-} == true ]] && fail "needed in CI, but absent: $*"
    echo "SKIP [$CASE]: $*"
    exit "$SKIP"
}

# json_get FILE KEY: prints a top-level field of a JSON file (true/false/null as JSON spells them).
json_get() {
    "$PYTHON" -c 'import json, sys
v = json.load(open(sys.argv[1]))[sys.argv[2]]
print(json.dumps(v) if isinstance(v, (bool, type(None))) else v)' "$1" "$2"
}

# expect_eq WHAT ACTUAL EXPECTED
expect_eq() { [[ $2 == "$3" ]] || fail "$1: got '$2', expected '$3'"; }

# expect_py WHAT EXPR ARGS...: passes when the Python expression (over a = sys.argv[1:]) is true.
expect_py() {
    local what=$1 expr=$2
    shift 2
    "$PYTHON" -c "import sys; a = sys.argv[1:]; sys.exit(0 if ($expr) else 1)" "$@" ||
        fail "$what (values: $*)"
}

# expect_iteration_log REPORT [COLLIDING_KEY]: the report's iteration_log has one entry per
# iteration and one for the final measurement (iterations + 1 entries, numbered 1, 2, ...), each
# with integer colliding and active_atoms and ms >= 0; its last entry's colliding is 0 when the
# run converged and, when COLLIDING_KEY is given, equals that field of the report (the count on
# the final coordinates).
expect_iteration_log() {
    "$PYTHON" - "$@" <<'PY' || fail "iteration_log of $1 (see above)"
import json, sys
r = json.load(open(sys.argv[1]))
log, n = r["iteration_log"], r["iterations"]
assert len(log) == n + 1, f"{len(log)} entries for {n} iterations"
assert [e["iteration"] for e in log] == list(range(1, n + 2)), "not numbered 1 .. iterations + 1"
for e in log:
    assert set(e) == {"iteration", "colliding", "out_of_place", "active_atoms", "ms"}, e
    assert all(isinstance(e[k], int) and e[k] >= 0 for k in ("colliding", "out_of_place", "active_atoms")), e
    assert isinstance(e["ms"], (int, float)) and e["ms"] >= 0, e
if r["converged"]:
    assert log[-1]["colliding"] == 0 and log[-1]["out_of_place"] == 0, log[-1]
if len(sys.argv) > 2:
    assert log[-1]["colliding"] == r[sys.argv[2]], (log[-1], sys.argv[2], r[sys.argv[2]])
PY
}

# expect_log_progress STDERR_FILE SECONDS: the stderr of a run that was not on a terminal holds
# its progress as a line every 10 s of the run and a final line, never one per iteration: at
# least 1 and at most SECONDS / 10 + 1 lines that start with "iteration ".
expect_log_progress() {
    local lines
    lines=$(grep -c '^iteration ' "$1" || true)
    expect_py "progress lines in a log ($lines for a ${2} s run; stderr: $(head -c 2000 "$1"))" \
        'int(a[0]) >= 1 and int(a[0]) <= int(float(a[1]) // 10) + 1' "$lines" "$2"
}
