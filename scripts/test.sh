#!/usr/bin/env bash
# Builds declash and runs the whole test suite: unit tests and command-line end-to-end tests
# (release build), then the unit tests again (less the longest one) under AddressSanitizer + UndefinedBehaviorSanitizer
# (at -O1, as the sanitizers recommend: -O0 made the brute-force comparisons several times slower;
# -g1, line tables only: file:line in the reports, about a fifth less compile time than -g),
# then the unit tests under ThreadSanitizer (clang, LLVM's libomp and its Archer tool, -O1).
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
(cd build && ctest --output-on-failure -j"$jobs" -LE manual) # manual: tests/CMakeLists.txt
echo "release stage: build $((built - start)) s, tests $((SECONDS - built)) s"

asan_start=$SECONDS
# The sanitizer builds have no MPI (-DDECLASH_MPI=OFF): their unit tests never start it, and
# so they build and test the one-process build as well.
cmake -S . -B build-asan -DCMAKE_BUILD_TYPE=Debug -DDECLASH_SANITIZE=address,undefined \
      -DDECLASH_NATIVE=OFF -DCMAKE_CXX_FLAGS_DEBUG="-g1 -O1" -DDECLASH_MPI=OFF "${launcher[@]}"
cmake --build build-asan -j"$jobs" --target declash_tests declash_view_tests
asan_built=$SECONDS
# Not rerun here: ActiveSet.VesicleContactsEqualAFullPassEveryIteration, the longest unit test
# under the sanitizers (49 s of the stage's 160; 8 s in the release stage, which runs it). Its
# code, the active-set contact pass against a full one every iteration, runs here in
# ActiveSet.PeriodicBoxWithRegionsAndFixedMoleculesEqualsAFullPassEveryIteration and the other
# ActiveSet tests, on smaller scenes.
(cd build-asan && ASAN_OPTIONS=detect_leaks=1 UBSAN_OPTIONS=print_stacktrace=1 \
   ctest --output-on-failure -j"$jobs" -L unit -E '^ActiveSet[.]VesicleContactsEqualAFullPassEveryIteration$')
echo "sanitizer stage: build $((asan_built - asan_start)) s, tests $((SECONDS - asan_built)) s"

# ThreadSanitizer on the unit tests. GCC's libgomp is not instrumented, so TSan cannot see its
# barriers and reports races between the loops of one parallel region that are none; clang with
# LLVM's libomp loads Archer (an OMPT tool, Debian libomp-14-dev), which tells TSan about every
# barrier, task and lock of the OpenMP runtime. OMP_TOOL_LIBRARIES names it (libomp would find it
# by itself; naming it fails loudly if it is missing), and the check below proves it is active.
# ignore_noninstrumented_modules: no reports from inside libomp or other uninstrumented libraries
# (Archer's documentation recommends it). halt_on_error: a race fails its test at once. No
# suppressions. A race injected into Solver::integrate (a write to the next molecule's flag)
# failed Solver.OneAndTwoThreadsGiveBitIdenticalCoordinates here with both stacks at file:line.
# Only what ctest -L unit runs is built, with line tables only (file:line in the reports, less
# debug information to compile than -g). Not rerun here: the layer probes (labelled unit; they test include
# views, not threads) and the six unit tests that cost 67-611 s each under TSan (1177 of the 1500
# test seconds of a full TSan run, which passed without a race): they compare contacts with the
# brute force on 40k-atom scenes, or every writer on every chunking, and their parallel code runs
# here in smaller tests (Radii.GridEqualsBruteForceWithMixedRadii, ActiveSet.OneAndTwoThreads...,
# ActiveSet.PeriodicBox..., Solver.*, StreamedWriters.*, ChunkedOutput.*).
# DECLASH_TSAN=0 skips the stage (for a quick local run; CI always runs it).
if [[ ${DECLASH_TSAN:-1} == 0 ]]; then
  echo "thread sanitizer stage: skipped (DECLASH_TSAN=0)"
  echo "scripts/test.sh: all tests passed in $((SECONDS - start)) s"
  exit 0
fi
tsan_start=$SECONDS
archer=/usr/lib/llvm-14/lib/libarcher.so
[[ -r $archer ]] || { echo "scripts/test.sh: $archer is absent (Debian libomp-14-dev)" >&2; exit 1; }
cmake -S . -B build-tsan -DCMAKE_BUILD_TYPE=Debug -DCMAKE_CXX_COMPILER=clang++-14 \
      -DDECLASH_SANITIZE=thread -DDECLASH_NATIVE=OFF -DCMAKE_CXX_FLAGS_DEBUG="-gline-tables-only -O1" \
      -DDECLASH_PYTHON=OFF -DDECLASH_VIEWER=OFF -DDECLASH_GPU=OFF -DDECLASH_MICRO_BENCH=OFF \
      -DDECLASH_MPI=OFF "${launcher[@]}"
cmake --build build-tsan -j"$jobs" --target declash_tests declash_view_tests
tsan_built=$SECONDS
export OMP_TOOL_LIBRARIES=$archer
export TSAN_OPTIONS="ignore_noninstrumented_modules=1 halt_on_error=1 second_deadlock_stack=1"
# Archer must say it is active (else TSan would miss OpenMP's synchronisation). The output is
# kept, not piped into grep -q: that would close the pipe early and fail under pipefail.
archer_said=$(ARCHER_OPTIONS=verbose=1 build-tsan/tests/declash_tests \
                --gtest_filter=Radii.GridEqualsBruteForceWithMixedRadii 2>&1) ||
  { echo "$archer_said" >&2; echo "scripts/test.sh: the Archer check's test failed" >&2; exit 1; }
grep -q "Archer detected OpenMP application with TSan" <<<"$archer_said" ||
  { echo "scripts/test.sh: Archer is not active in the ThreadSanitizer build" >&2; exit 1; }
tsan_skip='^layers_|^ActiveSet[.]VesicleContactsEqualAFullPassEveryIteration$|^Contacts[.]Grid(From'
tsan_skip+='ThePreviousCellOrder)?EqualsBruteForce|^StreamedWriters[.]ResolveOutputsForAnyChunking'
(cd build-tsan && ctest --output-on-failure -j"$jobs" -L unit -E "$tsan_skip")
unset OMP_TOOL_LIBRARIES TSAN_OPTIONS
echo "thread sanitizer stage: build $((tsan_built - tsan_start)) s, tests $((SECONDS - tsan_built)) s"
echo "scripts/test.sh: all tests passed in $((SECONDS - start)) s"
