# Raw Fast DDS ceiling for the service throughput benchmark (bench/run.sh).
find_package(CLI11 REQUIRED)
add_executable(transport_bench transport_bench.cc)
target_link_libraries(transport_bench PRIVATE goniobias::common goniobias::idl goniobias::core
                      CLI11::CLI11)
target_compile_definitions(transport_bench PRIVATE
  GONIOBIAS_QOS_FILE="${PROJECT_SOURCE_DIR}/deploy/qos/goniobias_qos.xml")
