// `goniobias history` (see history_command.h).
#include "cli/history_command.h"

#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <iostream>
#include <map>
#include <memory>
#include <sstream>
#include <stdexcept>
#include <vector>

#include "common/exit_code.h"
#include "config/service_config.h"
#include "store/sensor_store.h"

namespace goniobias::cli {

namespace {

using nlohmann::json;
using service::StoredPass;
using service::StoredSensorState;
constexpr double kRadToArcsec = 206264.80624709636;

// JSON null for NaN (JSON has no NaN).
json Num(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

std::string Utc(std::int64_t t_ns) {
  const std::time_t s = static_cast<std::time_t>(t_ns / 1'000'000'000);
  std::tm tm{};
  gmtime_r(&s, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%S", &tm);
  char ms[8];
  std::snprintf(
      ms, sizeof ms, ".%03dZ",
      static_cast<int>((t_ns % 1'000'000'000 + 1'000'000'000) % 1'000'000'000 / 1'000'000));
  return std::string(buf) + ms;
}

std::string Arcsec(double rad, int decimals = 2) {
  if (!std::isfinite(rad)) return "-";
  char b[32];
  std::snprintf(b, sizeof b, "%.*f", decimals, rad * kRadToArcsec);
  return b;
}

// Whether a pass is folded into the sensor's latest estimate: status ok, not named disagreeing,
// within the span of the passes used since the last restart (a step drops the earlier ones).
bool UsedInLatest(const StoredPass& p, const StoredSensorState* latest) {
  if (latest == nullptr || !p.ok()) return false;
  const core::SensorEstimate& e = latest->estimate;
  if (e.status == core::SensorStatus::kNoPasses || e.passes_used == 0) return false;
  if (std::find(e.disagreeing_pass_ids.begin(), e.disagreeing_pass_ids.end(), p.pass_id) !=
      e.disagreeing_pass_ids.end()) {
    return false;
  }
  return p.t_first_ns >= e.t_first_ns && p.t_last_ns <= e.t_last_ns;
}

json PassJson(const StoredPass& p, bool used) {
  return {{"pass_id", p.pass_id},
          {"channel_id", p.channel_id},
          {"pass_index", p.pass_index},
          {"t_first_ns", p.t_first_ns},
          {"t_last_ns", p.t_last_ns},
          {"t_first_utc", Utc(p.t_first_ns)},
          {"duration_s", static_cast<double>(p.t_last_ns - p.t_first_ns) * 1e-9},
          {"n_raw_samples", p.n_raw_samples},
          {"end", p.pass_end},
          {"status", p.status},
          {"s_beta_rad", Num(p.s_beta_rad)},
          {"sigma_s_beta_rad", Num(p.sigma_s_beta_rad)},
          {"s_beta_arcsec", Num(p.s_beta_rad * kRadToArcsec)},
          {"sigma_arcsec", Num(p.sigma_s_beta_rad * kRadToArcsec)},
          {"used", used}};
}

json StateJson(const StoredSensorState& s) {
  const core::SensorEstimate& e = s.estimate;
  return {{"estimate_seq", s.estimate_seq},
          {"after_pass_id", static_cast<std::int64_t>(s.estimate_seq) - 1},
          {"status", std::string(core::ToString(e.status))},
          {"reason", s.reason},
          {"s_beta_rad", Num(e.s_beta_rad)},
          {"sigma_s_beta_rad", Num(e.sigma_s_beta_rad)},
          {"s_beta_arcsec", Num(e.s_beta_rad * kRadToArcsec)},
          {"sigma_arcsec", Num(e.sigma_s_beta_rad * kRadToArcsec)},
          {"passes_seen", e.passes_seen},
          {"passes_used", e.passes_used},
          {"consistency_chi2", Num(e.consistency_chi2)},
          {"consistency_dof", e.consistency_dof},
          {"consistency_threshold", Num(e.consistency_threshold)},
          {"disagreeing_pass_ids", e.disagreeing_pass_ids},
          {"steps_detected", e.steps_detected},
          {"t_estimate_ns", e.t_estimate_ns},
          {"t_estimate_utc", Utc(e.t_estimate_ns)}};
}

// The first executable `name` on PATH, or "".
std::string FindOnPath(const std::string& name) {
  const char* path = std::getenv("PATH");
  std::stringstream dirs(path != nullptr ? path : "");
  std::string d;
  while (std::getline(dirs, d, ':')) {
    if (d.empty()) continue;
    std::string candidate = d;
    candidate += '/';
    candidate += name;
    if (::access(candidate.c_str(), X_OK) == 0) return candidate;
  }
  return "";
}

// The gnuplot script: data inline (data blocks), x = sample time (UTC).
std::string PlotScript(const std::string& sensor, const std::string& png,
                       const std::vector<StoredPass>& passes, const std::vector<bool>& used,
                       const std::vector<StoredSensorState>& states) {
  std::ostringstream s;
  s.precision(12);
  s << "set terminal pngcairo size 1100,520 font 'Sans,10' noenhanced\n"
    << "set output '" << png << "'\n"
    << "set title 'goniobias history: sensor " << sensor << " (" << passes.size() << " passes)'\n"
    << "set xdata time\nset timefmt '%s'\nset format x \"%m-%d\\n%H:%M\"\n"
    << "set xlabel 'sample time (UTC)'\nset ylabel 'S_beta [arcsec]'\nset grid\n"
    << "set key outside right top\n";
  // Blocks: 0 passes used, 1 passes not used (ok but gated, or before a step), 2 the sensor's
  // estimate after each pass (its +-1 sigma band).
  const auto mid_s = [](std::int64_t a, std::int64_t b) {
    return 0.5 * (static_cast<double>(a) + static_cast<double>(b)) * 1e-9;
  };
  std::size_t n_block[2] = {0, 0};
  for (int block = 0; block < 2; ++block) {
    s << "$passes" << block << " << EOD\n";
    for (std::size_t i = 0; i < passes.size(); ++i) {
      const StoredPass& p = passes[i];
      if (!p.ok() || used[i] != (block == 0)) continue;
      s << mid_s(p.t_first_ns, p.t_last_ns) << " " << p.s_beta_rad * kRadToArcsec << " "
        << p.sigma_s_beta_rad * kRadToArcsec << "\n";
      ++n_block[block];
    }
    s << "EOD\n";
  }
  double x0 = 1e300, x1 = -1e300;
  std::map<int, double> pass_end_s;  // pass_id -> its last sample, s
  for (const StoredPass& p : passes) {
    x0 = std::min(x0, static_cast<double>(p.t_first_ns) * 1e-9);
    x1 = std::max(x1, static_cast<double>(p.t_last_ns) * 1e-9);
    pass_end_s[p.pass_id] = static_cast<double>(p.t_last_ns) * 1e-9;
  }
  const double pad = std::max(60.0, 0.03 * (x1 - x0));
  // The sensor's estimate holds from the end of the pass that produced it to the end of the
  // next one: a piecewise-constant band (two points per estimate).
  struct Step {
    double t_s, s_arcsec, sigma_arcsec;
  };
  std::vector<Step> steps;
  for (const StoredSensorState& st : states) {
    const core::SensorEstimate& e = st.estimate;
    if (!std::isfinite(e.s_beta_rad) || !std::isfinite(e.sigma_s_beta_rad)) continue;
    const auto it = pass_end_s.find(static_cast<int>(st.estimate_seq) - 1);
    const double t = it != pass_end_s.end() ? it->second : static_cast<double>(e.t_last_ns) * 1e-9;
    steps.push_back({t, e.s_beta_rad * kRadToArcsec, e.sigma_s_beta_rad * kRadToArcsec});
  }
  s << "$sensor << EOD\n";
  for (std::size_t i = 0; i < steps.size(); ++i) {
    const double until = i + 1 < steps.size() ? steps[i + 1].t_s : x1 + pad / 2;
    for (const double t : {steps[i].t_s, until}) {
      s << t << " " << steps[i].s_arcsec << " " << steps[i].sigma_arcsec << "\n";
    }
  }
  s << "EOD\n";
  const std::size_t n_sensor = steps.size();
  s << "set xrange [" << x0 - pad << ":" << x1 + pad << "]\n";
  // Only blocks with points (gnuplot refuses an empty one); a sensor with no number at all is
  // drawn as an empty frame.
  std::vector<std::string> items;
  if (n_sensor > 0) {
    items.emplace_back(
        "$sensor using 1:($2-$3):($2+$3) with filledcurves fs transparent solid 0.25 "
        "lc rgb '#1b9e77' title 'sensor estimate +-1 sigma'");
    items.emplace_back("$sensor using 1:2 with lines lw 2 lc rgb '#1b9e77' title 'sensor S_beta'");
  }
  if (n_block[0] > 0) {
    items.emplace_back(
        "$passes0 using 1:2:3 with yerrorbars pt 7 ps 0.8 lc rgb '#d95f02' "
        "title 'pass S_beta +-1 sigma (used)'");
  }
  if (n_block[1] > 0) {
    items.emplace_back(
        "$passes1 using 1:2:3 with yerrorbars pt 6 ps 0.8 lc rgb '#7570b3' "
        "title 'pass (not used)'");
  }
  if (items.empty()) items.emplace_back("NaN notitle");
  s << "plot ";
  for (std::size_t i = 0; i < items.size(); ++i) s << (i == 0 ? "" : ", \\\n     ") << items[i];
  s << "\n";
  return s.str();
}

int Plot(const std::string& script, const std::string& png, std::ostream& err) {
  const std::string gnuplot = FindOnPath("gnuplot");
  if (gnuplot.empty()) {
    err << "goniobias history: --plot " << png
        << ": gnuplot not found on PATH (Debian: apt-get install gnuplot-nox)\n";
    return kExitFailure;
  }
  FILE* p = ::popen((gnuplot + " 2>&1").c_str(), "w");
  if (p == nullptr) {
    err << "goniobias history: --plot " << png << ": cannot run " << gnuplot << "\n";
    return kExitFailure;
  }
  std::fwrite(script.data(), 1, script.size(), p);
  const int st = ::pclose(p);
  std::error_code ec;
  if (st != 0 || !std::filesystem::exists(png, ec) || std::filesystem::file_size(png, ec) == 0) {
    err << "goniobias history: --plot " << png << ": gnuplot failed (exit status " << st << ")\n";
    return kExitFailure;
  }
  return kExitOk;
}

}  // namespace

int RunHistory(const HistoryArgs& a, std::ostream& out, std::ostream& err) {
  std::string dir = a.store_dir;
  if (dir.empty() && !a.config_file.empty()) {
    try {
      dir = service::LoadServiceConfigFile(a.config_file).store.dir;
    } catch (const std::exception& e) {
      err << "goniobias history: --config " << a.config_file << ": " << e.what() << "\n";
      return kExitFailure;
    }
    if (dir.empty()) {
      err << "goniobias history: --config " << a.config_file
          << ": store.dir is empty (the store is off)\n";
      return kExitUsage;
    }
  }
  if (dir.empty()) {
    err << "goniobias history: give --store DIR or --config FILE (its store.dir)\n";
    return kExitUsage;
  }
  std::unique_ptr<service::SensorStore> store;
  std::vector<StoredPass> passes;
  std::vector<StoredSensorState> states;
  std::vector<std::string> known;
  try {
    store = service::SensorStore::OpenReadOnly(dir);
    passes = store->Passes(a.sensor_id);
    states = store->States(a.sensor_id);
    if (states.empty()) known = store->SensorIds();
  } catch (const std::exception& e) {
    err << "goniobias history: " << e.what() << "\n";
    return kExitFailure;
  }
  if (states.empty()) {
    err << "goniobias history: sensor '" << a.sensor_id << "' is not in store " << store->path()
        << " (" << known.size() << " sensors stored";
    for (std::size_t i = 0; i < known.size() && i < 20; ++i) {
      err << (i == 0 ? ": " : ", ") << known[i];
    }
    err << ")\n";
    return kExitUsage;
  }
  const StoredSensorState& latest = states.back();
  std::vector<bool> used(passes.size());
  for (std::size_t i = 0; i < passes.size(); ++i) used[i] = UsedInLatest(passes[i], &latest);

  if (a.json) {
    json j;
    j["type"] = "sensor_history";
    j["sensor_id"] = a.sensor_id;
    j["store"] = store->path();
    j["latest"] = StateJson(latest);
    j["passes"] = json::array();
    for (std::size_t i = 0; i < passes.size(); ++i)
      j["passes"].push_back(PassJson(passes[i], used[i]));
    j["estimates"] = json::array();
    for (const StoredSensorState& s : states) j["estimates"].push_back(StateJson(s));
    out << j.dump() << "\n";
  } else {
    const core::SensorEstimate& e = latest.estimate;
    out << "sensor " << a.sensor_id << " (store " << store->path() << ")\n"
        << "latest: " << core::ToString(e.status) << (latest.reason.empty() ? "" : " (")
        << latest.reason << (latest.reason.empty() ? "" : ")") << "  S_beta "
        << Arcsec(e.s_beta_rad) << " +- " << Arcsec(e.sigma_s_beta_rad) << " arcsec  passes used "
        << e.passes_used << " of " << e.passes_seen << "  chi2 "
        << (std::isfinite(e.consistency_chi2) ? std::to_string(e.consistency_chi2) : "-") << " / "
        << e.consistency_dof << " dof  steps " << e.steps_detected << "\n\n";
    char line[256];
    out << "passes:\n";
    std::snprintf(line, sizeof line, "%5s  %-24s %4s  %-24s %10s %13s %12s  %-22s %4s\n", "pass",
                  "channel", "idx", "t_first_utc", "duration_s", "S_beta_arcsec", "sigma_arcsec",
                  "status", "used");
    out << line;
    for (std::size_t i = 0; i < passes.size(); ++i) {
      const StoredPass& p = passes[i];
      std::snprintf(line, sizeof line, "%5d  %-24s %4d  %-24s %10.1f %13s %12s  %-22s %4s\n",
                    p.pass_id, p.channel_id.c_str(), p.pass_index, Utc(p.t_first_ns).c_str(),
                    static_cast<double>(p.t_last_ns - p.t_first_ns) * 1e-9,
                    Arcsec(p.s_beta_rad).c_str(), Arcsec(p.sigma_s_beta_rad).c_str(),
                    p.status.c_str(), used[i] ? "yes" : "no");
      out << line;
    }
    out << "\nestimate over time (after each pass):\n";
    std::snprintf(line, sizeof line, "%5s  %-24s %13s %12s  %-14s %9s\n", "seq", "t_estimate_utc",
                  "S_beta_arcsec", "sigma_arcsec", "status", "used/seen");
    out << line;
    for (const StoredSensorState& s : states) {
      const core::SensorEstimate& x = s.estimate;
      const std::string used_seen =
          std::to_string(x.passes_used) + "/" + std::to_string(x.passes_seen);
      std::snprintf(line, sizeof line, "%5llu  %-24s %13s %12s  %-14s %9s\n",
                    static_cast<unsigned long long>(s.estimate_seq), Utc(x.t_estimate_ns).c_str(),
                    Arcsec(x.s_beta_rad).c_str(), Arcsec(x.sigma_s_beta_rad).c_str(),
                    std::string(core::ToString(x.status)).c_str(), used_seen.c_str());
      out << line;
    }
  }
  if (!a.plot_png.empty()) {
    const int rc = Plot(PlotScript(a.sensor_id, a.plot_png, passes, used, states), a.plot_png, err);
    if (rc != 0) return rc;
    if (!a.json) out << "\nwrote " << a.plot_png << "\n";
  }
  return kExitOk;
}

void RegisterHistoryCommand(CLI::App& app, int* exit_code) {
  auto args = std::make_shared<HistoryArgs>();
  CLI::App* cmd = app.add_subcommand(
      "history",
      "One sensor's passes (channel, time span, S_beta +- sigma, status, used) and its estimate "
      "over time, from the sensor store that `serve` writes (store.dir)");
  cmd->add_option("--sensor", args->sensor_id, "sensor id (as in SensorBiasEstimates)")->required();
  auto* store =
      cmd->add_option("--store", args->store_dir, "the store directory (store.dir of the service)");
  auto* config = cmd->add_option("--config", args->config_file,
                                 "the service's JSON config file: its store.dir")
                     ->check(CLI::ExistingFile);
  store->excludes(config);
  cmd->add_flag("--json", args->json, "print one JSON object instead of text");
  cmd->add_option("--plot", args->plot_png,
                  "also draw FILE.png with gnuplot: S_beta +- sigma per pass and the sensor "
                  "estimate's band over time");
  cmd->callback([args, exit_code] { *exit_code = RunHistory(*args, std::cout, std::cerr); });
}

}  // namespace goniobias::cli
