// The service's metrics in the Prometheus text exposition format (version 0.0.4), served on
// /metrics (app/http_endpoint.h). Metric names and labels are a public contract
// (docs/service.md "Metrics"; tests/integration checks them).
#pragma once

#include <cstdint>
#include <ostream>
#include <string>

#include "app/estimate_sink.h"
#include "app/pool_totals.h"
#include "app/store_sink.h"
#include "dds/estimate_publisher.h"
#include "dds/sample_ingest.h"
#include "pool/joint_track_stage.h"
#include "pool/worker_pool.h"
#include "shard/shard_filter.h"

namespace goniobias::service {

// Everything /metrics reads; each is read with relaxed loads from the HTTP thread.
struct MetricsSources {
  const WorkerPool& pool;
  const SampleIngest& ingest;
  const EstimatePublisher& publisher;
  const DdsEstimateSink& sink;
  const ShardFilter& shard;
  std::uint32_t ownership_strength = 0;
  const Participant* participant = nullptr;  // for the security refusals; null: not shown
  const StoringSink* store = nullptr;        // the sensor store (store.dir); null: not shown
  const JointTrackStage* joint = nullptr;    // joint tracks (station.sensors); null: not shown
};

// The sample accounting of the exposition (received, accepted, rejected by reason), from `t`.
void AppendSampleAccounting(const PoolTotals& t, std::ostream& os);

// The whole exposition. Any thread; allocates the text.
std::string PrometheusText(const MetricsSources& m, bool shutting_down);

}  // namespace goniobias::service
