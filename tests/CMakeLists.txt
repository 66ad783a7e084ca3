# Test suites mirror the sources:
#   tests/core/*_test.cc            -> core_tests        (label core)
#   tests/core/alloc/               -> core_alloc_tests  (counting operator new: a binary of its own)
#   tests/service/{cli,io}/         -> cli_tests         (estimate/plan subcommands, CSV, TDM)
#   tests/service/{pipeline,pool,config,shard}/ -> pool_tests (no DDS; the TSan job runs these, label pool)
#   tests/service/pool/*_alloc_test -> pool_alloc_tests  (counting operator new, label pool)
#   tests/service/dds/              -> dds_tests         (the Fast DDS adapter on loopback, label dds)
#   tests/integration/              -> integration_tests (live goniobias processes, label integration)
#   tests/deploy/                   -> deploy lint       (label deploy)
find_package(GTest REQUIRED)
include(GoogleTest)

# goniobias_add_test(NAME SOURCES... LIBS ... LABELS ... [SERIAL]): one GoogleTest executable, each
# TEST a ctest case. Includes resolve from tests/ ("service/cli/command_runner.h"). SERIAL: the
# cases spawn processes and share the two cores, so they run one at a time with a longer timeout.
function(goniobias_add_test name)
  cmake_parse_arguments(ARG "SERIAL" "" "SOURCES;LIBS;LABELS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_compile_options(${name} PRIVATE ${GONIOBIAS_WARNINGS})
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR}/tests)
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} GTest::gtest_main GTest::gmock)
  # Unity batches (GONIOBIAS_UNITY_TESTS): test files of a suite share one translation unit, so a
  # file's file-local names (anonymous namespace) must not clash with its neighbours'.
  if(GONIOBIAS_UNITY_TESTS)
    set_target_properties(${name} PROPERTIES UNITY_BUILD ON UNITY_BUILD_BATCH_SIZE 4)
  endif()
  target_compile_definitions(${name} PRIVATE
    GONIOBIAS_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    GONIOBIAS_BINARY_DIR="${PROJECT_BINARY_DIR}")
  if(ARG_SERIAL)
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60
      PROPERTIES LABELS "${ARG_LABELS}" RUN_SERIAL TRUE TIMEOUT 300)
  else()
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES LABELS "${ARG_LABELS}")
  endif()
endfunction()

file(GLOB CORE_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/core/*_test.cc)
# Core's tests may use its internal headers (core/src/internal/); nothing else may.
goniobias_add_test(core_tests SOURCES ${CORE_TEST_SOURCES} LIBS goniobias::core_internal
                   LABELS core)
if(NOT GONIOBIAS_SANITIZE)  # sanitizers replace operator new themselves
  goniobias_add_test(core_alloc_tests SOURCES core/alloc/core_alloc_test.cc LIBS goniobias::core
                     LABELS core)
endif()

if(GONIOBIAS_BUILD_SERVICE)
  add_subdirectory(service)
  add_subdirectory(integration)
endif()
# Lint of the container and Kubernetes files (no Docker engine needed).
add_subdirectory(deploy)
# Documentation references (docs/, no notes outside the repository).
add_subdirectory(docs)
