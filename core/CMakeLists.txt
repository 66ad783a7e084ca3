# goniobias::core: the estimator. Depends on Eigen (public) and header-only Boost.Math (private,
# for the chi-square and normal quantiles): no DDS, no JSON, no logging, no exceptions on data.
# Sources are globbed so that new numerics files need no edit here.
#
# Headers: the public API is include/goniobias/core/ (what service/ and bench/ use). Internal
# headers (test hooks, kernels, helpers) are src/internal/, namespace goniobias::core::internal,
# included as "internal/....h": by core's own sources (PRIVATE include dir) and, through the
# goniobias::core_internal target, by core's tests only.
file(GLOB GONIOBIAS_CORE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cc)
add_library(goniobias_core STATIC ${GONIOBIAS_CORE_SOURCES})
add_library(goniobias::core ALIAS goniobias_core)
target_include_directories(goniobias_core
  PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
  PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_compile_features(goniobias_core PUBLIC cxx_std_20)
target_compile_options(goniobias_core PRIVATE ${GONIOBIAS_WARNINGS})
find_package(Boost 1.74 REQUIRED)  # header-only Boost.Math (Debian: libboost-math-dev)
target_link_libraries(goniobias_core PUBLIC Eigen3::Eigen PRIVATE Boost::headers)
set_target_properties(goniobias_core PROPERTIES POSITION_INDEPENDENT_CODE ON)

# For core's tests: the internal headers on top of the public API.
add_library(goniobias_core_internal INTERFACE)
add_library(goniobias::core_internal ALIAS goniobias_core_internal)
target_include_directories(goniobias_core_internal INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(goniobias_core_internal INTERFACE goniobias::core)
