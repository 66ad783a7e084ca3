// The live joint-track stage (docs/two_sensor.md "Live"): closed passes of channels of station
// sensors come in from the workers, and two passes of one target (core::TargetIdOf) seen by two
// different station sensors whose spans overlap are fitted together (core::EstimateTwoSensor),
// which gives S_alpha and S_beta of both sensors. The same rule as the offline association
// (cli/association.h), applied to passes instead of whole channels.
//
// Why a stage of its own: the channels of one target on different sensors live on different
// workers (a worker owns every channel of a sensor), so no worker sees both passes. Passes close
// rarely (one per channel per pass, seconds to hours apart), so the stage's inbox is a plain
// mutex-protected vector: THE ONE LOCK of the joint-track path. It also guards the table of
// each sensor's latest single-sensor estimate and joint result, which the workers read when
// they publish a sensor estimate (also once per pass). The per-sample path never touches it.
//
// Honesty: a fit that is not kOk (chi-square rejects the joint trajectory, weak or degenerate
// geometry, a fit error) is published with its status and reason and counted as refused, but
// never gives a sensor an S_alpha nor changes its S_beta (JointState keeps the last ok numbers,
// which an ok fit only replaces).
//
// This header does not include Fast DDS: the stage is tested without DDS (the publisher is a
// callback).
#pragma once

#include <array>
#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <map>
#include <mutex>
#include <string>
#include <string_view>
#include <thread>
#include <vector>

#include "goniobias/core/estimator.h"
#include "goniobias/core/sensor_estimate.h"
#include "goniobias/core/two_sensor.h"
#include "goniobias/core/types.h"
#include "pipeline/station_sensors.h"

namespace goniobias::service {

struct JointTrackOptions {
  StationSensors station;      // sensors that may form joint tracks (>= 2 to do anything)
  core::TwoSensorOptions fit;  // model, clock offset; max_abs_bias_rad from the estimator
  std::size_t max_passes_per_target = 8;  // recent closed passes kept per target for pairing
  std::size_t max_inbox = 1024;           // closed passes waiting; beyond, refused and counted
  std::int64_t idle_wait_ms = 100;        // the stage thread's timed wait between inbox checks
};

// A closed pass of a station channel, as a worker hands it over (a copy of its samples).
struct ClosedPass {
  std::string channel_id;
  std::string sensor_id;
  std::int64_t t_first_ns = 0, t_last_ns = 0;
  std::vector<core::Sample> samples;  // valid, sigmas resolved, time order
  bool truncated = false;             // recording stopped at max_pass_samples: not fitted
  double s_beta_start_rad = 0.0;      // the pass's single-sensor S_beta (0 when it had none)
};

// One joint fit of two passes.
struct JointFit {
  std::string target_id;
  std::array<std::string, 2> channel_id, sensor_id;  // [0]: the pass that closed first
  std::int64_t overlap_ns = 0;
  core::EstimateStatus status = core::EstimateStatus::kFitDiverged;
  std::string reason;                // "" when ok
  core::TwoSensorEstimate estimate;  // numbers only when the fit ran (fit_ran)
  bool fit_ran = false;
};

// A sensor's joint-track state, for its SensorBiasEstimates. The numbers come from the latest
// kOk fit only (NaN while there is none); status/reason/partner/chi2 describe the latest fit,
// whatever its status.
struct JointState {
  bool has_fit = false;  // any fit (ok or not) involved this sensor
  core::EstimateStatus status = core::EstimateStatus::kFitDiverged;
  std::string reason;
  std::string partner_sensor_id;
  double chi2 = core::kNaN, chi2_threshold = core::kNaN;
  int dof = 0;
  bool has_ok = false;  // the numbers below are from an ok fit
  double s_alpha_rad = core::kNaN, sigma_s_alpha_rad = core::kNaN;
  double s_beta_rad = core::kNaN, sigma_s_beta_rad = core::kNaN;
  std::uint64_t fits = 0, fits_ok = 0;
};

// A sensor's latest single-sensor estimate, as its worker published it.
struct SingleSensorState {
  bool has = false;
  core::SensorEstimate estimate;
  std::uint64_t seq = 0;
};

struct JointTrackCounters {
  std::atomic<std::uint64_t> passes_received{0};   // closed passes submitted
  std::atomic<std::uint64_t> passes_dropped{0};    // refused: inbox full, or stage stopped
  std::atomic<std::uint64_t> passes_truncated{0};  // more than max_pass_samples: not fitted
  std::atomic<std::uint64_t> fits_run{0};          // every pairing attempted, any outcome
  std::atomic<std::uint64_t> fits_ok{0};
  std::atomic<std::uint64_t> fits_refused{0};  // not ok: chi-square, geometry or a fit error
};

class JointTrackStage {
 public:
  // Called on the stage thread (or ProcessPending's caller) after each fit, with the fit and the
  // two sensors' states after it. Must not throw.
  using Publish = std::function<void(const JointFit& fit, const std::array<JointState, 2>& joint,
                                     const std::array<SingleSensorState, 2>& single)>;

  JointTrackStage(JointTrackOptions options, Publish publish);
  ~JointTrackStage();  // Stop()
  JointTrackStage(const JointTrackStage&) = delete;
  JointTrackStage& operator=(const JointTrackStage&) = delete;

  // Whether `sensor_id` is in the station (a channel of it records its passes).
  bool InStation(std::string_view sensor_id) const {
    return options_.station.find(sensor_id) != options_.station.end();
  }

  // Any thread (the workers). Takes the lock briefly; moves the pass into the inbox and wakes
  // the stage thread. False (counted passes_dropped) when the inbox is full or the stage
  // stopped. Never throws (an allocation failure is counted as a drop).
  bool Submit(ClosedPass&& pass) noexcept;

  // Any thread (a worker publishing a sensor estimate): records the sensor's latest
  // single-sensor estimate and returns its joint state, under the lock.
  JointState OnSensorEstimate(std::string_view sensor_id, const core::SensorEstimate& e,
                              std::uint64_t seq);
  JointState Joint(std::string_view sensor_id) const;

  // Takes every pass in the inbox and pairs and fits them, calling Publish after each fit;
  // returns the number of passes taken. The stage thread's body; tests call it directly
  // (without Start). Not concurrently with itself.
  std::size_t ProcessPending();

  // The stage thread: ProcessPending whenever passes arrive (timed wait otherwise). Stop()
  // processes what is left in the inbox (the passes the drain closed), then joins. Idempotent.
  void Start();
  void Stop();

  const JointTrackCounters& counters() const { return counters_; }
  const JointTrackOptions& options() const { return options_; }

 private:
  void Pair(const ClosedPass& pass);
  JointFit Fit(const ClosedPass& first, const ClosedPass& second, std::int64_t overlap_ns);

  const JointTrackOptions options_;
  const Publish publish_;
  JointTrackCounters counters_;

  // THE ONE LOCK: guards inbox_, stopping_, single_ and joint_ (see the file comment).
  mutable std::mutex mutex_;
  std::condition_variable wake_;
  std::vector<ClosedPass> inbox_;
  bool stopping_ = false;
  std::map<std::string, SingleSensorState, std::less<>> single_;
  std::map<std::string, JointState, std::less<>> joint_;

  // Stage thread only: recent closed passes per target, oldest first.
  std::map<std::string, std::deque<ClosedPass>, std::less<>> recent_;
  std::thread thread_;
  bool started_ = false;
};

}  // namespace goniobias::service
