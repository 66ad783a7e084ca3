#include "config/service_config.h"

#include <gtest/gtest.h>

#include <fstream>
#include <sstream>

namespace goniobias::service {
namespace {

TEST(ServiceConfig, EmptyObjectGivesTheDocumentedDefaults) {
  ServiceConfig c;
  std::string errors;
  ASSERT_TRUE(ParseServiceConfig("{}", &c, &errors)) << errors;
  EXPECT_EQ(c.dds.domain_id, 0);
  EXPECT_EQ(c.dds.topics.samples, "AngleSamples");
  EXPECT_EQ(c.dds.topics.batches, "AngleSampleBatches");
  EXPECT_EQ(c.dds.topics.estimates, "BiasEstimates");
  EXPECT_EQ(c.max_channels, 1024u);
  EXPECT_EQ(c.http_port, 0);
}

TEST(ServiceConfig, ReportsEveryProblemInOneMessage) {
  ServiceConfig c;
  std::string errors;
  const char* doc = R"({
    "dds": {"domain_id": 999, "topics": {"samples": 3}, "colour": "red"},
    "pool": {"workers": -1, "queue_capacity": "big"},
    "estimator": {"default_sigma_beta_rad": 0.0},
    "http": {"port": 70000},
    "extra": 1
  })";
  ASSERT_FALSE(ParseServiceConfig(doc, &c, &errors));
  for (const char* needle :
       {"dds.domain_id", "dds.topics.samples", "dds.colour: unknown key", "pool.workers",
        "pool.queue_capacity", "estimator.default_sigma_beta_rad", "http.port",
        "extra: unknown key"}) {
    EXPECT_NE(errors.find(needle), std::string::npos) << needle << "\nin:\n" << errors;
  }
}

TEST(ServiceConfig, SigmaSourceIsAutoDeclaredOrResiduals) {
  ServiceConfig c;
  std::string errors;
  ASSERT_TRUE(ParseServiceConfig("{}", &c, &errors)) << errors;
  EXPECT_FALSE(c.channel.sigma_source.has_value());  // auto: residuals when a sigma is missing
  ASSERT_TRUE(ParseServiceConfig(R"({"estimator": {"sigma_source": "residuals"}})", &c, &errors))
      << errors;
  EXPECT_EQ(c.channel.sigma_source, core::SigmaSource::kResiduals);
  ServiceConfig again;
  ASSERT_TRUE(ParseServiceConfig(ToJson(c), &again, &errors)) << errors;
  EXPECT_EQ(again.channel.sigma_source, core::SigmaSource::kResiduals);
  ASSERT_TRUE(ParseServiceConfig(R"({"estimator": {"sigma_source": "declared"}})", &c, &errors))
      << errors;
  EXPECT_EQ(c.channel.sigma_source, core::SigmaSource::kDeclared);
  ASSERT_FALSE(ParseServiceConfig(R"({"estimator": {"sigma_source": "guess"}})", &c, &errors));
  EXPECT_NE(errors.find("estimator.sigma_source"), std::string::npos) << errors;
}

TEST(ServiceConfig, OverloadKeysReachThePoolAndADeferMarkAtTheQueueIsRefused) {
  ServiceConfig c;
  std::string errors;
  ASSERT_TRUE(ParseServiceConfig(
      R"({"pool": {"queue_capacity": 4096, "estimate_defer_depth": 512,
                   "estimate_forced_every": 100}})",
      &c, &errors))
      << errors;
  const PoolOptions p = ToPoolOptions(c);
  EXPECT_EQ(p.estimate_defer_depth, 512u);
  EXPECT_EQ(p.estimate_forced_every, 100u);
  ASSERT_FALSE(ParseServiceConfig(
      R"({"pool": {"queue_capacity": 4096, "estimate_defer_depth": 4096}})", &c, &errors));
  EXPECT_NE(errors.find("pool.estimate_defer_depth: 4096 must be below pool.queue_capacity"),
            std::string::npos)
      << errors;
  ASSERT_FALSE(ParseServiceConfig(R"({"pool": {"estimate_forced_every": 0}})", &c, &errors));
  EXPECT_NE(errors.find("pool.estimate_forced_every"), std::string::npos) << errors;
}

TEST(ServiceConfig, RejectsInvalidJsonWithAPosition) {
  ServiceConfig c;
  std::string errors;
  ASSERT_FALSE(ParseServiceConfig("{\"dds\": ", &c, &errors));
  EXPECT_NE(errors.find("not valid JSON"), std::string::npos) << errors;
}

TEST(ServiceConfig, RejectsCrossFieldInconsistencies) {
  ServiceConfig c;
  std::string errors;
  ASSERT_FALSE(ParseServiceConfig(
      R"({"estimator": {"window_samples": 10, "min_samples": 20},
          "dds": {"topics": {"samples": "X", "batches": "X"}}})",
      &c, &errors));
  EXPECT_NE(errors.find("min_samples"), std::string::npos) << errors;
  EXPECT_NE(errors.find("duplicate topic name X"), std::string::npos) << errors;
}

TEST(ServiceConfig, ExampleFileInDeployIsValidAndRoundTrips) {
  const std::string path = std::string(GONIOBIAS_SOURCE_DIR_CONFIG) + "/goniobias.json";
  ServiceConfig c = LoadServiceConfigFile(path);
  ServiceConfig again;
  std::string errors;
  ASSERT_TRUE(ParseServiceConfig(ToJson(c), &again, &errors)) << errors;
  EXPECT_EQ(ToJson(c), ToJson(again));
}

// SHARED unless asked: a consumer with default QoS (every vendor's default is SHARED) must match
// a default service; a strength without EXCLUSIVE is a standby set up half-way, refused.
TEST(ServiceConfig, OwnershipIsSharedByDefaultAndStrengthNeedsExclusive) {
  ServiceConfig c;
  std::string errors;
  ASSERT_TRUE(ParseServiceConfig("{}", &c, &errors)) << errors;
  EXPECT_FALSE(c.ownership.exclusive);
  EXPECT_FALSE(LoadServiceConfigFile(std::string(GONIOBIAS_SOURCE_DIR_CONFIG) + "/goniobias.json")
                   .ownership.exclusive);
  ServiceConfig half;
  ASSERT_FALSE(ParseServiceConfig(R"({"ownership": {"strength": 20}})", &half, &errors));
  EXPECT_NE(errors.find("ownership.strength"), std::string::npos) << errors;
}

TEST(ServiceConfig, ShardAndOwnershipKeysAreValidatedTogether) {
  ServiceConfig c;
  std::string errors;
  ASSERT_TRUE(ParseServiceConfig(
      R"({"shard": {"index": 2, "count": 3},
          "ownership": {"exclusive": true, "strength": 20, "liveliness_lease_ms": 2000,
                        "warmup_ms": 5000}})",
      &c, &errors))
      << errors;
  EXPECT_EQ(c.shard.index, 2u);
  EXPECT_EQ(c.shard.count, 3u);
  EXPECT_EQ(c.ownership.strength, 20u);
  EXPECT_EQ(ResolveServiceName(c), "goniobias-2-of-3");
  c.dds.service_name = "station-a";
  EXPECT_EQ(ResolveServiceName(c), "station-a");
  ServiceConfig d;
  EXPECT_EQ(ResolveServiceName(d), "goniobias");

  ServiceConfig bad;
  errors.clear();
  ASSERT_FALSE(ParseServiceConfig(
      R"({"shard": {"index": 3, "count": 3}, "ownership": {"liveliness_lease_ms": 10}})", &bad,
      &errors));
  EXPECT_NE(errors.find("ownership.liveliness_lease_ms"), std::string::npos) << errors;
  ServiceConfig zero;
  errors.clear();
  ASSERT_FALSE(ParseServiceConfig(R"({"shard": {"index": 3, "count": 3}})", &zero, &errors));
  EXPECT_NE(errors.find("shard.index"), std::string::npos) << errors;
  errors.clear();
  ASSERT_FALSE(ParseServiceConfig(R"({"shard": {"count": 0}})", &zero, &errors));
  EXPECT_NE(errors.find("shard.count"), std::string::npos) << errors;
}

// The sensor store is off unless a directory is named; the key round-trips through ToJson.
TEST(ServiceConfig, StoreDirIsOffByDefaultAndParsed) {
  ServiceConfig c;
  std::string errors;
  ASSERT_TRUE(ParseServiceConfig("{}", &c, &errors)) << errors;
  EXPECT_TRUE(c.store.dir.empty());
  ASSERT_TRUE(ParseServiceConfig(R"({"store": {"dir": "/var/lib/goniobias"}})", &c, &errors))
      << errors;
  EXPECT_EQ(c.store.dir, "/var/lib/goniobias");
  ServiceConfig again;
  ASSERT_TRUE(ParseServiceConfig(ToJson(c), &again, &errors)) << errors;
  EXPECT_EQ(again.store.dir, "/var/lib/goniobias");
  ServiceConfig bad;
  errors.clear();
  ASSERT_FALSE(ParseServiceConfig(R"({"store": {"dir": 3, "path": "x"}})", &bad, &errors));
  EXPECT_NE(errors.find("store.dir"), std::string::npos) << errors;
  EXPECT_NE(errors.find("store.path"), std::string::npos) << errors;
}

TEST(ServiceConfig, PoolOptionsResolveZeroWorkersToTheCoreCount) {
  ServiceConfig c;
  c.workers = 0;
  EXPECT_GE(ToPoolOptions(c).workers, 1u);
  c.workers = 3;
  EXPECT_EQ(ToPoolOptions(c).workers, 3u);
}

}  // namespace
// A key given twice would run with the last value while a reader of the file sees the first.
TEST(ServiceConfig, RefusesADuplicatedKeyAndNamesItsObject) {
  ServiceConfig c;
  std::string errors;
  EXPECT_FALSE(ParseServiceConfig(
      R"({"pool": {"workers": 2}, "dds": {"topics": {"samples": "A", "samples": "B"}}})", &c,
      &errors));
  EXPECT_NE(errors.find(R"(duplicate key "samples" in object "dds.topics")"), std::string::npos)
      << errors;
  EXPECT_FALSE(
      ParseServiceConfig(R"({"log": {"level": "info"}, "log": {"level": "debug"}})", &c, &errors));
  EXPECT_NE(errors.find(R"(duplicate key "log" in object "")"), std::string::npos) << errors;
  // The same key in two different objects is no duplicate.
  EXPECT_TRUE(
      ParseServiceConfig(R"({"dds": {"domain_id": 3}, "shard": {"index": 0}})", &c, &errors))
      << errors;
}

// 1,048,576 samples per window x 1,024 channel slots is about 40 GiB: such a config must fail at
// start with the estimate, not kill workers later under a container's memory limit.
TEST(ServiceConfig, RefusesAConfigAboveItsMemoryBudgetWithTheEstimate) {
  ServiceConfig c;
  std::string errors;
  EXPECT_FALSE(ParseServiceConfig(R"({"estimator": {"window_samples": 1048576}})", &c, &errors));
  EXPECT_NE(errors.find("pool.memory_budget_mb: this config needs about 4"), std::string::npos)
      << errors;
  EXPECT_NE(errors.find("above the budget of 1024 MiB"), std::string::npos) << errors;
  // The defaults fit well inside the default budget; a raised budget admits the big window.
  ServiceConfig defaults;
  EXPECT_LT(EstimatedMemoryBytes(defaults), 64u << 20);
  ServiceConfig big;
  EXPECT_TRUE(ParseServiceConfig(
      R"({"estimator": {"window_samples": 1048576}, "pool": {"memory_budget_mb": 65536}})", &big,
      &errors))
      << errors;
  EXPECT_GT(EstimatedMemoryBytes(big), std::uint64_t{40} << 30);
}

}  // namespace goniobias::service
