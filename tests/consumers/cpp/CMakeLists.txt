# A C++ project using an installed flame3d through find_package
# (tests/install_test.sh passes CMAKE_PREFIX_PATH=the install prefix).
cmake_minimum_required(VERSION 3.16)
project(flame3d_consumer LANGUAGES CXX)

find_package(flame3d 0.1 REQUIRED)

add_executable(consumer main.cpp)
target_compile_features(consumer PRIVATE cxx_std_17)
target_link_libraries(consumer PRIVATE flame3d::flame3d)

# The same program against the static library.
add_executable(consumer_static main.cpp)
target_compile_features(consumer_static PRIVATE cxx_std_17)
target_link_libraries(consumer_static PRIVATE flame3d::flame3d_static)
