// A decorator built on ForwardingSink passes on every topic it does not handle itself: the
// failure mode of empty default callbacks (a decorator that forgot one swallowed that topic).
#include "pipeline/estimate_sink.h"

#include <gtest/gtest.h>

#include <string>
#include <vector>

namespace goniobias::service {
namespace {

// The last sink: counts each topic.
class CountingSink final : public EstimateSink {
 public:
  void OnEstimate(std::string_view, std::uint32_t, const core::BiasEstimate&, std::uint64_t,
                  bool) noexcept override {
    topics.emplace_back("estimate");
  }
  void OnPass(std::string_view, std::string_view, std::uint32_t,
              const core::PassEstimate&) noexcept override {
    topics.emplace_back("pass");
  }
  void OnSensor(std::string_view, std::uint32_t, const core::SensorEstimate&,
                std::uint64_t) noexcept override {
    topics.emplace_back("sensor");
  }
  void OnPassSamples(std::string_view, std::string_view, const core::PassEstimate&,
                     std::span<const core::Sample>, bool) noexcept override {
    topics.emplace_back("pass_samples");
  }
  void OnCorrected(std::string_view, std::string_view, std::uint32_t,
                   std::span<const CorrectedSample>) noexcept override {
    topics.emplace_back("corrected");
  }
  std::vector<std::string> topics;
};

// A decorator that handles passes only, and passes them on.
class PassTap final : public ForwardingSink {
 public:
  using ForwardingSink::ForwardingSink;
  void OnPass(std::string_view channel_id, std::string_view sensor_id, std::uint32_t worker,
              const core::PassEstimate& pass) noexcept override {
    ++taps;
    ForwardingSink::OnPass(channel_id, sensor_id, worker, pass);
  }
  int taps = 0;
};

void CallEveryTopic(EstimateSink& sut) {
  sut.OnEstimate("c", 0, {}, 1, false);
  sut.OnPass("c", "s", 0, {});
  sut.OnSensor("s", 0, {}, 1);
  sut.OnPassSamples("c", "s", {}, {}, false);
  sut.OnCorrected("c", "s", 0, {});
}

TEST(ForwardingSink, ADecoratorPassesOnEveryTopicItDoesNotHandle) {
  CountingSink last;
  PassTap sut(&last);
  CallEveryTopic(sut);
  EXPECT_EQ(sut.taps, 1);
  EXPECT_EQ(last.topics,
            (std::vector<std::string>{"estimate", "pass", "sensor", "pass_samples", "corrected"}));
}

TEST(ForwardingSink, WithoutANextSinkTheCallsEndThere) {
  PassTap sut(nullptr);
  CallEveryTopic(sut);  // nothing to forward to: no crash
  EXPECT_EQ(sut.taps, 1);
}

}  // namespace
}  // namespace goniobias::service
