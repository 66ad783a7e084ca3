// `goniobias example`: writes a synthetic recorded CSV with known biases (the format `estimate`
// reads), for the offline demo and for trying the estimator without a sensor.
#include <cmath>
#include <cstdio>
#include <fstream>
#include <memory>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "cli/estimate_command.h"
#include "cli/example_station.h"
#include "common/exit_code.h"
#include "goniobias/core/synthetic.h"
#include "goniobias/core/synthetic_two_sensor.h"

namespace goniobias::cli {

using core::kRadToArcsec;
using core::kRadToDeg;
using nlohmann::json;

namespace {

bool WriteText(const std::string& path, const std::string& text) {
  std::ofstream f(path);
  f << text;
  f.close();
  if (!f) std::fprintf(stderr, "%s: cannot write file\n", path.c_str());
  return static_cast<bool>(f);
}

// Two sensors 8 km apart watch one aircraft leg (300 s at 200 m/s, 10 Hz each, 5 arcsec noise,
// the second sensor's epochs 37 ms after the first's): the case of docs/two_sensor.md, written
// as channels A/TGT-1 and B/TGT-1 plus the station file that places A and B. Both biases of both
// sensors are known, so `estimate --station` can be checked against the truth.
int WriteTwoSensorExample(const std::string& csv_path, const std::string& station_path,
                          const std::string& truth_path, unsigned seed) {
  core::TwoSensorScenario sc;
  sc.s_beta_rad = {20.0 * core::kArcsecToRad, -35.0 * core::kArcsecToRad};
  sc.s_alpha_rad = {60.0 * core::kArcsecToRad, -45.0 * core::kArcsecToRad};
  std::mt19937_64 rng(seed);
  const core::TwoSensorTracks tracks = core::MakeTwoSensorTracks(sc, rng);
  const char* ids[2] = {"A", "B"};
  std::ostringstream csv;
  csv << "# goniobias example: two sensors, one target leg, seed " << seed << "\n";
  csv << "channel_id,t_s,beta_deg,alpha_deg,sigma_beta_arcsec,sigma_alpha_arcsec\n";
  csv.precision(15);
  for (int k = 0; k < 2; ++k) {
    for (const core::Sample& s : tracks.samples[k]) {
      csv << ids[k] << "/TGT-1," << static_cast<double>(s.t_ns) * 1e-9 << ','
          << s.beta_rad * kRadToDeg << ',' << s.alpha_rad * kRadToDeg << ','
          << s.sigma_beta_rad * kRadToArcsec << ',' << s.sigma_alpha_rad * kRadToArcsec << '\n';
    }
  }
  json station = {{"sensors", json::object()}};
  json truth = {{"sensors", json::object()}};
  for (int k = 0; k < 2; ++k) {
    station["sensors"][ids[k]] = {{"lat_deg", sc.sensors[k].lat_deg},
                                  {"lon_deg", sc.sensors[k].lon_deg},
                                  {"height_m", sc.sensors[k].height_m}};
    truth["sensors"][ids[k]] = {{"s_beta_rad", sc.s_beta_rad[k]},
                                {"s_alpha_rad", sc.s_alpha_rad[k]}};
  }
  if (!WriteText(csv_path, csv.str()) || !WriteText(station_path, station.dump(2) + "\n")) return 2;
  if (!truth_path.empty() && !WriteText(truth_path, truth.dump(2) + "\n")) return 2;
  std::fprintf(stderr, "example: wrote 2 sensors x %zu samples to %s, the station to %s\n",
               tracks.samples[0].size(), csv_path.c_str(), station_path.c_str());
  return kExitOk;
}

}  // namespace

void RegisterExampleCommand(CLI::App& app, int* exit_code) {
  struct Args {
    std::string output;
    std::string truth_out;
    int channels = 6;
    int samples = 300;
    unsigned seed = 1;
    std::string station_out;
    bool station_scale = false;
    core::StationSpec station;
  };
  auto args = std::make_shared<Args>();
  CLI::App* cmd = app.add_subcommand(
      "example",
      "Write a synthetic recorded CSV (the format `estimate` reads) with known biases: planar\n"
      "tracks of varied geometry, 10 arcsec noise, plus one channel with a few unusable rows and\n"
      "one channel whose plane contains the pole axis (S_beta unobservable).");
  cmd->add_option("--output,-o", args->output, "CSV file to write")->required();
  cmd->add_option("--truth-out", args->truth_out, "JSON file for the biases used");
  cmd->add_option("--channels", args->channels, "number of good channels")
      ->capture_default_str()
      ->check(CLI::Range(1, 100000));
  cmd->add_option("--samples", args->samples, "samples per channel")
      ->capture_default_str()
      ->check(CLI::Range(3, 1000000));
  cmd->add_option("--seed", args->seed, "random seed")->capture_default_str();
  cmd->add_option("--station-out", args->station_out,
                  "instead: write a two-sensor case (channels A/TGT-1 and B/TGT-1, 8 km apart,\n"
                  "one 300 s leg, known S_beta and S_alpha of both) and its station file here,\n"
                  "for `estimate --input FILE --station STATION`");
  CLI::Option* scale = cmd->add_flag(
      "--station-scale", args->station_scale,
      "instead: write a station of real scale (channels S000/T1, S000/T2, ...): az/el sensors,\n"
      "each with its own constant S_beta and S_alpha (uniform within +-120 arcsec) shared by its\n"
      "channels and 3-5 arcsec noise; straight level legs at 10 Hz, 3-5 min long, starting\n"
      "10-40 km away at 1.5-9 km height, flying at 180-220 m/s within 20 deg of the line to the\n"
      "sensor (so many pass near the zenith); one leg per equal slot of the span. --truth-out\n"
      "gets per sensor S_beta in arcsec and the combined CRLB, per leg its CRLB");
  cmd->add_option("--sensors", args->station.n_sensors, "with --station-scale: sensors")
      ->capture_default_str()
      ->check(CLI::Range(1, 100000))
      ->needs(scale);
  cmd->add_option("--channels-per-sensor", args->station.channels_per_sensor,
                  "with --station-scale: channels (targets) per sensor")
      ->capture_default_str()
      ->check(CLI::Range(1, 100))
      ->needs(scale);
  cmd->add_option("--passes-per-sensor", args->station.passes_per_sensor,
                  "with --station-scale: straight legs per sensor, dealt to its channels in turn")
      ->capture_default_str()
      ->check(CLI::Range(1, 100000))
      ->needs(scale);
  cmd->add_option("--days", args->station.days,
                  "with --station-scale: span of the passes in days (each pass needs a slot of\n"
                  "at least 7 min)")
      ->capture_default_str()
      ->check(CLI::PositiveNumber)
      ->needs(scale);
  scale->excludes("--station-out")->excludes("--channels")->excludes("--samples");
  cmd->callback([args, exit_code]() {
    if (args->station_scale) {
      *exit_code =
          WriteStationScaleExample(args->station, args->seed, args->output, args->truth_out);
      return;
    }
    if (!args->station_out.empty()) {
      *exit_code =
          WriteTwoSensorExample(args->output, args->station_out, args->truth_out, args->seed);
      return;
    }
    std::ofstream out(args->output);
    if (!out) {
      std::fprintf(stderr, "%s: cannot write file\n", args->output.c_str());
      *exit_code = kExitUsage;
      return;
    }
    std::mt19937_64 rng(args->seed);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    json truth = {{"channels", json::object()}};
    out << "# goniobias example: synthetic planar tracks, seed " << args->seed << "\n";
    out << "channel_id,t_s,beta_deg,alpha_deg,sigma_beta_arcsec,sigma_alpha_arcsec\n";
    out.precision(12);
    struct Rows {
      std::string id;
      std::vector<core::Sample> s;
    };
    std::vector<Rows> all;
    const int total = args->channels + 2;
    for (int c = 0; c < total; ++c) {
      core::TrackSpec spec;
      spec.inclination_rad = (15.0 + 60.0 * u(rng)) * core::kDegToRad;
      spec.node_rad = 360.0 * u(rng) * core::kDegToRad;
      spec.phase_start_rad = 360.0 * u(rng) * core::kDegToRad;
      spec.arc_rad = (50.0 + 70.0 * u(rng)) * core::kDegToRad;
      spec.n_samples = args->samples;
      spec.s_beta_rad = (u(rng) - 0.5) * 0.4 * core::kDegToRad;
      spec.s_alpha_rad = (u(rng) - 0.5) * 2.0 * core::kDegToRad;
      char id[32];
      if (c == args->channels) {
        std::snprintf(id, sizeof id, "bad-rows");
      } else if (c == args->channels + 1) {
        std::snprintf(id, sizeof id, "polar-plane");
        spec.inclination_rad = 90.0 * core::kDegToRad;  // the plane contains the pole axis
        spec.phase_start_rad = 10.0 * core::kDegToRad;
        spec.arc_rad = 60.0 * core::kDegToRad;
      } else {
        std::snprintf(id, sizeof id, "sensor%02d-obj%02d", c % 4 + 1, c / 4 + 1);
      }
      Rows r{id, core::MakeTrack(spec, rng)};
      if (c == args->channels) {  // a few unusable rows among good ones
        r.s[10].beta_rad = NAN;
        r.s[20].beta_rad = 95.0 * core::kDegToRad;
        r.s[30].sigma_beta_rad = -1.0 * core::kArcsecToRad;
      }
      truth["channels"][id] = {{"s_beta_rad", spec.s_beta_rad}, {"s_alpha_rad", spec.s_alpha_rad}};
      all.push_back(std::move(r));
    }
    // Interleave channels row by row, as a live recording would.
    for (int i = 0; i < args->samples; ++i) {
      for (const Rows& r : all) {
        const core::Sample& s = r.s[i];
        out << r.id << ',' << static_cast<double>(s.t_ns) * 1e-9 << ',' << s.beta_rad * kRadToDeg
            << ',' << s.alpha_rad * kRadToDeg << ',' << s.sigma_beta_rad * kRadToArcsec << ','
            << s.sigma_alpha_rad * kRadToArcsec << '\n';
      }
    }
    if (!args->truth_out.empty()) {
      std::ofstream tf(args->truth_out);
      tf << truth.dump(2) << "\n";
      if (!tf) {
        std::fprintf(stderr, "%s: cannot write file\n", args->truth_out.c_str());
        *exit_code = kExitUsage;
        return;
      }
    }
    std::fprintf(stderr, "example: wrote %d channels x %d samples to %s\n", total, args->samples,
                 args->output.c_str());
  });
}

}  // namespace goniobias::cli
