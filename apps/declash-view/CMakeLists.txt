# declash-view: the interactive viewer and editor (GLFW, OpenGL 4.5 core via libepoxy, Dear ImGui).
# The solver worker, scene setup and camera (no OpenGL) are a library of their own, built and unit-tested
# always; the program itself only when its packages are found (DECLASH_VIEWER).

add_library(declash_view_model STATIC
  camera.cpp
  scene_setup.cpp
  solver_worker.cpp
)
target_include_directories(declash_view_model PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
find_package(Threads REQUIRED)
target_link_libraries(declash_view_model PUBLIC declash_core Threads::Threads PRIVATE fmt::fmt)

if(DECLASH_VIEWER)
  find_package(PkgConfig)
  if(PkgConfig_FOUND)
    pkg_check_modules(DECLASH_VIEW_GL IMPORTED_TARGET imgui glfw3 epoxy)
  endif()
  if(DECLASH_VIEW_GL_FOUND)
    # The OpenGL drawing, shared by the program and its render test (tests/view).
    add_library(declash_view_gl STATIC renderer.cpp shaders.cpp offscreen.cpp)
    target_link_libraries(declash_view_gl PUBLIC declash_view_model PkgConfig::DECLASH_VIEW_GL)
    add_executable(declash-view main.cpp viewer_app.cpp)
    target_link_libraries(declash-view PRIVATE declash_view_gl fmt::fmt CLI11::CLI11 ${CMAKE_DL_LIBS})
    if(TARGET declash_gpu) # --backend gpu: the GpuSolver in the window's context
      target_sources(declash-view PRIVATE gpu_driver.cpp)
      target_link_libraries(declash-view PRIVATE declash_gpu)
    endif()
  else()
    message(STATUS "declash-view is not built: install libglfw3-dev libimgui-dev libepoxy-dev "
                   "(or configure with -DDECLASH_VIEWER=OFF to silence this)")
  endif()
endif()
