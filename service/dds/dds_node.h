// The one adapter between goniobias and Fast DDS (STYLE.md "DDS"): it owns the process's single
// DomainParticipant and every entity created from it, and is the only code that includes Fast DDS.
// Construction loads the XML profiles and creates the participant from the named profile; the
// endpoint groups (Enable*) create topics, readers and writers with QoS from named profiles plus
// resource limits sized for the channel count (Fast DDS 2.9 refuses the 11th instance by default).
// Destruction: delete_contained_entities(), then delete_participant().
//
// Errors: construction and Enable* throw std::runtime_error naming the entity that failed (edges
// only). Write*/Take* never throw; they return false/0 and count.
// Threads: WriteEstimate / WriteChannelStatus / WriteServiceStatus are thread-safe (serialised
// per writer by a mutex: they run at the estimate cadence, never per sample). TakeSamples is
// guarded so that one thread takes at a time (see below). Listeners bump atomics and either signal
// a semaphore or, with a direct sink set, take the samples themselves.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <span>
#include <string>
#include <string_view>

#include "dds/records.h"
#include "goniobias/core/estimator.h"
#include "pool/worker_pool.h"

namespace goniobias::service {

struct DdsNodeOptions {
  int domain_id = 0;
  std::string qos_file;                 // "" = DefaultQosFile()
  std::string participant_profile = "goniobias_udp_loopback";
  std::string participant_name = "goniobias";
  std::uint32_t max_channels = 1024;    // sizes every keyed reader/writer
  std::uint32_t sample_history_depth = 64;
  std::string samples_topic = "AngleSamples";
  std::string batches_topic = "AngleSampleBatches";
  std::string estimates_topic = "BiasEstimates";
  std::string channel_status_topic = "ChannelStatus";
  std::string service_status_topic = "ServiceStatus";
  // Ownership of BiasEstimates / ChannelStatus / ServiceStatus (writers and readers alike: an
  // EXCLUSIVE reader does not match a SHARED writer). Writers: OWNERSHIP_STRENGTH
  // `ownership_strength` and AUTOMATIC liveliness with `liveliness_lease_ms` (offered; see
  // participant_lease_ms for what moves ownership in Fast DDS 2.9).
  // > 0: the participant's discovery lease (Fast DDS default 20 s). In Fast DDS 2.9 this, not the
  // writer liveliness lease, is what hands a dead owner's instances to the next strongest writer.
  std::int64_t participant_lease_ms = 0;
  bool exclusive_ownership = true;
  std::uint32_t ownership_strength = 0;
  std::int64_t liveliness_lease_ms = 1000;
  // Readers (monitor): deliver an estimate only when its t_ns is newer than the last delivered
  // one of the channel (a failover or takeover can otherwise show an older estimate of the new
  // owner after a newer one of the old owner); what is dropped is counted.
  bool order_estimates_by_t_ns = true;
};

// Counters kept by listeners (DDS threads) and by Write*; read by /metrics.
struct DdsCounters {
  std::uint64_t samples_lost = 0;        // DDS-level loss reported by the samples reader
  std::uint64_t samples_rejected = 0;    // refused by the reader's resource limits
  std::uint64_t write_failures = 0;      // write() returned an error
  std::uint64_t estimates_written = 0;
  std::uint32_t sample_writers_matched = 0;  // current publications matched by sample readers
  std::uint32_t sample_readers_matched = 0;  // current subscriptions matched by sample writers
  std::uint32_t estimate_readers_matched = 0;
  std::uint32_t estimate_writers_matched = 0;
  std::uint64_t estimates_out_of_order = 0;  // reader side: dropped, t_ns not newer (see options)
};

// Path of deploy/qos/goniobias_qos.xml: $GONIOBIAS_QOS_FILE, else next to the executable
// (../share/goniobias/qos or the source tree it was built from).
std::string DefaultQosFile();

// Routes Fast DDS's log into spdlog at `level` ("error", "warning", "info"). Idempotent.
void RouteFastDdsLogToSpdlog(const std::string& level);
// Stops Fast DDS's logging thread (call once before exit, after every participant is gone).
void ShutdownFastDdsLog();

class DdsNode {
 public:
  explicit DdsNode(const DdsNodeOptions& options);
  ~DdsNode();
  DdsNode(const DdsNode&) = delete;
  DdsNode& operator=(const DdsNode&) = delete;

  // Service side: readers of samples and batches; writers of estimates and status.
  void EnableServe();
  // Simulator side: writers of samples and batches.
  void EnableSampleWriters();
  // Monitor side: readers of estimates, channel status and service status.
  void EnableMonitor();

  // Ingest: waits until a sample reader signals data (or timeout), then takes everything
  // available from both readers and calls `sink` once per sample, in arrival order per reader.
  // Returns the number of samples delivered.
  //
  // Any thread may call TakeSamples; at most one takes at a time (a lock-free combining guard:
  // a caller that finds another taker at work leaves a `pending` mark and returns, and the taker
  // loops until no mark is left), so `sink` is only ever called by one thread at a time, with
  // happens-before between consecutive takers: the single-producer contract of the pool holds.
  using SampleCallback = std::function<void(std::string_view channel_id, const InputSample&)>;
  bool WaitForData(std::int64_t timeout_us);
  std::size_t TakeSamples(const SampleCallback& sink);

  // Direct ingest: from now on the readers' listeners (Fast DDS receive threads) call
  // TakeSamples(sink) themselves as data arrives, so the reader history stays near empty. Fast
  // DDS 2.9 searches a reader's history linearly for every received change; when a separate
  // thread takes later, thousands of changes pile up and per-sample cost grows with them (perf:
  // History::get_change_nts 44 % + ReaderHistory::matches_change 21 % of the service's CPU at
  // 1,000 channels). Clear() returns once no listener is inside TakeSamples any more; call it
  // before stopping whatever `sink` feeds.
  void SetDirectSampleSink(SampleCallback sink);
  void ClearDirectSampleSink();

  bool WriteEstimate(std::string_view channel_id, const core::BiasEstimate& e,
                     std::uint64_t estimate_seq, std::int64_t published_t_ns);
  bool WriteChannelStatus(const ChannelStatusRecord& r);
  bool WriteServiceStatus(const ServiceStatusRecord& r);

  bool WriteSample(std::string_view channel_id, const InputSample& s);
  bool WriteBatch(std::string_view channel_id, std::span<const InputSample> samples);

  std::size_t TakeEstimates(const std::function<void(const EstimateRecord&)>& sink);
  std::size_t TakeChannelStatus(const std::function<void(const ChannelStatusRecord&)>& sink);
  std::size_t TakeServiceStatus(const std::function<void(const ServiceStatusRecord&)>& sink);

  // Waits (condition, not sleep) until the matched counts reach `n`, or the deadline.
  bool WaitSampleReadersMatched(std::uint32_t n, std::int64_t timeout_ms);
  bool WaitEstimateWritersMatched(std::uint32_t n, std::int64_t timeout_ms);

  // Blocks until every reliable writer had its samples acknowledged, or the timeout.
  void FlushWriters(std::int64_t timeout_ms);

  DdsCounters counters() const;

 private:
  std::size_t TakeAll(const SampleCallback& sink);  // the take itself, under TakeSamples' guard
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Maps a core estimate to its wire record: NaN/inf numbers become 0; an estimate status that
// claims numbers while s_beta or its sigma is not finite becomes "fit_diverged". Exposed for tests.
EstimateRecord ToRecord(std::string_view channel_id, const core::BiasEstimate& e,
                        std::uint64_t estimate_seq, std::int64_t published_t_ns);

}  // namespace goniobias::service
