find_package(GTest REQUIRED)
include(GoogleTest)
add_executable(declash_tests
  test_main.cpp
  test_cell_grid.cpp
  test_contacts.cpp
  test_io.cpp
  test_preset.cpp
  test_sampling.cpp
  test_solver.cpp
  test_springs.cpp
)
target_link_libraries(declash_tests PRIVATE declash_core GTest::gtest)
gtest_discover_tests(declash_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS unit)
