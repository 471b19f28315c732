pkg_check_modules(CMOCKA REQUIRED IMPORTED_TARGET cmocka)

# Tests through the public C API, against the shared library.
foreach(t api params render presets)
  add_executable(test_${t} test_${t}.c)
  target_link_libraries(test_${t} PRIVATE flame3d PkgConfig::CMOCKA m)
  target_compile_options(test_${t} PRIVATE ${FLAME_WARNINGS})
  add_test(NAME ${t} COMMAND test_${t})
endforeach()

# Scene files, and the example of docs/scenes.md.
add_executable(test_scene test_scene.c)
target_link_libraries(test_scene PRIVATE flame3d PkgConfig::CMOCKA m)
target_compile_options(test_scene PRIVATE ${FLAME_WARNINGS})
add_test(NAME scene COMMAND test_scene ${CMAKE_SOURCE_DIR}/docs/scenes.md)

# The CPU renderer against OSMesa (an independent rasteriser) on the same mesh.
pkg_check_modules(OSMESA_T REQUIRED IMPORTED_TARGET osmesa)
add_executable(test_oracle test_oracle.c)
target_link_libraries(test_oracle PRIVATE flame3d PkgConfig::CMOCKA PkgConfig::OSMESA_T m)
target_compile_options(test_oracle PRIVATE ${FLAME_WARNINGS})
add_test(NAME oracle COMMAND test_oracle)

# Tests of the internals (C++), against the static library.
foreach(t vortex particles interaction raster effects)
  add_executable(test_${t} test_${t}.cpp)
  target_link_libraries(test_${t} PRIVATE flame3d_static PkgConfig::CMOCKA)
  target_include_directories(test_${t} PRIVATE ${CMAKE_SOURCE_DIR}/src ${RANDOM123_INCLUDE_DIR})
  target_compile_options(test_${t} PRIVATE ${FLAME_WARNINGS})
  add_test(NAME ${t} COMMAND test_${t})
endforeach()

# The header is C99 -pedantic and C++: compiling these is the test.
add_library(header_c99 OBJECT header_c99.c)
target_compile_options(header_c99 PRIVATE -std=c99 -pedantic-errors -Wall -Wextra -Werror)
target_include_directories(header_c99 PRIVATE ${CMAKE_SOURCE_DIR}/include)
add_library(header_cxx OBJECT header_cxx.cpp)
target_compile_options(header_cxx PRIVATE -std=c++11 -pedantic-errors -Wall -Wextra -Werror)
target_include_directories(header_cxx PRIVATE ${CMAKE_SOURCE_DIR}/include)
add_executable(test_header header_main.c $<TARGET_OBJECTS:header_c99> $<TARGET_OBJECTS:header_cxx>)
set_target_properties(test_header PROPERTIES LINKER_LANGUAGE CXX)
target_link_libraries(test_header PRIVATE flame3d)
add_test(NAME header COMMAND test_header)

# The shared library exports flame_* and nothing else.
add_test(NAME symbols COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/check_symbols.sh $<TARGET_FILE:flame3d>)

# The demo runs, both renderers, and writes frames and a sheet.
if(FLAME_BUILD_DEMO)
  add_test(NAME demo_smoke COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/demo_smoke.sh
           $<TARGET_FILE:flame_demo> ${CMAKE_CURRENT_BINARY_DIR}/demo_smoke)
endif()

# The Python binding's unittest suite, against this build's library.
find_program(PYTHON3 python3)
if(PYTHON3)
  add_test(NAME python COMMAND ${PYTHON3} -m unittest discover -s ${CMAKE_SOURCE_DIR}/bindings/python/tests -v)
  set_tests_properties(python PROPERTIES ENVIRONMENT
    "FLAME3D_LIBRARY=$<TARGET_FILE:flame3d>;PYTHONPATH=${CMAKE_SOURCE_DIR}/bindings/python")
endif()

# ---- embedding (issue 6) ----------------------------------------------------
# The C++ wrapper (include/flame3d.hpp) against the shared library, with the
# project's warnings as a user's code would build it.
add_executable(test_cxx test_cxx.cpp)
target_link_libraries(test_cxx PRIVATE flame3d)
target_compile_options(test_cxx PRIVATE ${FLAME_WARNINGS} -pedantic-errors)
add_test(NAME cxx COMMAND test_cxx)

