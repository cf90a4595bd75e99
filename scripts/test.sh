#!/usr/bin/env bash
# Builds declash and runs the whole test suite: unit tests and command-line end-to-end tests
# (release build), then the unit tests again under AddressSanitizer + UndefinedBehaviorSanitizer.
set -euo pipefail
cd "$(dirname "$0")/.."
jobs=$(nproc)

cmake -S . -B build -DCMAKE_BUILD_TYPE=Release
cmake --build build -j"$jobs"
(cd build && ctest --output-on-failure -j"$jobs")

cmake -S . -B build-asan -DCMAKE_BUILD_TYPE=Debug -DDECLASH_SANITIZE=address,undefined \
      -DDECLASH_NATIVE=OFF
cmake --build build-asan -j"$jobs" --target declash_tests declash_view_tests
(cd build-asan && ASAN_OPTIONS=detect_leaks=1 UBSAN_OPTIONS=print_stacktrace=1 \
   ctest --output-on-failure -j"$jobs" -L unit)
