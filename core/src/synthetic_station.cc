// A synthetic station of real scale (synthetic_station.h).
#include "goniobias/core/synthetic_station.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <queue>
#include <random>
#include <tuple>
#include <unordered_map>

#include "goniobias/core/fit.h"

namespace goniobias::core {

namespace {

// One channel's passes must stay more than the default 60 s pass gap apart: each slot holds the
// longest leg plus this margin.
constexpr double kSlotMarginS = 120.0;
constexpr double kSecondsPerDay = 86'400.0;

}  // namespace

std::string CheckStationSpec(const StationSpec& spec) {
  if (spec.n_sensors < 1 || spec.channels_per_sensor < 1 || spec.passes_per_sensor < 1) {
    return "sensors, channels per sensor and passes per sensor must be >= 1";
  }
  if (spec.dt_ns <= 0) return "the sample interval must be > 0";
  if (!(spec.min_duration_s > 0.0 && spec.min_duration_s <= spec.max_duration_s)) {
    return "leg durations must satisfy 0 < min <= max";
  }
  const double slot_s = spec.days * kSecondsPerDay / spec.passes_per_sensor;
  if (!(slot_s >= spec.max_duration_s + kSlotMarginS)) {
    char msg[160];
    std::snprintf(msg, sizeof msg,
                  "days too short: each of the %d passes per sensor needs a slot of %.0f s "
                  "(got %.0f s)",
                  spec.passes_per_sensor, spec.max_duration_s + kSlotMarginS, slot_s);
    return msg;
  }
  return "";
}

SyntheticStation MakeStation(const StationSpec& spec, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  auto uniform = [&rng](double lo, double hi) {
    return std::uniform_real_distribution<double>(lo, hi)(rng);
  };
  SyntheticStation out;
  out.sensors.reserve(static_cast<std::size_t>(spec.n_sensors));
  for (int k = 0; k < spec.n_sensors; ++k) {
    StationSensor s;
    char id[32];
    std::snprintf(id, sizeof id, "S%03d", k);
    s.sensor_id = id;
    for (int c = 0; c < spec.channels_per_sensor; ++c) {
      s.channel_ids.push_back(s.sensor_id + "/T" + std::to_string(c + 1));
    }
    s.s_beta_rad = uniform(-spec.max_abs_s_beta_rad, spec.max_abs_s_beta_rad);
    s.s_alpha_rad = uniform(-spec.max_abs_s_alpha_rad, spec.max_abs_s_alpha_rad);
    s.sigma_beta_rad = uniform(spec.min_sigma_rad, spec.max_sigma_rad);
    s.sigma_alpha_rad = uniform(spec.min_sigma_rad, spec.max_sigma_rad);
    out.sensors.push_back(std::move(s));
  }
  const double slot_s = spec.days * kSecondsPerDay / spec.passes_per_sensor;
  for (int k = 0; k < spec.n_sensors; ++k) {
    const StationSensor& sensor = out.sensors[static_cast<std::size_t>(k)];
    for (int p = 0; p < spec.passes_per_sensor; ++p) {
      StationLeg leg;
      leg.sensor = k;
      leg.channel = p % spec.channels_per_sensor;
      const double duration_s = uniform(spec.min_duration_s, spec.max_duration_s);
      // Start anywhere in the slot that leaves the margin after the leg; whole milliseconds so
      // that a CSV with millisecond times holds the stamps exactly.
      const double start_s = p * slot_s + uniform(0.0, slot_s - duration_s - kSlotMarginS);
      const double bearing_rad = uniform(-kPi, kPi);  // sensor -> aircraft, from north
      const double range_m = uniform(spec.min_start_range_m, spec.max_start_range_m);
      const double height_m = uniform(spec.min_height_m, spec.max_height_m);
      const double heading_rad =
          bearing_rad + kPi + uniform(-spec.max_heading_offset_rad, spec.max_heading_offset_rad);
      const double speed_mps = uniform(spec.min_speed_mps, spec.max_speed_mps);
      StraightLegSpec& s = leg.spec;
      s.start_enu_m = {range_m * std::sin(bearing_rad), range_m * std::cos(bearing_rad), height_m};
      s.velocity_enu_mps = {speed_mps * std::sin(heading_rad), speed_mps * std::cos(heading_rad),
                            0.0};
      s.duration_s = duration_s;
      s.t0_ns = spec.t0_ns + static_cast<std::int64_t>(std::llround(start_s * 1e3)) * 1'000'000;
      s.dt_ns = spec.dt_ns;
      s.s_beta_rad = sensor.s_beta_rad;
      s.s_alpha_rad = sensor.s_alpha_rad;
      s.sigma_beta_rad = sensor.sigma_beta_rad;
      s.sigma_alpha_rad = sensor.sigma_alpha_rad;
      leg.noise_seed = rng();
      out.legs.push_back(leg);
    }
  }
  std::stable_sort(out.legs.begin(), out.legs.end(), [](const StationLeg& a, const StationLeg& b) {
    return a.spec.t0_ns < b.spec.t0_ns;
  });
  return out;
}

std::vector<Sample> MakeStationLeg(const StationLeg& leg) {
  std::mt19937_64 rng(leg.noise_seed);
  return MakeStraightLeg(leg.spec, rng);
}

double StationLegCrlbSigmaSBetaRad(const StationLeg& leg) {
  StraightLegSpec clean = leg.spec;
  clean.add_noise = false;
  std::mt19937_64 unused(0);
  const std::array<double, 3> n = StraightLegNormal(leg.spec);
  return CrlbSigmaSBetaRad(MakeStraightLeg(clean, unused), leg.spec.s_beta_rad,
                           Eigen::Vector3d(n[0], n[1], n[2]));
}

void ForEachStationSample(const SyntheticStation& station,
                          const std::function<void(const StationLeg&, const Sample&)>& sink) {
  // A merge of the open legs by next sample time. A leg is opened (its samples made) once no
  // sample pending is earlier than its start, so the heap's top is always the earliest sample.
  using Item = std::tuple<std::int64_t, std::size_t, std::size_t>;  // t_ns, leg, position
  std::priority_queue<Item, std::vector<Item>, std::greater<>> heap;
  std::unordered_map<std::size_t, std::vector<Sample>> open;
  std::size_t next_leg = 0;
  const std::size_t n_legs = station.legs.size();
  while (next_leg < n_legs || !heap.empty()) {
    while (next_leg < n_legs &&
           (heap.empty() || station.legs[next_leg].spec.t0_ns <= std::get<0>(heap.top()))) {
      std::vector<Sample> samples = MakeStationLeg(station.legs[next_leg]);
      if (!samples.empty()) {
        heap.emplace(samples.front().t_ns, next_leg, 0);
        open.emplace(next_leg, std::move(samples));
      }
      ++next_leg;
    }
    if (heap.empty()) continue;
    const auto [t_ns, leg, pos] = heap.top();
    heap.pop();
    const std::vector<Sample>& samples = open.at(leg);
    sink(station.legs[leg], samples[pos]);
    if (pos + 1 < samples.size()) {
      heap.emplace(samples[pos + 1].t_ns, leg, pos + 1);
    } else {
      open.erase(leg);
    }
  }
}

}  // namespace goniobias::core
