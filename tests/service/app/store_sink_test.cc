// The store's sink sits between the pool and the DDS sink: what it does not store it must pass on,
// every callback of the pool's sink interface, or turning the store on would silently drop a
// topic (the corrected samples were dropped so when the store and compensation met).
#include "app/store_sink.h"

#include <gtest/gtest.h>

#include <array>
#include <string>

namespace goniobias::service {
namespace {

class CountingSink : public EstimateSink {
 public:
  void OnEstimate(std::string_view, std::uint32_t, const core::BiasEstimate&, std::uint64_t seq,
                  bool) noexcept override {
    ++estimates;
    last_seq = seq;
  }
  void OnCorrected(std::string_view channel, std::string_view sensor, std::uint32_t,
                   std::span<const CorrectedSample> samples) noexcept override {
    corrected += samples.size();
    last_channel = std::string(channel);
    last_sensor = std::string(sensor);
  }
  int estimates = 0;
  std::uint64_t last_seq = 0;
  std::size_t corrected = 0;
  std::string last_channel, last_sensor;
};

TEST(StoringSink, PassesEstimatesAndCorrectedSamplesOn) {
  CountingSink next;
  // Neither call touches the store.
  StoringSink sut(&next, nullptr, 2);
  sut.OnEstimate("S1/T", 1, core::BiasEstimate{}, 7, false);
  std::array<CorrectedSample, 3> samples{};
  sut.OnCorrected("S1/T", "S1", 1, samples);
  EXPECT_EQ(next.estimates, 1);
  EXPECT_EQ(next.last_seq, 7u);
  EXPECT_EQ(next.corrected, 3u);
  EXPECT_EQ(next.last_channel, "S1/T");
  EXPECT_EQ(next.last_sensor, "S1");
}

}  // namespace
}  // namespace goniobias::service
