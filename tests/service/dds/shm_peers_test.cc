// The shared-memory initial peers of a restarted service: which ports they are, how their
// locators are spelled, and that the host id in them is the one Fast DDS itself puts in the SHM
// locators a participant announces (a locator with another id is ignored by the SHM transport).
#include "dds/shm_peers.h"

#include <fastdds/rtps/transport/shared_mem/SharedMemTransportDescriptor.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/domain/DomainParticipantListener.hpp>
#include <memory>
#include <mutex>
#include <thread>
#include <vector>

namespace goniobias::service {
namespace {

namespace fdds = eprosima::fastdds::dds;
namespace rtps = eprosima::fastrtps::rtps;

// Domain 77: 26650 is the shared discovery port; participant p listens on 26660 + 2p
// (metatraffic) and 26661 + 2p (user data).
TEST(LiveMetatrafficPorts, KeepsTheDomainsParticipantMetatrafficPortsOnce) {
  EXPECT_EQ(LiveMetatrafficPorts(77, {26663, 26650, 26662, 26661, 7410, 26660, 26662, 26900}),
            (std::vector<int>{26660, 26662}));
  EXPECT_TRUE(LiveMetatrafficPorts(77, {}).empty());
  EXPECT_TRUE(LiveMetatrafficPorts(0, {26660}).empty());
}

TEST(ShmLocator, CarriesKindPortCastAndTheHostId) {
  const std::uint16_t host = FastDdsShmHostId();
  const rtps::Locator_t u = ShmLocator(26662, false);
  const rtps::Locator_t m = ShmLocator(26650, true);
  EXPECT_EQ(u.kind, LOCATOR_KIND_SHM);
  EXPECT_EQ(u.port, 26662u);
  EXPECT_EQ(u.address[0], 'U');
  EXPECT_EQ(m.address[0], 'M');
  EXPECT_EQ(m.port, 26650u);
  for (const rtps::Locator_t& l : {u, m}) {
    EXPECT_EQ(l.address[1], host & 0xFF);
    EXPECT_EQ(l.address[2], host >> 8);
    for (int i = 3; i < 16; ++i) EXPECT_EQ(l.address[i], 0) << i;
  }
}

// Records the SHM metatraffic locators other participants announce.
class LocatorRecorder : public fdds::DomainParticipantListener {
 public:
  void on_participant_discovery(fdds::DomainParticipant*,
                                rtps::ParticipantDiscoveryInfo&& info) override {
    std::lock_guard<std::mutex> lock(mutex_);
    for (const rtps::Locator_t& l : info.info.metatraffic_locators.unicast) {
      if (l.kind == LOCATOR_KIND_SHM) shm_.push_back(l);
    }
  }
  std::vector<rtps::Locator_t> shm() {
    std::lock_guard<std::mutex> lock(mutex_);
    return shm_;
  }

 private:
  std::mutex mutex_;
  std::vector<rtps::Locator_t> shm_;
};

fdds::DomainParticipantQos ShmOnlyQos() {
  fdds::DomainParticipantQos q = fdds::PARTICIPANT_QOS_DEFAULT;
  q.transport().use_builtin_transports = false;
  q.transport().user_transports.push_back(
      std::make_shared<eprosima::fastdds::rtps::SharedMemTransportDescriptor>());
  return q;
}

TEST(FastDdsShmHostId, IsTheIdFastDdsPutsInTheLocatorsAParticipantAnnounces) {
  auto* factory = fdds::DomainParticipantFactory::get_instance();
  const auto domain = static_cast<fdds::DomainId_t>(100 + ::getpid() % 100);
  LocatorRecorder recorder;
  fdds::DomainParticipant* seen = factory->create_participant(domain, ShmOnlyQos());
  fdds::DomainParticipant* seer =
      factory->create_participant(domain, ShmOnlyQos(), &recorder, fdds::StatusMask::none());
  ASSERT_NE(seen, nullptr);
  ASSERT_NE(seer, nullptr);
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  while (recorder.shm().empty() && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  const std::vector<rtps::Locator_t> shm = recorder.shm();
  EXPECT_EQ(factory->delete_participant(seer), ReturnCode_t::RETCODE_OK);
  EXPECT_EQ(factory->delete_participant(seen), ReturnCode_t::RETCODE_OK);
  ASSERT_FALSE(shm.empty()) << "no SHM locator announced";
  const std::uint16_t host = FastDdsShmHostId();
  for (const rtps::Locator_t& l : shm) {
    EXPECT_EQ(l.address[0], 'U');
    EXPECT_EQ(l.address[1], host & 0xFF);
    EXPECT_EQ(l.address[2], host >> 8);
  }
}

}  // namespace
}  // namespace goniobias::service
