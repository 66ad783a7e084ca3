// Linked into pool_tests only in the TSan build (GONIOBIAS_SANITIZE=thread). The TSan runtime
// calls this hook for built-in suppressions, so no TSAN_OPTIONS is needed in CI.
//
// moodycamel::ConcurrentQueue hands elements over with relaxed atomics plus
// std::atomic_thread_fence, which GCC's TSan does not model (GCC warns "atomic_thread_fence is
// not supported with -fsanitize=thread"); the library documents that TSan false-reports races in
// it (concurrentqueue.h, MOODYCAMEL_NO_TSAN). Only frames inside the queue are suppressed: a race
// in our own code (pool, registry, counters, channel state) is still reported.
extern "C" const char* __tsan_default_suppressions() {
  return "race:moodycamel::ConcurrentQueue\n"
         "race:moodycamel::BlockingConcurrentQueue\n";
}
