# Google Benchmark programs: measurements, not tests. Each bench/*_benchmark.cc is one program.
find_package(benchmark REQUIRED)
file(GLOB GONIOBIAS_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_benchmark.cc)
foreach(src ${GONIOBIAS_BENCH_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE goniobias::core benchmark::benchmark)
endforeach()
if(GONIOBIAS_BUILD_SERVICE AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/service/CMakeLists.txt)
  add_subdirectory(service)
endif()
if(GONIOBIAS_BUILD_SERVICE AND TARGET goniobias_idl)
  add_subdirectory(dds)
endif()
# The Monte Carlo accuracy grid: a program writing JSON + Markdown, not a benchmark.
add_executable(accuracy_grid ${CMAKE_CURRENT_SOURCE_DIR}/accuracy_grid.cc
                             ${CMAKE_CURRENT_SOURCE_DIR}/accuracy_grid_legs.cc)
target_link_libraries(accuracy_grid PRIVATE goniobias::core)
if(GONIOBIAS_BUILD_TESTS)
  # CI smoke run: a few cells and trials, seconds; judges nothing but that it runs.
  add_test(NAME accuracy_grid_quick
           COMMAND ${CMAKE_COMMAND} -E env $<TARGET_FILE:accuracy_grid>
                   ${CMAKE_CURRENT_BINARY_DIR} --quick)
  set_tests_properties(accuracy_grid_quick PROPERTIES LABELS bench TIMEOUT 120)
endif()
# The station-scale CSV of the offline-at-scale benchmark (bench/offline_estimate.sh).
add_executable(station_csv ${CMAKE_CURRENT_SOURCE_DIR}/station_csv.cc)
target_link_libraries(station_csv PRIVATE goniobias::core)
