cmake_minimum_required(VERSION 3.20)
project(declash VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(DECLASH_TESTS "Build the GoogleTest suite" ON)
option(DECLASH_VIEWER "Build declash-view when GLFW, libepoxy and Dear ImGui are found" ON)
option(DECLASH_PYTHON "Build the Python module (python/) when pybind11 is found" ON)
option(DECLASH_NATIVE "Optimise for this machine's CPU (-march=native)" ON)
set(DECLASH_SANITIZE "" CACHE STRING "Sanitizers, e.g. address,undefined")

find_package(OpenMP REQUIRED)
find_package(fmt REQUIRED)
find_package(glm REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(ZLIB REQUIRED)
find_package(assimp REQUIRED) # mesh files of pack's surface constraints; linked by io alone
find_path(GEMMI_INCLUDE_DIR gemmi/mmread.hpp REQUIRED)

add_compile_options(-Wall -Wextra)
# No contraction of a * b + c into a fused multiply-add anywhere: GCC's default for C++
# (-ffp-contract=fast) fuses where the target has FMA, so the kernels' SIMD paths and builds for
# different CPUs could round differently. With it off, every path and every -march give the same
# bits.
add_compile_options(-ffp-contract=off)
if(DECLASH_NATIVE)
  add_compile_options(-march=native)
endif()
if(DECLASH_SANITIZE)
  add_compile_options(-fsanitize=${DECLASH_SANITIZE} -fno-omit-frame-pointer -fno-sanitize-recover=all)
  add_link_options(-fsanitize=${DECLASH_SANITIZE})
endif()

# ---- library: one static target per layer ------------------------------------------------
# engine <- io <- builders <- runs (an arrow: "is used by"). A layer compiles against an include
# view that holds only its own headers and those of the layers below it (symbolic links under
# build/layers/, made here), so an include of a higher layer fails to build: in the layer's
# sources directly, and in every header through declash_header_check below.
set(DECLASH_LAYERS engine io builders runs)
set(declash_engine_sources
  src/engine/cell_grid.cpp src/engine/clash_check.cpp src/engine/constraints.cpp src/engine/orientation_bounds.cpp
  src/engine/contacts.cpp src/engine/elements.cpp src/engine/neighbours.cpp src/engine/preset.cpp src/engine/superpose.cpp
  src/engine/random.cpp src/engine/scene.cpp src/engine/settings.cpp src/engine/simd.cpp src/engine/solver.cpp
  src/engine/springs.cpp src/engine/surface_mesh.cpp src/engine/unit_cell.cpp)
set(declash_io_sources
  src/io/chunked_output.cpp src/io/gromacs.cpp src/io/mmcif_write.cpp src/io/number_text.cpp src/io/output_files.cpp src/io/pack_input.cpp src/io/pack_mmcif_read.cpp src/io/pack_output.cpp
  src/io/structure_edit.cpp src/io/structure_read.cpp src/io/surface_read.cpp)
set(declash_builders_sources
  src/builders/assembly.cpp src/builders/bilayer.cpp src/builders/lipid_mix.cpp src/builders/membrane_protein.cpp
  src/builders/pack.cpp src/builders/pack_check.cpp src/builders/solution.cpp src/builders/torsion_conformers.cpp
  src/builders/water_box.cpp
  src/builders/vesicle.cpp src/builders/vesicle_protein.cpp src/builders/vesicle_water.cpp)
set(declash_runs_sources
  src/runs/bilayer_run.cpp src/runs/check_run.cpp src/runs/clash_rule.cpp src/runs/greedy_removal.cpp src/runs/iteration_log.cpp
  src/runs/distributed_solver.cpp src/runs/outputs.cpp src/runs/pack_run.cpp src/runs/pack_solve.cpp src/runs/resolve_run.cpp
  src/runs/vesicle_run.cpp)

# declash_layer_view(NAME LAYER...): build/layers/NAME/declash/LAYER -> include/declash/LAYER.
function(declash_layer_view name)
  set(view ${CMAKE_BINARY_DIR}/layers/${name})
  file(REMOVE_RECURSE ${view})
  file(MAKE_DIRECTORY ${view}/declash)
  foreach(layer ${ARGN})
    file(CREATE_LINK ${CMAKE_SOURCE_DIR}/include/declash/${layer} ${view}/declash/${layer} SYMBOLIC)
  endforeach()
endfunction()

set(below "")
set(previous "")
foreach(layer ${DECLASH_LAYERS})
  list(APPEND below ${layer})
  declash_layer_view(${layer} ${below})
  add_library(declash_${layer} STATIC ${declash_${layer}_sources})
  target_include_directories(declash_${layer} PRIVATE ${CMAKE_BINARY_DIR}/layers/${layer})
  if(previous)
    target_link_libraries(declash_${layer} PUBLIC declash_${previous})
  endif()
  set(previous ${layer})
endforeach()
# clang with libstdc++ in C++20 mode (the ThreadSanitizer stage of scripts/test.sh builds with
# clang) rejects gemmi's cifdoc.hpp: cif::Block's inline constructor instantiates the constexpr
# ~vector<cif::Item> while Item is still incomplete ("arithmetic on a pointer to an incomplete
# type"); GCC accepts it. The sources that include gemmi's CIF document need nothing of C++20,
# so under clang they alone are compiled as C++17 (the last -std option wins).
if(CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  set_source_files_properties(src/io/mmcif_write.cpp src/io/pack_mmcif_read.cpp src/io/structure_edit.cpp src/io/structure_read.cpp
                              PROPERTIES COMPILE_OPTIONS -std=c++17)
endif()
target_include_directories(declash_engine PRIVATE ${GEMMI_INCLUDE_DIR}) # elements.cpp: gemmi's element table; superpose.cpp: its QCP
target_include_directories(declash_io PRIVATE ${GEMMI_INCLUDE_DIR})
# Debian's gemmi takes stb_sprintf from Debian's libstb-dev rather than its bundled copy, as
# Debian wants, and says so in a #warning wherever gemmi/sprintf.hpp is included: nothing of
# ours to fix, and it would hide real warnings in the build log.
set(DECLASH_NO_PREPROCESSOR_WARNINGS $<$<CXX_COMPILER_ID:GNU>:-Wno-cpp> $<$<CXX_COMPILER_ID:Clang>:-Wno-\#warnings>)
target_compile_options(declash_io PRIVATE ${DECLASH_NO_PREPROCESSOR_WARNINGS})
# nlohmann_json is public: the reports of runs.hpp are JSON objects.
target_link_libraries(declash_engine PUBLIC OpenMP::OpenMP_CXX glm::glm nlohmann_json::nlohmann_json PRIVATE fmt::fmt)
target_link_libraries(declash_io PRIVATE fmt::fmt ZLIB::ZLIB assimp::assimp)
target_link_libraries(declash_builders PRIVATE fmt::fmt)
target_link_libraries(declash_runs PRIVATE fmt::fmt)
# Runs over several processes (mpirun -np N declash vesicle ...; runs/distributed_solver.hpp):
# Debian's libopenmpi-dev. Without it declash is one process, as before.
option(DECLASH_MPI "Build the MPI runs when an MPI library is found" ON)
if(DECLASH_MPI)
  set(MPI_CXX_SKIP_MPICXX ON) # MPI's C API from C++; not the deprecated C++ bindings
  find_package(MPI COMPONENTS CXX)
  if(MPI_CXX_FOUND)
    target_link_libraries(declash_runs PRIVATE MPI::MPI_CXX)
    target_compile_definitions(declash_runs PRIVATE DECLASH_HAVE_MPI)
    set(DECLASH_HAVE_MPI_RUNS ON)
    message(STATUS "declash: MPI runs (${MPI_CXX_LIBRARY_VERSION_STRING})")
  else()
    message(STATUS "declash: no MPI found: one process only (install libopenmpi-dev)")
  endif()
endif()
# Everything above the layers (apps, python, tests, bench) sees every header.
add_library(declash_core INTERFACE)
target_include_directories(declash_core INTERFACE include)
target_link_libraries(declash_core INTERFACE declash_runs)


# ---- GPU backend (src/gpu/, declash/gpu_backend.hpp): OpenGL 4.5 compute through libepoxy,
# headless contexts through EGL (Debian: libepoxy-dev, libegl-dev; Mesa's llvmpipe runs it on
# the CPU). Without libepoxy it is not built and --backend gpu says so (exit 2).
option(DECLASH_GPU "Build the OpenGL compute backend when libepoxy is found" ON)
if(DECLASH_GPU)
  find_package(PkgConfig)
  if(PkgConfig_FOUND)
    pkg_check_modules(DECLASH_EPOXY IMPORTED_TARGET epoxy)
  endif()
  if(DECLASH_EPOXY_FOUND)
    add_library(declash_gpu STATIC src/gpu/egl_context.cpp src/gpu/gpu_solver.cpp src/gpu/kernels.cpp)
    declash_layer_view(gpu engine gpu)
    target_include_directories(declash_gpu PRIVATE ${CMAKE_BINARY_DIR}/layers/gpu)
    target_link_libraries(declash_gpu PUBLIC declash_engine PRIVATE PkgConfig::DECLASH_EPOXY)
    target_include_directories(declash_gpu INTERFACE include)
    target_compile_definitions(declash_gpu INTERFACE DECLASH_HAVE_GPU=1)
  else()
    message(STATUS "libepoxy not found (Debian: libepoxy-dev): the GPU backend is not built")
  endif()
endif()

# Every public header compiles on its own in its layer's view: a header that includes a higher
# layer (or forgets an include it needs) fails the build here.
set(header_check_sources "")
foreach(layer ${DECLASH_LAYERS})
  file(GLOB layer_headers RELATIVE ${CMAKE_SOURCE_DIR}/include ${CMAKE_SOURCE_DIR}/include/declash/${layer}/*.hpp)
  foreach(h ${layer_headers})
    string(REPLACE "/" "_" stem ${h})
    set(tu ${CMAKE_BINARY_DIR}/header_check/${stem}.cpp)
    file(CONFIGURE OUTPUT ${tu} CONTENT "#include \"${h}\"\n")
    set_source_files_properties(${tu} PROPERTIES INCLUDE_DIRECTORIES ${CMAKE_BINARY_DIR}/layers/${layer})
    list(APPEND header_check_sources ${tu})
  endforeach()
endforeach()
if(TARGET declash_gpu)
  file(GLOB gpu_headers RELATIVE ${CMAKE_SOURCE_DIR}/include ${CMAKE_SOURCE_DIR}/include/declash/gpu/*.hpp)
  foreach(h ${gpu_headers})
    string(REPLACE "/" "_" stem ${h})
    set(tu ${CMAKE_BINARY_DIR}/header_check/${stem}.cpp)
    file(CONFIGURE OUTPUT ${tu} CONTENT "#include \"${h}\"\n")
    set_source_files_properties(${tu} PROPERTIES INCLUDE_DIRECTORIES ${CMAKE_BINARY_DIR}/layers/gpu)
    list(APPEND header_check_sources ${tu})
  endforeach()
endif()
add_library(declash_header_check OBJECT ${header_check_sources})
target_link_libraries(declash_header_check PRIVATE glm::glm nlohmann_json::nlohmann_json)

# ---- Python module (python/CMakeLists.txt) --------------------------------------------------
# Debian's pybind11-dev ships the CMake config; the interpreter is Debian's /usr/bin/python3
# (the module must import there, on Debian's sys.path), unless Python_EXECUTABLE is given.
if(DECLASH_PYTHON)
  if(NOT Python_EXECUTABLE AND NOT PYTHON_EXECUTABLE AND EXISTS /usr/bin/python3)
    set(Python_EXECUTABLE /usr/bin/python3)
    set(PYTHON_EXECUTABLE /usr/bin/python3)
  endif()
  find_package(pybind11 CONFIG QUIET)
  if(pybind11_FOUND)
    # The module is a shared object: the static library it links must be position independent.
    foreach(layer ${DECLASH_LAYERS})
      set_target_properties(declash_${layer} PROPERTIES POSITION_INDEPENDENT_CODE ON)
    endforeach()
    add_subdirectory(python)
  else()
    message(STATUS "pybind11 not found (Debian: pybind11-dev): the Python module is not built")
  endif()
endif()

# ---- command-line tool --------------------------------------------------------------------
add_executable(declash
  apps/declash/main.cpp
  apps/declash/cli_common.cpp
  apps/declash/cli_backend.cpp
  apps/declash/cmd_vesicle.cpp
  apps/declash/cmd_check.cpp
  apps/declash/cmd_bench.cpp
  apps/declash/cmd_resolve.cpp
  apps/declash/cmd_pack.cpp
  apps/declash/cmd_bilayer.cpp
)
target_link_libraries(declash PRIVATE declash_core fmt::fmt CLI11::CLI11 nlohmann_json::nlohmann_json)
if(TARGET declash_gpu)
  target_link_libraries(declash PRIVATE declash_gpu)
endif()

# ---- viewer (apps/declash-view/CMakeLists.txt) ----------------------------------------------
add_subdirectory(apps/declash-view)

# ---- tests --------------------------------------------------------------------------------
if(DECLASH_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()

# ---- the write phase of every structure writer in MB/s (built, never run by the tests) -----
add_executable(declash_write_bench bench/write_throughput.cpp)
target_link_libraries(declash_write_bench PRIVATE declash_core)
# The hand-made number formats against the formatting they copy, on every float of their range.
add_executable(declash_number_text_check bench/number_text_exhaustive.cpp)
target_compile_options(declash_number_text_check PRIVATE ${DECLASH_NO_PREPROCESSOR_WARNINGS})
target_link_libraries(declash_number_text_check PRIVATE declash_core fmt::fmt)

# ---- micro-benchmarks (Google Benchmark; built, never run by the tests) -------------------
option(DECLASH_MICRO_BENCH "Build the Google Benchmark micro-benchmarks" ON)
if(DECLASH_MICRO_BENCH)
  find_package(benchmark QUIET)
  if(benchmark_FOUND)
    add_executable(declash_micro_bench bench/micro_kernels.cpp)
    target_link_libraries(declash_micro_bench PRIVATE declash_core benchmark::benchmark)
  else()
    message(STATUS "Google Benchmark not found: declash_micro_bench is not built")
  endif()
endif()
