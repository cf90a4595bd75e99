# Helpers of the end-to-end test scripts (tests/cli/cli_test.sh, tests/view/view_test.sh), sourced
# by them. They expect CASE (the case name), SKIP (the skip exit code) and PYTHON (python3).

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
