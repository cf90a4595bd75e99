find_package(GTest REQUIRED)
include(GoogleTest)
add_executable(declash_tests
  test_main.cpp
  test_active_set.cpp
  test_assembly.cpp
  test_cell_grid.cpp
  test_constraints.cpp
  test_contacts.cpp
  test_gromacs.cpp
  test_io.cpp
  test_iteration_log.cpp
  test_lipid_mix.cpp
  test_neighbours.cpp
  test_output.cpp
  test_periodic.cpp
  test_pipeline.cpp
  test_preset.cpp
  test_radii.cpp
  test_sampling.cpp
  test_simd.cpp
  test_solver.cpp
  test_springs.cpp
  test_surface_mesh.cpp
  test_torsion_conformers.cpp
  test_triclinic.cpp
)
target_link_libraries(declash_tests PRIVATE declash_core GTest::gtest fmt::fmt)
target_compile_definitions(declash_tests PRIVATE DECLASH_TEST_DATA="${CMAKE_CURRENT_SOURCE_DIR}/data")
target_compile_options(declash_tests PRIVATE ${DECLASH_NO_PREPROCESSOR_WARNINGS}) # gemmi's stb note (CMakeLists.txt)
gtest_discover_tests(declash_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS unit)

# ---- the layers: a wrong-way include fails to build ----------------------------------------------
# For each ordered pair of layers, a probe that includes a higher layer's header and is compiled
# exactly as the lower layer's own sources are (its include directories and link dependencies)
# must fail to build (WILL_FAIL); the same header compiles in its own layer (declash_header_check,
# part of every build), so the failure is the layers' doing. The probes are not built by default;
# each test builds one (serially: they share the build tree).
foreach(pair engine:io engine:builders engine:runs io:builders io:runs builders:runs)
  string(REPLACE ":" ";" pair ${pair})
  list(GET pair 0 low)
  list(GET pair 1 high)
  file(GLOB high_headers RELATIVE ${CMAKE_SOURCE_DIR}/include ${CMAKE_SOURCE_DIR}/include/declash/${high}/*.hpp)
  list(GET high_headers 0 header)
  set(probe layer_probe_${low}_includes_${high})
  file(CONFIGURE OUTPUT ${CMAKE_BINARY_DIR}/layer_probes/${probe}.cpp CONTENT "#include \"${header}\"\n")
  add_library(${probe} OBJECT EXCLUDE_FROM_ALL ${CMAKE_BINARY_DIR}/layer_probes/${probe}.cpp)
  target_include_directories(${probe} PRIVATE $<TARGET_PROPERTY:declash_${low},INCLUDE_DIRECTORIES>)
  target_link_libraries(${probe} PRIVATE $<TARGET_PROPERTY:declash_${low},LINK_LIBRARIES>)
  add_test(NAME layers_${low}_cannot_include_${high}
           COMMAND ${CMAKE_COMMAND} --build ${CMAKE_BINARY_DIR} --target ${probe})
  set_tests_properties(layers_${low}_cannot_include_${high} PROPERTIES LABELS unit WILL_FAIL TRUE RUN_SERIAL TRUE TIMEOUT 300)
endforeach()

# ---- the GPU backend on the OpenGL driver EGL finds (Mesa's llvmpipe in CI) ----------------
# Label gpu, not unit: the sanitizer job (ctest -L unit) does not run Mesa under ASan; the
# release ctest of scripts/test.sh runs every label.
if(TARGET declash_gpu)
  add_executable(declash_gpu_tests test_main.cpp test_gpu.cpp)
  target_link_libraries(declash_gpu_tests PRIVATE declash_gpu declash_core GTest::gtest)
  gtest_discover_tests(declash_gpu_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS gpu TIMEOUT 600)
  # The command line with --backend gpu (tests/cli/gpu_test.sh). Exit 77 = skipped.
  foreach(case gpu_vesicle gpu_no_device gpu_refused gpu_bench)
    add_test(NAME cli_${case}
             COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/gpu_test.sh $<TARGET_FILE:declash> ${case})
    set_tests_properties(cli_${case} PROPERTIES LABELS "e2e;gpu" TIMEOUT 900 SKIP_RETURN_CODE 77)
  endforeach()
endif()

# ---- end-to-end tests of the declash command line (tests/cli/cli_test.sh) -----------------
# Exit 77 = skipped (the Debian POPC.pdb or python3-gemmi/scipy is absent).
foreach(case roundtrip check_finds_clashes determinism bad_input bench simd check_vdw_radii resolve_crowded_bpti resolve_remove_unresolved resolve_bad_input mixed_vesicle vesicle_water vesicle_protein vesicle_protein_water vesicle_protein_bad_input vesicle_openmm clashscore reading_bad_input output_streaming)
  add_test(NAME cli_${case}
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/cli_test.sh $<TARGET_FILE:declash> ${case})
  set_tests_properties(cli_${case} PROPERTIES LABELS e2e TIMEOUT 900 SKIP_RETURN_CODE 77)
endforeach()

# Runs over several processes (tests/cli/mpi_cases.sh), in a build with MPI only.
if(DECLASH_HAVE_MPI_RUNS)
  foreach(case mpi_vesicle mpi_vesicle_water mpi_pack mpi_bilayer mpi_failures)
    add_test(NAME cli_${case}
             COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/cli_test.sh $<TARGET_FILE:declash> ${case})
    set_tests_properties(cli_${case} PROPERTIES LABELS e2e TIMEOUT 900 SKIP_RETURN_CODE 77)
  endforeach()
endif()

# ---- declash bilayer (tests/cli/bilayer_test.sh; the OpenMM minimisation) -----------------
# Exit 77 = skipped (Debian's POPC patch, python3-gemmi/scipy or OpenMM's CPU platform absent).
foreach(case plain water water_file vdw protein asymmetric box counts determinism bad_input)
  add_test(NAME cli_bilayer_${case}
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/bilayer_test.sh $<TARGET_FILE:declash> ${case})
  set_tests_properties(cli_bilayer_${case} PROPERTIES LABELS e2e TIMEOUT 900 SKIP_RETURN_CODE 77)
endforeach()
# GROMACS output (tests/cli/gromacs_test.sh): grompp, pdb2gmx, a steepest-descent minimisation.
# Exit 77 = skipped (GROMACS or its charmm27.ff absent, or mdrun cannot run on this CPU).
# The minimisation (em) is labelled `manual`, which scripts/test.sh leaves out: Debian's mdrun
# needs the rdtscp instruction, which the development machine's CPU does not offer, so it has
# never run to its end here and its verdict is unknown (docs/bilayer.md); `ctest -L manual` runs it.
foreach(case grompp pdb2gmx em bad_input)
  add_test(NAME cli_gromacs_${case}
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/gromacs_test.sh $<TARGET_FILE:declash> ${case})
  set_tests_properties(cli_gromacs_${case} PROPERTIES LABELS e2e TIMEOUT 300 SKIP_RETURN_CODE 77)
endforeach()
set_tests_properties(cli_gromacs_em PROPERTIES LABELS manual)
add_test(NAME cli_bilayer_mixed
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/cli/bilayer_mixed.py $<TARGET_FILE:declash>)
set_tests_properties(cli_bilayer_mixed PROPERTIES LABELS e2e TIMEOUT 300 SKIP_RETURN_CODE 77)
add_test(NAME cli_bilayer_mmcif_openmm
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/cli/bilayer_mmcif_openmm.py $<TARGET_FILE:declash>)
set_tests_properties(cli_bilayer_mmcif_openmm PROPERTIES LABELS e2e TIMEOUT 300 SKIP_RETURN_CODE 77)
add_test(NAME cli_bilayer_openmm
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/cli/bilayer_openmm.py $<TARGET_FILE:declash>)
set_tests_properties(cli_bilayer_openmm PROPERTIES LABELS e2e TIMEOUT 900 SKIP_RETURN_CODE 77)
add_test(NAME cli_bilayer_openmm_as_written
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/cli/bilayer_openmm.py $<TARGET_FILE:declash> as_written)
set_tests_properties(cli_bilayer_openmm_as_written PROPERTIES LABELS e2e TIMEOUT 300 SKIP_RETURN_CODE 77)

# ---- Python module (tests/python, pytest): only when the module is built ------------------
if(TARGET _declash)
  add_test(NAME python_api
           COMMAND ${Python_EXECUTABLE} -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/python)
  set_tests_properties(python_api PROPERTIES LABELS e2e TIMEOUT 300
    ENVIRONMENT "PYTHONPATH=${CMAKE_BINARY_DIR}/python;DECLASH_CLI=$<TARGET_FILE:declash>")
endif()

# ---- declash-view (tests/view) -------------------------------------------------------------
add_subdirectory(view)

# ---- the independent pack checker's own tests (tools/test_pack_check.py: synthetic packings) --
add_test(NAME tools_pack_check_selftest COMMAND /usr/bin/python3 ${CMAKE_SOURCE_DIR}/tools/test_pack_check.py)
set_tests_properties(tools_pack_check_selftest PROPERTIES LABELS e2e TIMEOUT 300)

# ---- declash pack against Packmol's test suite (tests/cli/pack_test.sh) ----------------------
# Exit 77 = skipped (../shared/packmol-suite or python3-gemmi/scipy is absent).
foreach(case suite expected_failures conect determinism mmcif_entities stdin overfull bad_input
         formats_benzene2 formats_mixture formats_solvprotein formats_water_box_pbc
         rotation restart packmol21 writeout molarity triclinic flexible surface lipid_layers)
  add_test(NAME cli_pack_${case}
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/pack_test.sh $<TARGET_FILE:declash> ${case})
  set_tests_properties(cli_pack_${case} PROPERTIES LABELS e2e TIMEOUT 900 SKIP_RETURN_CODE 77)
endforeach()

# ---- the slowest tests first --------------------------------------------------------------
# ctest -j starts tests in decreasing COST. It learns the costs in Testing/Temporary/
# CTestCostData.txt, which a fresh clone (CI) lacks: there the slowest tests would start where
# they are defined, some last, and run on alone at the end of the stage. These are their
# seconds in a release run on the development machine (2 threads, ctest -j2); scripts/
# slowest_tests.sh lists them after every run. (A test's properties are set in the folder that
# adds it: the viewer's are in tests/view/CMakeLists.txt.)
foreach(cost cli_vesicle_protein_water=51 cli_bilayer_openmm=42 cli_vesicle_water=30
        cli_mpi_vesicle_water=21 cli_bilayer_counts=21 cli_bilayer_mixed=24
        cli_mpi_failures=19 python_api=16 cli_bilayer_box=15 cli_mpi_vesicle=15 cli_output_streaming=15
        cli_vesicle_protein=13 cli_pack_suite=11 cli_pack_flexible=11)
  string(REPLACE "=" ";" cost "${cost}")
  list(GET cost 0 name)
  list(GET cost 1 seconds)
  if(TEST ${name})
    set_tests_properties(${name} PROPERTIES COST ${seconds})
  endif()
endforeach()
