# Issue 4 tests. Three executables, so that each can run where it makes sense:
#   pool_tests        worker pool, registry, config, hashing: no DDS; the TSan job runs this one
#                     (label pool).
#   pool_alloc_tests  replaces global operator new with a counting one (this executable only) and
#                     proves the per-sample hot path allocates nothing (label pool; skipped under
#                     sanitizers, which replace operator new themselves).
#   dds_tests         real Fast DDS participants on loopback, test-only domains, and the real
#                     goniobias binary as child processes (label dds; run serially, ~1-2 min).
goniobias_add_test(pool_tests
  SOURCES pool_worker_pool_test.cc pool_registry_test.cc config_service_config_test.cc
          shard_filter_test.cc
  LIBS goniobias::pool LABELS "pool")
target_compile_definitions(pool_tests PRIVATE
  GONIOBIAS_SOURCE_DIR_CONFIG="${PROJECT_SOURCE_DIR}/deploy/config")
if(GONIOBIAS_SANITIZE STREQUAL "thread")
  target_sources(pool_tests PRIVATE pool_tsan_suppressions.cc)
endif()

if(NOT GONIOBIAS_SANITIZE)
  goniobias_add_test(pool_alloc_tests SOURCES pool_alloc_test.cc LIBS goniobias::pool
                     LABELS "pool")
endif()

# Not through goniobias_add_test: these need RUN_SERIAL (they share two cores and spawn
# processes) and a longer timeout.
add_executable(dds_tests dds_adapter_test.cc dds_live_test.cc dds_cluster_test.cc dds_netns_test.cc)
target_compile_options(dds_tests PRIVATE ${GONIOBIAS_WARNINGS})
target_link_libraries(dds_tests PRIVATE goniobias::service GTest::gtest_main)
add_dependencies(dds_tests goniobias)
target_compile_definitions(dds_tests PRIVATE GONIOBIAS_EXE="$<TARGET_FILE:goniobias>")
gtest_discover_tests(dds_tests DISCOVERY_TIMEOUT 60
  PROPERTIES LABELS "dds" RUN_SERIAL TRUE TIMEOUT 300)
