# The libFuzzer targets (make fuzz; make test runs each for FUZZ_SECONDS=30).
# A project of its own, built with clang (Debian's clang-14 and
# libclang-rt-14-dev) in build-fuzz: the library's sources are compiled with
# -fsanitize=fuzzer-no-link,address,undefined through the top-level
# CMakeLists.txt, then each target links the static library with libFuzzer.
#
#   CC=clang-14 CXX=clang++-14 cmake -S fuzz -B build-fuzz && cmake --build build-fuzz
cmake_minimum_required(VERSION 3.16)
project(flame3d_fuzz C CXX)

set(FLAME_BUILD_TESTS OFF CACHE BOOL "" FORCE)
set(FLAME_BUILD_DEMO OFF CACHE BOOL "" FORCE)
set(FLAME_FUZZ_SANITIZE -fsanitize=address,undefined -fno-sanitize-recover=all
    -fno-omit-frame-pointer)
add_compile_options(-fsanitize=fuzzer-no-link ${FLAME_FUZZ_SANITIZE} -g -O1
  -fsanitize-coverage-ignorelist=${CMAKE_CURRENT_SOURCE_DIR}/coverage-ignore.txt)
add_link_options(${FLAME_FUZZ_SANITIZE})
# Only the static library is built here (make's targets name the fuzzers):
# the shared one links with --no-undefined, which the sanitizer runtime of an
# executable cannot satisfy.
add_subdirectory(${CMAKE_CURRENT_SOURCE_DIR}/.. flame3d)

foreach(t fuzz_api fuzz_scene)
  add_executable(${t} ${t}.cpp)
  target_link_libraries(${t} PRIVATE flame3d_static)
  target_link_options(${t} PRIVATE -fsanitize=fuzzer)
endforeach()
