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
target_include_directories(test_oracle PRIVATE ${CMAKE_SOURCE_DIR}/demo)
target_compile_options(test_oracle PRIVATE ${FLAME_WARNINGS})
add_test(NAME oracle COMMAND test_oracle)

# Tests of the internals (C++), against the static library.
foreach(t vortex particles interaction raster splat_raster effects accuracy tasks)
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

# A 0.1 binary (a copy of the 0.1 structs, no flame3d.h) against this library.
add_executable(test_abi_0_1 test_abi_0_1.c)
target_link_libraries(test_abi_0_1 PRIVATE flame3d PkgConfig::CMOCKA)
target_compile_options(test_abi_0_1 PRIVATE ${FLAME_WARNINGS})
add_test(NAME abi_0_1 COMMAND test_abi_0_1 --skip test_config_init_0_1)
# flame_config_init on a 0.1 binary's 24-byte flame_config must not write past it.
add_test(NAME abi_0_1_config_init COMMAND test_abi_0_1 --only test_config_init_0_1)

# The exported symbols against the committed list abi/flame3d.symbols.
add_test(NAME abi_symbols COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/check_abi.sh symbols
         $<TARGET_FILE:flame3d> ${CMAKE_SOURCE_DIR}/abi/flame3d.symbols)

# abidiff against the released 0.1 ABI (needs the debug info of RelWithDebInfo,
# which make test builds; skipped, exit 77, without it). Its self-test feeds
# the checker doctored baselines: an addition must pass, a removal and a
# retyped parameter must fail.
add_test(NAME abi_abidiff COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/check_abi.sh abidiff
         $<TARGET_FILE:flame3d> ${CMAKE_SOURCE_DIR}/abi/flame3d-0.1.abi
         ${CMAKE_SOURCE_DIR}/include ${CMAKE_SOURCE_DIR}/abi/flame3d.abignore)
add_test(NAME abi_abidiff_selftest COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/check_abi_selftest.sh
         $<TARGET_FILE:flame3d> ${CMAKE_SOURCE_DIR})
set_tests_properties(abi_abidiff abi_abidiff_selftest PROPERTIES SKIP_RETURN_CODE 77)

# Four handles on four threads equal the same work done serially.
find_package(Threads REQUIRED)
add_executable(test_threads test_threads.c)
target_link_libraries(test_threads PRIVATE flame3d PkgConfig::CMOCKA Threads::Threads)
target_compile_options(test_threads PRIVATE ${FLAME_WARNINGS})
add_test(NAME threads COMMAND test_threads)

# One handle's work split over 1, 2, 3 pool threads and two host task systems
# gives the same particles, images and counters bit for bit.
add_executable(test_parallel test_parallel.c)
target_link_libraries(test_parallel PRIVATE flame3d PkgConfig::CMOCKA Threads::Threads m)
target_compile_options(test_parallel PRIVATE ${FLAME_WARNINGS})
add_test(NAME parallel COMMAND test_parallel)

# ... and under ThreadSanitizer: the library's sources and the test compiled
# into one -fsanitize=thread executable (no sub-build, so no second configure).
include(CheckCSourceCompiles)
set(CMAKE_REQUIRED_FLAGS -fsanitize=thread)
set(CMAKE_REQUIRED_LINK_OPTIONS -fsanitize=thread)
check_c_source_compiles("int main(void) { return 0; }" FLAME_HAVE_TSAN)
unset(CMAKE_REQUIRED_FLAGS)
unset(CMAKE_REQUIRED_LINK_OPTIONS)
option(FLAME_TSAN_TEST "Build and run test_threads under ThreadSanitizer" ${FLAME_HAVE_TSAN})
if(FLAME_TSAN_TEST)
  # The library's sources as its object library lists them (relative to the
  # top directory, or absolute for generated ones, made by flame3d_objects).
  get_target_property(_flame_srcs flame3d_objects SOURCES)
  set(FLAME_TSAN_SOURCES)
  foreach(_src IN LISTS _flame_srcs)
    if(IS_ABSOLUTE "${_src}")
      set_source_files_properties(${_src} PROPERTIES GENERATED TRUE)
      list(APPEND FLAME_TSAN_SOURCES ${_src})
    else()
      list(APPEND FLAME_TSAN_SOURCES ${CMAKE_SOURCE_DIR}/${_src})
    endif()
  endforeach()
  # Source properties are per directory: the kernels' flags again here (the
  # vortex kernel's -ffp-contract=off keeps its instruction sets alike).
  set_source_files_properties(${CMAKE_SOURCE_DIR}/src/interaction_kernel.cpp PROPERTIES
    COMPILE_OPTIONS -fno-math-errno)
  set_source_files_properties(${CMAKE_SOURCE_DIR}/src/vortex_kernel.cpp PROPERTIES
    COMPILE_OPTIONS "-fno-math-errno;-fno-trapping-math;-ffp-contract=off;$<$<CXX_COMPILER_ID:GNU>:-fno-thread-jumps>")
  # The thread tests: handles on several threads, one handle's work on the
  # pool's and a host's threads, and the pool alone.
  foreach(t threads parallel tasks)
    set(_test_src test_${t}.c)
    if(t STREQUAL "tasks")
      set(_test_src test_${t}.cpp)  # the pool itself, its threads waking and sleeping
    endif()
    add_executable(test_${t}_tsan ${_test_src} ${FLAME_TSAN_SOURCES})
    add_dependencies(test_${t}_tsan flame3d_objects)
    # The library's include directories and definitions, whatever they become.
    target_include_directories(test_${t}_tsan PRIVATE
      $<TARGET_PROPERTY:flame3d_objects,INCLUDE_DIRECTORIES>)
    target_compile_definitions(test_${t}_tsan PRIVATE
      $<TARGET_PROPERTY:flame3d_objects,COMPILE_DEFINITIONS>)
    # -O1 keeps TSan's slowdown small; its reports need no more.
    target_compile_options(test_${t}_tsan PRIVATE -fsanitize=thread -g -O1)
    target_link_options(test_${t}_tsan PRIVATE -fsanitize=thread)
    target_link_libraries(test_${t}_tsan PRIVATE PkgConfig::CMOCKA Threads::Threads m)
    set_target_properties(test_${t}_tsan PROPERTIES LINKER_LANGUAGE CXX)
    add_test(NAME ${t}_tsan COMMAND test_${t}_tsan)
    set_tests_properties(${t}_tsan PROPERTIES ENVIRONMENT
      "TSAN_OPTIONS=halt_on_error=1 exitcode=66 second_deadlock_stack=1")
  endforeach()
endif()

# The LuaJIT binding: its cdef against the header (text only), then its test
# against this build's library. Skipped (77) when luajit is missing; make
# installs it (DEPS_EMBED).
find_program(LUAJIT luajit)
if(LUAJIT)
  set(FLAME_LUA ${LUAJIT})
else()
  set(FLAME_LUA sh -c "echo 'luajit not found: install the Debian package luajit'; exit 77")
endif()
add_test(NAME lua_cdef COMMAND ${FLAME_LUA} ${CMAKE_SOURCE_DIR}/bindings/lua/test_cdef.lua
         ${CMAKE_SOURCE_DIR}/include/flame3d.h ${CMAKE_SOURCE_DIR}/bindings/lua/flame3d.lua)
add_test(NAME lua COMMAND ${FLAME_LUA} ${CMAKE_SOURCE_DIR}/bindings/lua/test_flame3d.lua)
set_tests_properties(lua PROPERTIES ENVIRONMENT "FLAME3D_LIBRARY=$<TARGET_FILE:flame3d>")
set_tests_properties(lua_cdef lua PROPERTIES SKIP_RETURN_CODE 77)

# Install into a temporary prefix; build and run a C consumer (pkg-config) and
# a C++ one (find_package) against it.
add_test(NAME install COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/install_test.sh
         ${CMAKE_BINARY_DIR} ${CMAKE_SOURCE_DIR} ${CMAKE_COMMAND}
         ${CMAKE_C_COMPILER} ${CMAKE_CXX_COMPILER})

# ---- hard cases (issue 4) ----
# docs/hard-cases.md: each case of the catalogue and the test that shows it.
foreach(t hard_cases property)
  add_executable(test_${t} test_${t}.c)
  target_link_libraries(test_${t} PRIVATE flame3d PkgConfig::CMOCKA m)
  target_compile_options(test_${t} PRIVATE ${FLAME_WARNINGS})
  add_test(NAME ${t} COMMAND test_${t})
endforeach()
add_executable(test_hard_internals test_hard_internals.cpp)
target_link_libraries(test_hard_internals PRIVATE flame3d_static PkgConfig::CMOCKA)
target_include_directories(test_hard_internals PRIVATE ${CMAKE_SOURCE_DIR}/src ${RANDOM123_INCLUDE_DIR})
target_compile_options(test_hard_internals PRIVATE ${FLAME_WARNINGS})
add_test(NAME hard_internals COMMAND test_hard_internals)

# Each fuzz target's seed corpus and every input the fuzzer found a bug with,
# replayed through fuzz/*.cpp without libFuzzer (make fuzz runs the fuzzers).
foreach(t fuzz_api fuzz_scene)
  add_executable(${t}_replay ${CMAKE_SOURCE_DIR}/fuzz/${t}.cpp ${CMAKE_SOURCE_DIR}/fuzz/replay.cpp)
  target_link_libraries(${t}_replay PRIVATE flame3d)
  target_compile_options(${t}_replay PRIVATE ${FLAME_WARNINGS})
  add_test(NAME ${t}_corpus COMMAND ${t}_replay ${CMAKE_SOURCE_DIR}/fuzz/corpus/${t})
endforeach()

# FLAME_HARD_SANITIZE: this build is instrumented (make test's build-asan).
option(FLAME_HARD_SANITIZE "This build is instrumented with ASan/UBSan" OFF)
if(FLAME_HARD_SANITIZE)
  # 2,500 random scenes here (10,000 in the other builds): a flame's creation
  # costs ASan far more than its short run.
  set_tests_properties(property PROPERTIES ENVIRONMENT "FLAME_PROPERTY_SCENES=2500")
  # The install test builds consumers with plain cc against the installed
  # (instrumented) libraries: they cannot link without the sanitizer flags,
  # so it is left to the other builds.
  if(TEST install)
    set_tests_properties(install PROPERTIES DISABLED TRUE)
  endif()
  # An uninstrumented program loading the instrumented library (python,
  # luajit) needs the sanitizer runtime loaded first; their own leaks at exit
  # are not ours: no leak check there.
  if(CMAKE_C_COMPILER_ID STREQUAL "Clang")
    set(FLAME_ASAN_RUNTIME libclang_rt.asan-${CMAKE_SYSTEM_PROCESSOR}.so)  # -shared-libasan
  else()
    set(FLAME_ASAN_RUNTIME libasan.so)
  endif()
  execute_process(COMMAND ${CMAKE_C_COMPILER} -print-file-name=${FLAME_ASAN_RUNTIME}
                  OUTPUT_VARIABLE FLAME_LIBASAN OUTPUT_STRIP_TRAILING_WHITESPACE)
  foreach(t python lua)
    if(TEST ${t} AND CMAKE_VERSION VERSION_GREATER_EQUAL 3.22)
      set_property(TEST ${t} APPEND PROPERTY ENVIRONMENT_MODIFICATION
                   "LD_PRELOAD=set:${FLAME_LIBASAN}" "ASAN_OPTIONS=string_append::detect_leaks=0")
    elseif(TEST ${t})
      set_tests_properties(${t} PROPERTIES DISABLED TRUE)  # no ENVIRONMENT_MODIFICATION
    endif()
  endforeach()
else()
  # Step and render allocate nothing: counted by replacing the global
  # allocation functions, which the sanitizer runtime owns in that build.
  add_executable(test_alloc test_alloc.cpp)
  target_link_libraries(test_alloc PRIVATE flame3d_static PkgConfig::CMOCKA)
  target_include_directories(test_alloc PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_options(test_alloc PRIVATE ${FLAME_WARNINGS})
  add_test(NAME alloc COMMAND test_alloc)

  # The demo under valgrind memcheck, a few frames of each renderer: any error
  # or definite leak fails (tests/valgrind.supp: Mesa's own leaks only). Not in
  # the sanitizer build: valgrind cannot run ASan binaries.
  find_program(VALGRIND valgrind)
  if(VALGRIND AND FLAME_BUILD_DEMO)
    foreach(r cpu gl)
      add_test(NAME valgrind_demo_${r} COMMAND ${VALGRIND} -q --error-exitcode=1
               --leak-check=full --errors-for-leak-kinds=definite,indirect
               --suppressions=${CMAKE_CURRENT_SOURCE_DIR}/valgrind.supp
               $<TARGET_FILE:flame_demo> --renderer ${r} --frames 3 --size 64x48
               --out ${CMAKE_CURRENT_BINARY_DIR}/valgrind_demo_${r})
    endforeach()
  endif()
endif()
