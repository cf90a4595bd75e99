find_package(GTest REQUIRED)
include(GoogleTest)
add_executable(declash_tests
  test_main.cpp
  test_assembly.cpp
  test_cell_grid.cpp
  test_constraints.cpp
  test_contacts.cpp
  test_io.cpp
  test_lipid_mix.cpp
  test_periodic.cpp
  test_pipeline.cpp
  test_preset.cpp
  test_radii.cpp
  test_sampling.cpp
  test_solver.cpp
  test_springs.cpp
)
target_link_libraries(declash_tests PRIVATE declash_core GTest::gtest)
gtest_discover_tests(declash_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS unit)

# ---- the layers: a wrong-way include fails to compile (tests/layers_test.sh) -------------------
add_test(NAME layers_enforced
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/layers_test.sh ${CMAKE_CXX_COMPILER} ${CMAKE_BINARY_DIR} ${CMAKE_SOURCE_DIR})
set_tests_properties(layers_enforced PROPERTIES LABELS unit TIMEOUT 300)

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
foreach(case roundtrip check_finds_clashes determinism bad_input bench check_vdw_radii resolve_crowded_bpti resolve_bad_input mixed_vesicle clashscore reading_bad_input)
  add_test(NAME cli_${case}
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/cli_test.sh $<TARGET_FILE:declash> ${case})
  set_tests_properties(cli_${case} PROPERTIES LABELS e2e TIMEOUT 900 SKIP_RETURN_CODE 77)
endforeach()

# ---- declash bilayer (tests/cli/bilayer_test.sh; the OpenMM minimisation) -----------------
# Exit 77 = skipped (Debian's POPC patch, python3-gemmi/scipy or OpenMM's CPU platform absent).
foreach(case plain water protein asymmetric determinism bad_input)
  add_test(NAME cli_bilayer_${case}
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/bilayer_test.sh $<TARGET_FILE:declash> ${case})
  set_tests_properties(cli_bilayer_${case} PROPERTIES LABELS e2e TIMEOUT 900 SKIP_RETURN_CODE 77)
endforeach()
add_test(NAME cli_bilayer_openmm
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/cli/bilayer_openmm.py $<TARGET_FILE:declash>)
set_tests_properties(cli_bilayer_openmm PROPERTIES LABELS e2e TIMEOUT 900 SKIP_RETURN_CODE 77)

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
foreach(case suite expected_failures conect determinism mmcif_entities stdin overfull bad_input)
  add_test(NAME cli_pack_${case}
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/pack_test.sh $<TARGET_FILE:declash> ${case})
  set_tests_properties(cli_pack_${case} PROPERTIES LABELS e2e TIMEOUT 900 SKIP_RETURN_CODE 77)
endforeach()
