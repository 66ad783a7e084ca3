// Deleting a reliable writer whose matched reader has not acknowledged its history (a reader that
// was killed and stays matched until its lease runs out, or one too full to take more):
// endpoints::DeleteWriter must return. Fast DDS 2.9's writer destructor releases the changes of
// its history without the writer's mutex and removes them only afterwards; a periodic heartbeat
// that falls in between walks changes already reset to sequence number 0 and never ends, holding
// the mutex the destructor waits for (docs/fastdds.md §5: the simulator hung so after the service
// it fed was killed).
#include <fastrtps/xmlparser/XMLProfileManager.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <string>

#include "common/clock.h"
#include "dds/endpoints.h"
#include "dds/participant.h"
#include "dds/wire.h"
#include "integration/process_util.h"

namespace goniobias::service {
namespace {

// Samples in the writer's history when it is deleted: about what the refill test's simulator
// holds (6 channels x 800). The cost of writing them grows faster than linearly (every
// unacknowledged sample is booked per reader): 20,000 took over 10 s.
constexpr std::int32_t kTeardownHistory = 4000;
// A heartbeat every 1 ms instead of the profile's 50 ms, so that one falls inside the
// destructor's release loop most of the time: without the fix one round hung in 9 of 12 runs.
constexpr std::int64_t kTeardownHeartbeatNs = 1'000'000;
// Writers deleted in turn: one round misses the race about 1 time in 4; five hung in 30 of 30
// runs without the fix.
constexpr int kTeardownRounds = 5;
// The child is killed (SIGALRM) if it has not finished by then: a hang fails the test instead of
// blocking the suite. A pass takes about half a second; five slow matches (up to ~3 s each on a
// loaded host, docs/fastdds.md §4) still fit.
constexpr unsigned kTeardownDeadlineS = 60;
const char* const kTeardownTopic = "TeardownSamples";

ParticipantOptions TeardownOptions(int domain) {
  ParticipantOptions o;
  o.domain_id = domain;
  o.participant_profile = "goniobias_udp_loopback";
  return o;
}

// One round: a writer with the simulator's history profile (RELIABLE, TRANSIENT_LOCAL) matched
// to the full reader, kTeardownHistory samples written, deleted by endpoints::DeleteWriter.
// Returns "" once the writer is deleted, else why the round tests nothing: no match, or a
// history acknowledged (then no heartbeat is due).
std::string WriteAndDeleteAnUnacknowledgedWriter(Participant& writer_side) {
  Participant::Entities& e = writer_side.entities();
  fdds::DataWriterQos qos =
      endpoints::WriterQos(e, "goniobias_samples_writer_history", kTeardownHistory, 1);
  qos.reliable_writer_qos().times.heartbeatPeriod = endpoints::DurationMs(0);
  qos.reliable_writer_qos().times.heartbeatPeriod.nanosec =
      static_cast<std::uint32_t>(kTeardownHeartbeatNs);
  qos.data_sharing().off();
  endpoints::MatchListener matches;
  fdds::DataWriter* w = endpoints::MakeWriter(e, e.Topic(kTeardownTopic, e.sample_type), qos,
                                              &matches, kTeardownTopic);
  if (!matches.WaitAtLeast(1, SteadyMs() + 20000)) {
    endpoints::DeleteWriter(e, w);
    return "the writer matched no reader within 20 s";
  }
  wire::idl::AngleSample wire_sample;
  // One channel in every round: the reader's one instance, full since the first round. A new
  // channel per round was refused by the reader's instance limit and then acknowledged at times.
  const std::string channel = "teardown";
  for (std::int32_t k = 0; k < kTeardownHistory; ++k) {
    InputSample s;
    s.seq = static_cast<std::uint64_t>(k) + 1;
    s.sample.t_ns = static_cast<std::int64_t>(s.seq) * 1000;
    wire::ToWire(channel, s, &wire_sample);
    (void)w->write(&wire_sample);
  }
  const bool acknowledged = w->wait_for_acknowledgments(endpoints::DurationMs(0)) ==
                            eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK;
  endpoints::DeleteWriter(e, w);
  return acknowledged ? "the reader acknowledged every sample" : "";
}

// Runs in the death-test child, a fresh process: intra-process delivery is turned off there only,
// so that the reader is a remote one (heartbeats and gaps go over UDP, as between the simulator
// and serve). Exit code 0: every round returned.
int RunTeardownRounds() {
  eprosima::fastrtps::LibrarySettingsAttributes library;
  library.intraprocess_delivery = eprosima::fastrtps::INTRAPROCESS_OFF;
  eprosima::fastrtps::xmlparser::XMLProfileManager::library_settings(library);
  const int domain = testing::TestDomain(8);
  Participant reader_side(TeardownOptions(domain));
  Participant writer_side(TeardownOptions(domain));
  // RELIABLE, KEEP_ALL, room for one sample and never taken: it acknowledges one sample at most,
  // so every writer keeps heartbeating, as it does for a killed service's reader.
  Participant::Entities& r = reader_side.entities();
  fdds::DataReaderQos rq = endpoints::ReaderQos(r, "goniobias_samples_reader_refill", 1, 1);
  rq.history().kind = fdds::KEEP_ALL_HISTORY_QOS;
  rq.data_sharing().off();
  fdds::DataReader* full_reader =
      endpoints::MakeReader(r, r.Topic(kTeardownTopic, r.sample_type), rq, nullptr, kTeardownTopic);
  int code = 0;
  for (int round = 0; round < kTeardownRounds && code == 0; ++round) {
    const std::string failed = WriteAndDeleteAnUnacknowledgedWriter(writer_side);
    if (!failed.empty()) {
      std::fprintf(stderr, "round %d: %s\n", round, failed.c_str());
      code = 3;
    }
  }
  endpoints::DeleteReader(r, full_reader);
  return code;
}

TEST(DeleteWriter, ReturnsWhileAMatchedReaderHasNotAcknowledgedTheHistory) {
  GTEST_FLAG_SET(death_test_style, "threadsafe");
  EXPECT_EXIT(
      {
        ::alarm(kTeardownDeadlineS);
        std::_Exit(RunTeardownRounds());
      },
      ::testing::ExitedWithCode(0), "");
}

}  // namespace
}  // namespace goniobias::service
