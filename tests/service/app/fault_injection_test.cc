#include "app/fault_injection.h"

#include <gtest/gtest.h>

#include <stdexcept>
#include <string>

namespace goniobias::service {
namespace {

TEST(Failpoint, WorkerStopThrowsOnItsWorkerOnceEnoughMessagesWereTaken) {
  EXPECT_FALSE(ParseFailpoint("", 2));  // unset: no hook at all
  const auto hook = ParseFailpoint("worker_stop:1:100", 2);
  ASSERT_TRUE(hook);
  EXPECT_NO_THROW(hook(0, 1000));  // another worker
  EXPECT_NO_THROW(hook(1, 99));
  EXPECT_THROW(hook(1, 100), std::runtime_error);
}

TEST(Failpoint, MalformedSpecsAreRefusedNamingTheVariable) {
  for (const char* spec : {"worker_stop", "worker_stop:1", "worker_stop:x:5", "worker_stop:0:0",
                           "worker_stop:2:5", "worker_stop:-1:5", "crash:0:1"}) {
    try {
      ParseFailpoint(spec, 2);
      ADD_FAILURE() << spec << " was accepted";
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find("GONIOBIAS_FAILPOINT='" + std::string(spec) + "'"),
                std::string::npos)
          << e.what();
    }
  }
}

}  // namespace
}  // namespace goniobias::service
