#!/usr/bin/env bash
# Prints the ten slowest tests of the last ctest runs in the given build folders (default: build
# and build-asan), from ctest's own record of each test's time (Testing/Temporary/CTestCostData.txt).
set -euo pipefail
cd "$(dirname "$0")/.."
dirs=("$@")
((${#dirs[@]})) || dirs=(build build-asan)
echo "the ten slowest tests:"
for d in "${dirs[@]}"; do
    f=$d/Testing/Temporary/CTestCostData.txt
    [[ -r $f ]] || continue
    # Lines "NAME RUNS SECONDS" up to the "---" that starts the list of failed tests.
    awk -v build="$d" '/^---/ { exit } NF == 3 { printf "%10.1f s  %s (%s)\n", $3, $1, build }' "$f"
done | sort -rn | head -n 10
