# Tests of service/, one folder per source folder.
# io/'s tests are here too: several run the estimate command on what they read or write.
file(GLOB CLI_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cli/*_test.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/io/*_test.cc)
goniobias_add_test(cli_tests SOURCES ${CLI_TEST_SOURCES} LIBS goniobias::cli goniobias::store
                   LABELS cli)
add_dependencies(cli_tests goniobias)
target_compile_definitions(cli_tests PRIVATE GONIOBIAS_EXE="$<TARGET_FILE:goniobias>")

# The pipeline, the worker pool, registry, config and shard mapping: no DDS, so the TSan job can build them alone.
file(GLOB POOL_TEST_SOURCES CONFIGURE_DEPENDS
  ${CMAKE_CURRENT_SOURCE_DIR}/pipeline/*_test.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/pool/*_test.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/config/*_test.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/shard/*_test.cc)
list(FILTER POOL_TEST_SOURCES EXCLUDE REGEX "_alloc_test\\.cc$")
goniobias_add_test(pool_tests SOURCES ${POOL_TEST_SOURCES} LIBS goniobias::pool LABELS pool)
target_compile_definitions(pool_tests PRIVATE
  GONIOBIAS_SOURCE_DIR_CONFIG="${PROJECT_SOURCE_DIR}/deploy/config")
if(GONIOBIAS_SANITIZE STREQUAL "thread")
  target_sources(pool_tests PRIVATE pool/tsan_suppressions.cc)
endif()
if(NOT GONIOBIAS_SANITIZE)  # this binary replaces operator new; sanitizers do too
  goniobias_add_test(pool_alloc_tests SOURCES pool/worker_pool_alloc_test.cc LIBS goniobias::pool
                     LABELS pool)
endif()

# The sensor store (SQLite, no DDS).
file(GLOB STORE_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/store/*_test.cc)
goniobias_add_test(store_tests SOURCES ${STORE_TEST_SOURCES} LIBS goniobias::store LABELS pool)

# The Fast DDS adapter: real participants on loopback, test-only domains. With them the status
# publisher's test (service/app, but it needs the adapter's participants, so it runs serially).
file(GLOB DDS_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/dds/*_test.cc)
list(APPEND DDS_TEST_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/app/status_publisher_test.cc)
# goniobias::idl: wire_test.cc converts to and from the generated types.
goniobias_add_test(dds_tests SOURCES ${DDS_TEST_SOURCES} LIBS goniobias::service goniobias::idl
                   LABELS dds SERIAL)
add_dependencies(dds_tests goniobias)
target_compile_definitions(dds_tests PRIVATE GONIOBIAS_EXE="$<TARGET_FILE:goniobias>")

# The serve command's own logic (service/app): no DDS entity is created here.
file(GLOB APP_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/app/*_test.cc)
list(FILTER APP_TEST_SOURCES EXCLUDE REGEX "/status_publisher_test\\.cc$")  # in dds_tests
goniobias_add_test(app_tests SOURCES ${APP_TEST_SOURCES} LIBS goniobias::service LABELS dds)
