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
