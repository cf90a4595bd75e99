#!/usr/bin/env bash
# Builds declash and runs the whole test suite: unit tests and command-line end-to-end tests
# (release build), then the unit tests again under AddressSanitizer + UndefinedBehaviorSanitizer
# (at -O1, as the sanitizers recommend: -O0 made the brute-force comparisons several times slower).
# Prints each stage's time; scripts/slowest_tests.sh lists the ten slowest tests afterwards.
set -euo pipefail
cd "$(dirname "$0")/.."
jobs=$(nproc)
launcher=()
if command -v ccache > /dev/null; then launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache); fi
start=$SECONDS

cmake -S . -B build -DCMAKE_BUILD_TYPE=Release "${launcher[@]}"
cmake --build build -j"$jobs"
built=$SECONDS
(cd build && ctest --output-on-failure -j"$jobs")
echo "release stage: build $((built - start)) s, tests $((SECONDS - built)) s"

asan_start=$SECONDS
cmake -S . -B build-asan -DCMAKE_BUILD_TYPE=Debug -DDECLASH_SANITIZE=address,undefined \
      -DDECLASH_NATIVE=OFF -DCMAKE_CXX_FLAGS_DEBUG="-g -O1" "${launcher[@]}"
cmake --build build-asan -j"$jobs" --target declash_tests declash_view_tests
asan_built=$SECONDS
(cd build-asan && ASAN_OPTIONS=detect_leaks=1 UBSAN_OPTIONS=print_stacktrace=1 \
   ctest --output-on-failure -j"$jobs" -L unit)
echo "sanitizer stage: build $((asan_built - asan_start)) s, tests $((SECONDS - asan_built)) s"
echo "scripts/test.sh: all tests passed in $((SECONDS - start)) s"
