# The Python module `declash`: the compiled part _declash (pybind11) and the package around it,
# laid out in the build tree as build/python/declash/ so that PYTHONPATH=build/python imports it
# (the tests do) and scripts/install.sh copies that folder into Debian's site-packages.
# NO_EXTRAS: no link-time optimisation (the library it links is built without it) and no strip.
pybind11_add_module(_declash MODULE NO_EXTRAS declash_module.cpp)
target_link_libraries(_declash PRIVATE declash_core nlohmann_json::nlohmann_json)
set(DECLASH_PYTHON_PACKAGE_DIR ${CMAKE_CURRENT_BINARY_DIR}/declash)
set_target_properties(_declash PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${DECLASH_PYTHON_PACKAGE_DIR})

# The pure-Python files, copied next to the extension whenever they change.
set(DECLASH_PYTHON_COPIES "")
foreach(f __init__.py __init__.pyi py.typed)
  add_custom_command(OUTPUT ${DECLASH_PYTHON_PACKAGE_DIR}/${f}
    COMMAND ${CMAKE_COMMAND} -E copy ${CMAKE_CURRENT_SOURCE_DIR}/declash/${f} ${DECLASH_PYTHON_PACKAGE_DIR}/${f}
    DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/declash/${f})
  list(APPEND DECLASH_PYTHON_COPIES ${DECLASH_PYTHON_PACKAGE_DIR}/${f})
endforeach()
add_custom_target(declash_python_files ALL DEPENDS ${DECLASH_PYTHON_COPIES})
add_dependencies(_declash declash_python_files)
