# goniobias: systematic elevation-bias estimation for goniometric sensors, as a Fast DDS service.
# Layers (the folders are the dependency arrows): core/ (Eigen only) <- service/ (DDS, pool, config,
# logging, CLI) <- the goniobias executable. tests/ and bench/ sit beside them.
cmake_minimum_required(VERSION 3.25)
project(goniobias VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()

option(GONIOBIAS_BUILD_SERVICE "Build the DDS service and the goniobias executable" ON)
option(GONIOBIAS_BUILD_TESTS "Build the GoogleTest suites" ON)
option(GONIOBIAS_BUILD_BENCH "Build the Google Benchmark programs" ON)
option(GONIOBIAS_FUZZ "Build the libFuzzer targets in fuzz/ (clang only; instruments everything)" OFF)
option(GONIOBIAS_SANITIZE "Sanitizer set: '', 'address' (ASan+UBSan) or 'thread' (TSan)" "")
# Test suites as unity batches: a test file's cost is mostly GoogleTest's and nlohmann/json's
# templates instantiated and optimised again in every file, so a batch of four compiles in about
# half the time of its files alone (tests/CMakeLists.txt). The product's sources stay one per file.
# The price: an edit to one test file recompiles its batch, and a batch (its #includes are
# absolute paths) is not shared through ccache with another checkout; OFF compiles each file alone.
option(GONIOBIAS_UNITY_TESTS "Compile each GoogleTest suite in unity batches of 4 files" ON)

set(GONIOBIAS_WARNINGS -Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wno-sign-conversion)

if(GONIOBIAS_SANITIZE STREQUAL "address")
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=all)
  add_link_options(-fsanitize=address,undefined)
elseif(GONIOBIAS_SANITIZE STREQUAL "thread")
  add_compile_options(-fsanitize=thread -fno-omit-frame-pointer)
  add_link_options(-fsanitize=thread)
endif()

# ccache when present: rebuilds of the same sources (other build dirs, other checkouts of the tree)
# come from the cache. CCACHE_BASEDIR makes paths relative, so checkouts at different places share.
find_program(GONIOBIAS_CCACHE ccache)
if(GONIOBIAS_CCACHE AND NOT CMAKE_CXX_COMPILER_LAUNCHER)
  set(CMAKE_CXX_COMPILER_LAUNCHER ${CMAKE_COMMAND} -E env CCACHE_BASEDIR=${PROJECT_SOURCE_DIR}
                                  ${GONIOBIAS_CCACHE})
endif()

if(GONIOBIAS_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "GONIOBIAS_FUZZ needs clang (CXX=clang++): libFuzzer is clang's")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer
                      -fno-sanitize-recover=all)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)

add_subdirectory(core)
if(GONIOBIAS_BUILD_SERVICE)
  add_subdirectory(service)
endif()
if(GONIOBIAS_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(GONIOBIAS_BUILD_BENCH)
  add_subdirectory(bench)
endif()
if(GONIOBIAS_FUZZ)
  add_subdirectory(fuzz)
endif()
