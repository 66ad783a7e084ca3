// compensation.enabled and dds.topics.corrected_samples: off by default (also in the example
// file), reach the pool and round-trip through --print-config's JSON; the topic name must
// differ from the other topics.
#include <gtest/gtest.h>

#include <string>

#include "config/service_config.h"

namespace goniobias::service {
namespace {

TEST(CompensationConfig, OffByDefaultAndReachesThePoolWhenOn) {
  ServiceConfig c;
  std::string errors;
  ASSERT_TRUE(ParseServiceConfig("{}", &c, &errors)) << errors;
  EXPECT_FALSE(c.compensation.enabled);
  EXPECT_FALSE(ToPoolOptions(c).compensation);
  EXPECT_EQ(c.dds.topics.corrected_samples, "CorrectedAngleSamples");
  EXPECT_FALSE(LoadServiceConfigFile(std::string(GONIOBIAS_SOURCE_DIR_CONFIG) + "/goniobias.json")
                   .compensation.enabled);

  ServiceConfig on;
  ASSERT_TRUE(ParseServiceConfig(
      R"({"compensation": {"enabled": true}, "dds": {"topics": {"corrected_samples": "Fixed"}}})",
      &on, &errors))
      << errors;
  EXPECT_TRUE(on.compensation.enabled);
  EXPECT_TRUE(ToPoolOptions(on).compensation);
  ServiceConfig again;
  ASSERT_TRUE(ParseServiceConfig(ToJson(on), &again, &errors)) << errors;
  EXPECT_TRUE(again.compensation.enabled);
  EXPECT_EQ(again.dds.topics.corrected_samples, "Fixed");
}

TEST(CompensationConfig, UnknownKeysAndAClashingTopicNameAreRefused) {
  ServiceConfig c;
  std::string errors;
  EXPECT_FALSE(ParseServiceConfig(R"({"compensation": {"enable": true}})", &c, &errors));
  EXPECT_NE(errors.find("enable"), std::string::npos) << errors;
  errors.clear();
  ServiceConfig clash;
  EXPECT_FALSE(ParseServiceConfig(R"({"dds": {"topics": {"corrected_samples": "AngleSamples"}}})",
                                  &clash, &errors));
  EXPECT_NE(errors.find("duplicate topic name AngleSamples"), std::string::npos) << errors;
}

}  // namespace
}  // namespace goniobias::service
