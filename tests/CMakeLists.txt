# Test suites mirror the sources: tests/core/*_test.cc -> core_tests, tests/service/*_test.cc ->
# service_tests. DDS integration tests (real participants on loopback) live in tests/dds/.
find_package(GTest REQUIRED)
include(GoogleTest)

# goniobias_add_test(NAME SOURCES... LIBS ...): one GoogleTest executable, each TEST a ctest case.
function(goniobias_add_test name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS;LABELS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_compile_options(${name} PRIVATE ${GONIOBIAS_WARNINGS})
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} GTest::gtest_main GTest::gmock)
  target_compile_definitions(${name} PRIVATE
    GONIOBIAS_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    GONIOBIAS_BINARY_DIR="${PROJECT_BINARY_DIR}")
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES LABELS "${ARG_LABELS}")
endfunction()

file(GLOB CORE_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/core/*_test.cc)
goniobias_add_test(core_tests SOURCES ${CORE_TEST_SOURCES} LIBS goniobias::core LABELS core)

if(GONIOBIAS_BUILD_SERVICE)
  file(GLOB SERVICE_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/service/*_test.cc)
  goniobias_add_test(service_tests SOURCES ${SERVICE_TEST_SOURCES} LIBS goniobias::cli
                     LABELS service)
  add_dependencies(service_tests goniobias)
  target_compile_definitions(service_tests PRIVATE GONIOBIAS_EXE="$<TARGET_FILE:goniobias>")
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/dds/CMakeLists.txt)
    add_subdirectory(dds)
  endif()
endif()
# Lint of the container and Kubernetes files (no Docker engine needed).
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/deploy/CMakeLists.txt)
  add_subdirectory(deploy)
endif()
