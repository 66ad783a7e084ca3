# libFuzzer targets for the inputs that come from outside: the CSV and TDM readers + the offline
# estimator, the JSON config loader, the sample path into the worker pool, and the window checkpoint
# reader. Built only with
# clang and -DGONIOBIAS_FUZZ=ON (the whole build then carries
# -fsanitize=fuzzer-no-link,address,undefined); scripts/fuzz.sh configures build-fuzz/, builds these
# targets alone and runs each for a bounded time over its seed corpus in fuzz/corpus/<name>/ (TDM:
# tests/data/tdm/, the reader tests' own files). A
# crash found here becomes a regression test in tests/ and its input a seed.
function(goniobias_add_fuzzer name source)
  add_executable(${name} ${source})
  target_link_libraries(${name} PRIVATE ${ARGN})
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
endfunction()

goniobias_add_fuzzer(fuzz_csv csv_fuzzer.cc goniobias::cli)
goniobias_add_fuzzer(fuzz_tdm tdm_fuzzer.cc goniobias::cli)
goniobias_add_fuzzer(fuzz_config config_fuzzer.cc goniobias::pool)
goniobias_add_fuzzer(fuzz_ingest ingest_fuzzer.cc goniobias::pool)
goniobias_add_fuzzer(fuzz_checkpoint checkpoint_fuzzer.cc goniobias::pool)
