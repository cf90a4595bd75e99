# Tests of declash-view: unit tests of its solver worker and scene setup (no OpenGL, always
# built), and end-to-end tests of the program under xvfb-run with Mesa's llvmpipe
# (tests/view/view_test.sh; exit 77 = skipped when xvfb-run or the POPC file is absent).
add_executable(declash_view_tests ../test_main.cpp test_camera.cpp test_solver_worker.cpp)
target_link_libraries(declash_view_tests PRIVATE declash_view_model GTest::gtest)
gtest_discover_tests(declash_view_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS unit)

if(TARGET declash-view)
  # Presses keys in the viewer's window (interactive_keys); needs Xlib (libx11-dev).
  find_package(X11)
  set(send_keys "")
  if(X11_FOUND)
    add_executable(x11_send_keys x11_send_keys.cpp)
    target_link_libraries(x11_send_keys PRIVATE X11::X11)
    set(send_keys "X11_SEND_KEYS=$<TARGET_FILE:x11_send_keys>")
  endif()
  foreach(case frames_show_state preset_matches_cli interactive_closes_cleanly interactive_keys
          bad_input)
    add_test(NAME view_${case}
             COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/view_test.sh $<TARGET_FILE:declash-view>
                     $<TARGET_FILE:declash> ${case})
    set_tests_properties(view_${case} PROPERTIES LABELS e2e TIMEOUT 600 SKIP_RETURN_CODE 77
                         ENVIRONMENT "${send_keys}")
  endforeach()
  # The slowest first, also on a fresh clone (tests/CMakeLists.txt, "the slowest tests first").
  set_tests_properties(view_interactive_keys PROPERTIES COST 23)
  set_tests_properties(view_interactive_closes_cleanly PROPERTIES COST 12)
  if(TARGET declash_gpu) # --backend gpu (llvmpipe under xvfb-run)
    add_test(NAME view_gpu_backend
             COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/view_test.sh $<TARGET_FILE:declash-view>
                     $<TARGET_FILE:declash> gpu_backend)
    set_tests_properties(view_gpu_backend PROPERTIES LABELS "e2e;gpu" TIMEOUT 600 SKIP_RETURN_CODE 77)
  endif()
endif()

# Pixel test of the sphere impostors against a CPU ray tracer (needs a display: xvfb-run).
if(TARGET declash_view_gl)
  add_executable(declash_view_render_test test_render.cpp)
  target_link_libraries(declash_view_render_test PRIVATE declash_view_gl GTest::gtest)
  add_test(NAME view_render_matches_ray_tracer
           COMMAND bash -c "command -v xvfb-run >/dev/null || { [ \"$CI\" = true ] && { echo 'FAIL: xvfb-run is needed in CI'; exit 1; }; echo 'SKIP: xvfb-run is absent'; exit 77; }; LIBGL_ALWAYS_SOFTWARE=1 xvfb-run -a -s '-screen 0 1280x1024x24' \"$0\"" $<TARGET_FILE:declash_view_render_test>)
  set_tests_properties(view_render_matches_ray_tracer PROPERTIES LABELS e2e TIMEOUT 300 SKIP_RETURN_CODE 77)
endif()
