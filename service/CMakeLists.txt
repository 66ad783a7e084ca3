# service/: everything around the estimator: CLI, CSV/JSON adapters, and (issue 4) the DDS
# participant, the worker pool, config, logging and metrics. The goniobias executable is main.cc.
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED)

file(GLOB GONIOBIAS_CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cli/*.cc)
add_library(goniobias_cli STATIC ${GONIOBIAS_CLI_SOURCES})
add_library(goniobias::cli ALIAS goniobias_cli)
target_include_directories(goniobias_cli PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_options(goniobias_cli PRIVATE ${GONIOBIAS_WARNINGS})
target_link_libraries(goniobias_cli PUBLIC goniobias::core nlohmann_json::nlohmann_json CLI11::CLI11)

add_executable(goniobias main.cc)
target_compile_options(goniobias PRIVATE ${GONIOBIAS_WARNINGS})
target_link_libraries(goniobias PRIVATE goniobias::cli)
