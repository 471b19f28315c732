cmake_minimum_required(VERSION 3.16)
project(flame3d VERSION 0.4.0 LANGUAGES C CXX)

option(FLAME_WERROR "Treat warnings as errors" OFF)
option(FLAME_BUILD_TESTS "Build the cmocka tests" ON)
option(FLAME_BUILD_DEMO "Build the OSMesa demo" ON)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

set(CMAKE_C_STANDARD 99)
set(CMAKE_C_STANDARD_REQUIRED ON)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)

set(FLAME_WARNINGS -Wall -Wextra -Wshadow -Wconversion -Wno-sign-conversion)
if(FLAME_WERROR)
  list(APPEND FLAME_WARNINGS -Werror)
endif()

include(GNUInstallDirs)
find_package(PkgConfig REQUIRED)

# Random123 is header-only (Debian librandom123-dev): a build-time dependency only.
find_path(RANDOM123_INCLUDE_DIR Random123/philox.h REQUIRED)
# toml++ (Debian libtomlplusplus-dev) reads scene files: header-only as well.
find_path(TOMLPP_INCLUDE_DIR toml++/toml.h REQUIRED)

# The presets are the scene files of scenes/, embedded as text at build time.
set(FLAME_SCENES
  ${CMAKE_CURRENT_SOURCE_DIR}/scenes/candle.toml
  ${CMAKE_CURRENT_SOURCE_DIR}/scenes/bonfire.toml
  ${CMAKE_CURRENT_SOURCE_DIR}/scenes/torch.toml
  ${CMAKE_CURRENT_SOURCE_DIR}/scenes/gas_burner.toml
  ${CMAKE_CURRENT_SOURCE_DIR}/scenes/wall.toml
  ${CMAKE_CURRENT_SOURCE_DIR}/scenes/flat.toml
)
set(FLAME_SCENES_CPP ${CMAKE_CURRENT_BINARY_DIR}/presets_embedded.cpp)
add_custom_command(OUTPUT ${FLAME_SCENES_CPP}
  COMMAND ${CMAKE_COMMAND} "-DSCENES=${FLAME_SCENES}" -DOUT=${FLAME_SCENES_CPP}
          -P ${CMAKE_CURRENT_SOURCE_DIR}/cmake/embed_scenes.cmake
  DEPENDS ${FLAME_SCENES} ${CMAKE_CURRENT_SOURCE_DIR}/cmake/embed_scenes.cmake
  COMMENT "Embedding the scene files of the presets" VERBATIM)

# ---- the library -----------------------------------------------------------
set(FLAME_SOURCES
  src/api.cpp
  src/barnes_hut.cpp
  src/buoyancy.cpp
  src/camera.cpp
  src/census.cpp
  src/compact.cpp
  src/emitter.cpp
  src/interaction.cpp
  src/interaction_avx512.cpp
  src/interaction_kernel.cpp
  src/memory.cpp
  src/message.cpp
  src/params.cpp
  src/presets.cpp
  src/rasterizer.cpp
  src/render.cpp
  src/scene_file.cpp
  ${FLAME_SCENES_CPP}
  src/simulation.cpp
  src/splat.cpp
  src/splat_raster.cpp
  src/tasks.cpp
  src/vortex_field.cpp
  src/vortex_grid.cpp
  src/vortex_kernel.cpp
)

# The portable interaction kernel vectorises only when sqrt need not set errno
# (its argument is never negative).
set_source_files_properties(src/interaction_kernel.cpp PROPERTIES COMPILE_OPTIONS -fno-math-errno)
# So does the vortex kernel's; it contracts nothing into fma, so that its
# baseline, AVX2 and AVX-512 builds round alike (src/vortex_kernel.hpp);
# -fno-trapping-math lets GCC if-convert the profile's cases (values are the
# same) and -fno-thread-jumps keeps GCC from splitting them into paths first.
set_source_files_properties(src/vortex_kernel.cpp PROPERTIES COMPILE_OPTIONS
  "-fno-math-errno;-fno-trapping-math;-ffp-contract=off;$<$<CXX_COMPILER_ID:GNU>:-fno-thread-jumps>")
# The Barnes-Hut walk tests cells in vectors and one at a time: contracting
# neither into fma keeps their decisions the same (src/barnes_hut.cpp).
set_source_files_properties(src/barnes_hut.cpp PROPERTIES COMPILE_OPTIONS -ffp-contract=off)
# The splat set-up snaps a rim in vectors and one vertex at a time (and the
# triangle path's vertices by the same scalar code): neither contracted, the
# same integers with any compiler (test_setup_vector_vs_scalar). The kernels'
# fused multiply-adds are written out.
set_source_files_properties(src/splat_raster.cpp PROPERTIES COMPILE_OPTIONS -ffp-contract=off)

# The emitter's births go eight at a time in AVX-512 where the CPU has it
# and one at a time otherwise, alike bit for bit: neither contracted into fma
# (src/emitter.cpp).
set_source_files_properties(src/emitter.cpp PROPERTIES COMPILE_OPTIONS -ffp-contract=off)
# So does the buoyancy's temperature (its own exp), in vectors and one at a
# time (src/buoyancy.cpp).
set_source_files_properties(src/buoyancy.cpp PROPERTIES COMPILE_OPTIONS -ffp-contract=off)

# One object library, linked into both the shared and the static library.
add_library(flame3d_objects OBJECT ${FLAME_SOURCES})
target_include_directories(flame3d_objects
  PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src ${RANDOM123_INCLUDE_DIR} ${TOMLPP_INCLUDE_DIR})
target_compile_definitions(flame3d_objects PRIVATE FLAME_BUILDING)
target_compile_options(flame3d_objects PRIVATE ${FLAME_WARNINGS})
set_target_properties(flame3d_objects PROPERTIES
  CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)

add_library(flame3d SHARED $<TARGET_OBJECTS:flame3d_objects>)
# The built-in task pool (src/tasks.cpp) runs on std::thread.
find_package(Threads REQUIRED)
target_link_libraries(flame3d PRIVATE Threads::Threads)
target_include_directories(flame3d PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
set_target_properties(flame3d PROPERTIES
  VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR}
  LINK_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/flame3d.map)
target_link_options(flame3d PRIVATE
  -Wl,--version-script=${CMAKE_CURRENT_SOURCE_DIR}/src/flame3d.map -Wl,--no-undefined)

add_library(flame3d_static STATIC $<TARGET_OBJECTS:flame3d_objects>)
target_include_directories(flame3d_static PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
set_target_properties(flame3d_static PROPERTIES OUTPUT_NAME flame3d)
target_link_libraries(flame3d_static PUBLIC Threads::Threads)

install(TARGETS flame3d flame3d_static
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(FILES include/flame3d.h DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})

# ---- the demo ---------------------------------------------------------------
if(FLAME_BUILD_DEMO)
  pkg_check_modules(OSMESA REQUIRED IMPORTED_TARGET osmesa)
  pkg_check_modules(PNG REQUIRED IMPORTED_TARGET libpng)
  add_executable(flame_demo demo/flame_demo.c demo/png_write.c)
  # -lOSMesa alone: with -lGL first, GL calls go to glvnd and do nothing.
  target_link_libraries(flame_demo PRIVATE flame3d PkgConfig::OSMESA PkgConfig::PNG m)
  target_compile_options(flame_demo PRIVATE ${FLAME_WARNINGS})
endif()

# ---- benchmarks (make bench) ---------------------------------------------------
option(FLAME_BUILD_BENCH "Build the benchmarks" ON)
if(FLAME_BUILD_BENCH)
  add_executable(bench_effects bench/bench_effects.cpp)
  target_link_libraries(bench_effects PRIVATE flame3d_static)
  target_include_directories(bench_effects PRIVATE src ${RANDOM123_INCLUDE_DIR})
  target_compile_options(bench_effects PRIVATE ${FLAME_WARNINGS})
  # The interaction's kernels: exact sum and Barnes-Hut (issue 7).
  add_executable(bench_interaction bench/bench_interaction.cpp)
  target_link_libraries(bench_interaction PRIVATE flame3d_static)
  target_include_directories(bench_interaction PRIVATE src)
  target_compile_options(bench_interaction PRIVATE ${FLAME_WARNINGS})
  # make bench-accuracy: what accuracy costs (docs/accuracy.md)
  add_executable(bench_accuracy bench/accuracy.cpp)
  target_link_libraries(bench_accuracy PRIVATE flame3d_static Threads::Threads)
  target_include_directories(bench_accuracy PRIVATE src ${RANDOM123_INCLUDE_DIR})
  target_compile_options(bench_accuracy PRIVATE ${FLAME_WARNINGS})
  # make bench: the cost of each part against N (docs/performance.md)
  add_executable(bench_scaling bench/bench_scaling.cpp)
  target_link_libraries(bench_scaling PRIVATE flame3d Threads::Threads)
  target_compile_options(bench_scaling PRIVATE ${FLAME_WARNINGS})
  # Two builds' libraries side by side in one process (not run by make bench).
  add_executable(bench_ab bench/bench_ab.cpp)
  target_include_directories(bench_ab PRIVATE include)
  target_link_libraries(bench_ab PRIVATE ${CMAKE_DL_LIBS})
  target_compile_options(bench_ab PRIVATE ${FLAME_WARNINGS})
  # The CPU renderer against llvmpipe on the same mesh (issue 7).
  if(NOT TARGET PkgConfig::OSMESA)
    pkg_check_modules(OSMESA REQUIRED IMPORTED_TARGET osmesa)
  endif()
  add_executable(bench_render bench/bench_render.c)
  # -lOSMesa alone, as the demo: with -lGL first, GL calls go to glvnd.
  target_link_libraries(bench_render PRIVATE flame3d PkgConfig::OSMESA m)
  target_include_directories(bench_render PRIVATE demo)
  target_compile_options(bench_render PRIVATE ${FLAME_WARNINGS})
endif()

# ---- tests ------------------------------------------------------------------
if(FLAME_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()

# ---- embedding (issue 6) ----------------------------------------------------
# Installed with the libraries: the C++ wrapper, a pkg-config file and a CMake
# package (find_package(flame3d) -> flame3d::flame3d, flame3d::flame3d_static).
install(FILES include/flame3d.hpp DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})

# flame3d.pc, written at install time so that its prefix is the one given to
# `cmake --install --prefix` (or `make install PREFIX=...`), not the one
# configured. Step 1 (now) fills in everything but the prefix.
foreach(_dir LIBDIR INCLUDEDIR)
  if(IS_ABSOLUTE "${CMAKE_INSTALL_${_dir}}")
    set(FLAME_PC_${_dir} "${CMAKE_INSTALL_${_dir}}")
  else()
    set(FLAME_PC_${_dir} "\${prefix}/${CMAKE_INSTALL_${_dir}}")
  endif()
endforeach()
set(FLAME_PC_PREFIX "@FLAME_PC_PREFIX@")
configure_file(cmake/flame3d.pc.in ${CMAKE_CURRENT_BINARY_DIR}/flame3d.pc.step1 @ONLY)
install(CODE "
  set(FLAME_PC_PREFIX \"\${CMAKE_INSTALL_PREFIX}\")
  configure_file(\"${CMAKE_CURRENT_BINARY_DIR}/flame3d.pc.step1\"
                 \"${CMAKE_CURRENT_BINARY_DIR}/flame3d.pc\" @ONLY)")
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/flame3d.pc
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/pkgconfig)

# The CMake package: a hand-written, relocatable config (paths relative to
# itself; the library file names from generator expressions) and a version
# file. SameMajorVersion: the ABI is kept within a major version (SOVERSION).
include(CMakePackageConfigHelpers)
set(FLAME_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/flame3d)
configure_package_config_file(cmake/flame3d-config.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/flame3d-config.cmake.step1
  INSTALL_DESTINATION ${FLAME_CMAKE_DIR}
  PATH_VARS CMAKE_INSTALL_LIBDIR CMAKE_INSTALL_INCLUDEDIR)
file(GENERATE OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/flame3d-config.cmake
     INPUT ${CMAKE_CURRENT_BINARY_DIR}/flame3d-config.cmake.step1)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/flame3d-config-version.cmake
  VERSION ${PROJECT_VERSION} COMPATIBILITY SameMajorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/flame3d-config.cmake
              ${CMAKE_CURRENT_BINARY_DIR}/flame3d-config-version.cmake
        DESTINATION ${FLAME_CMAKE_DIR})
