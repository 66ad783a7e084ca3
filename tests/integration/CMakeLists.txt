# Live tests: the real goniobias binary as child processes (serve, simulate, monitor, the
# discovery server), real Fast DDS on loopback or in network namespaces, test-only domains.
file(GLOB INTEGRATION_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cc)
goniobias_add_test(integration_tests SOURCES ${INTEGRATION_TEST_SOURCES}
                   LIBS goniobias::service LABELS integration SERIAL)
add_dependencies(integration_tests goniobias)
target_compile_definitions(integration_tests PRIVATE GONIOBIAS_EXE="$<TARGET_FILE:goniobias>")
