# Benchmarks of the service's worker pool without DDS (the DDS path: bench/dds, bench/run.sh).
add_executable(pool_benchmark pool_benchmark.cc)
target_compile_options(pool_benchmark PRIVATE ${GONIOBIAS_WARNINGS})
target_link_libraries(pool_benchmark PRIVATE goniobias::pool benchmark::benchmark)
# The sensor store: per-pass write cost and the restart's load (docs/performance.md).
add_executable(store_benchmark store_benchmark.cc)
target_compile_options(store_benchmark PRIVATE ${GONIOBIAS_WARNINGS})
target_link_libraries(store_benchmark PRIVATE goniobias::store benchmark::benchmark)
