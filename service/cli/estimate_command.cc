// `goniobias estimate`: its flags, the choice between streaming a CSV file (estimate_stream.h)
// and reading the file whole (estimate_run.h), and writing the report. The estimation of a
// channel is ChannelStream (channel_stream.h), the JSON and the table estimate_report.h.
#include "cli/estimate_command.h"

#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <map>
#include <sstream>

#include "cli/corrected_writer.h"
#include "cli/estimate_run.h"
#include "cli/estimate_stream.h"
#include "cli/joint_tracks.h"
#include "common/exit_code.h"
#include "config/service_config.h"
#include "io/tdm_reader.h"
#include "io/tdm_writer.h"

namespace goniobias::cli {

using core::kRadToArcsec;
using nlohmann::json;

void RegisterEstimateCommand(CLI::App& app, int* exit_code) {
  auto args = std::make_shared<EstimateArgs>();
  CLI::App* cmd = app.add_subcommand(
      "estimate",
      "Estimate S_beta (measured - true elevation bias) per channel from a recorded CSV file or\n"
      "CCSDS TDM (KVN or XML, 1.0/2.0; told apart by content, or --format).\n"
      "CSV columns (header row, any order): channel_id,t_s,beta_deg,alpha_deg (or beta_rad,\n"
      "alpha_rad), optional sigma_beta_deg|_rad|_arcsec, sigma_alpha_deg|_rad|_arcsec per row.\n"
      "TDM: a channel per PARTICIPANT_1/PARTICIPANT_2, beta = ANGLE_2, alpha = ANGLE_1 (AZEL,\n"
      "RADEC, XEYN, XSYE); CORRECTION_ANGLE_n added when CORRECTIONS_APPLIED = NO; times as TAI\n"
      "seconds since 1958; other observables counted under \"skipped_observables\".\n"
      "Prints JSON: "
      "{\"channels\":[{\"channel_id\",\"status\",\"s_beta_rad\",\"sigma_s_beta_rad\",\n"
      "\"s_beta_arcsec\",\"sigma_s_beta_arcsec\",\"n_samples\",\"method\",\"passes\",...}],\n"
      "\"sensors\":[{\"sensor_id\",\"status\",\"s_beta_arcsec\",...}]}: per channel its passes\n"
      "(split at --pass-gap-s and at manoeuvres), per sensor their combination. A channel of\n"
      "several passes is their combination too (\"summary\": \"pass_combination\"; status\n"
      "multi_pass, no number, when they disagree), never one fit across them. A channel that\n"
      "cannot be estimated gets a non-ok status and a reason; rows with unusable values are\n"
      "counted under \"rejected\" with their line numbers. A malformed file exits 2 with\n"
      "FILE:LINE:COL: message and prints no JSON.\n"
      "A CSV file whose rows are in time order per channel (channels may interleave) is\n"
      "streamed: memory grows with the channels, not the rows. Otherwise, and for a TDM, standard\n"
      "input, --tdm-out and --station, the file is read into memory (disorder: with a note).\n"
      "With --station: channels of two sensors of the file that name the same target\n"
      "(A/TGT-1, B/TGT-1) and overlap in time are fitted jointly: \"joint_tracks\" lists each\n"
      "fit (four biases, chi2, geometry), \"not_joint_tracked\" the other channels and why, and\n"
      "each sensor gains s_alpha_rad (and S_beta from the joint fit when it is better,\n"
      "\"method\": \"two_sensor\"); docs/two_sensor.md.");
  cmd->add_option("--input,-i", args->input, "CSV or TDM file to read ('-' for standard input)")
      ->required();
  cmd->add_option("--format", args->format,
                  "input format: auto (TDM when the file starts with CCSDS_TDM_VERS or '<'), "
                  "csv or tdm")
      ->capture_default_str()
      ->check(CLI::IsMember({"auto", "csv", "tdm"}));
  cmd->add_option(
         "--sigma-beta-arcsec", args->sigma_beta_arcsec,
         "1-sigma noise of beta where the file gives none (given: declared, see --sigma-source)")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  cmd->add_option("--sigma-source", args->sigma_source,
                  "noise level of the reported sigma: declared (the sigmas are the noise), "
                  "residuals (they are weights; the noise per axis is estimated from the fit's "
                  "residuals, the chi-square test is not applied) or auto (residuals for a channel "
                  "with samples that have no sigma from the file nor from --sigma-*-arcsec)")
      ->capture_default_str()
      ->check(CLI::IsMember({"auto", "declared", "residuals"}));
  cmd->add_option(
         "--sigma-alpha-arcsec", args->sigma_alpha_arcsec,
         "1-sigma noise of alpha where the file gives none (given: declared, see --sigma-source)")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  cmd->add_option("--max-bias-deg", args->max_bias_deg, "prior bound on |S_beta|")
      ->capture_default_str()
      ->check(CLI::Range(1e-6, 44.0));
  cmd->add_option("--max-sigma-arcsec", args->max_sigma_arcsec,
                  "predicted sigma above this gives status weak_geometry")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  cmd->add_option("--method", args->method,
                  "fit: likelihood fit started from the triples; triples: the paper's method only")
      ->capture_default_str()
      ->check(CLI::IsMember({"fit", "triples"}));
  cmd->add_option(
      "--truth", args->truth,
      "truth JSON {\"channels\":{ID:{\"s_beta_rad\":...}}} (from `goniobias example` or "
      "`simulate --truth-out`): adds the error and error/sigma per channel");
  cmd->add_flag("--table", args->table, "print a table for people instead of JSON");
  CLI::Option* tdm_out =
      cmd->add_option("--tdm-out", args->tdm_out,
                      "also write a CCSDS TDM 2.0 (KVN): per channel the angles estimated from, "
                      "CORRECTION_ANGLE_2 = -S_beta (CORRECTIONS_APPLIED = NO), status and sigma "
                      "in COMMENTs (docs/design.md); if it cannot be written: exit 2, no JSON");
  cmd->add_flag("--tdm-out-applied", args->tdm_out_applied,
                "with --tdm-out: write ANGLE_2 = beta - S_beta and CORRECTIONS_APPLIED = YES")
      ->needs(tdm_out);
  cmd->add_option("--tdm-angle-type", args->tdm_angle_type,
                  "ANGLE_TYPE written for a CSV input (a TDM input keeps its own)")
      ->capture_default_str()
      ->check(CLI::IsMember({"AZEL", "RADEC", "XEYN", "XSYE"}));
  cmd->add_option("--tdm-t0", args->tdm_t0,
                  "CSV input: the UTC instant of t_s = 0 (t_s counted as POSIX seconds); the "
                  "default makes t_s Unix time")
      ->capture_default_str();
  cmd->add_option("--pass-gap-s", args->pass_gap_s,
                  "a step in sample time above this starts a new pass of the channel "
                  "(docs/sensors.md)")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  cmd->add_option("--max-pass-bins", args->max_pass_bins,
                  "memory bound of one pass: at most this many bins of merged samples (even, >= "
                  "64; the service's passes.max_pass_bins is 512 by default: give 512 for its "
                  "numbers)")
      ->capture_default_str()
      ->check([](const std::string& v) -> std::string {
        const long n = std::strtol(v.c_str(), nullptr, 10);
        return n >= 64 && n % 2 == 0 ? "" : "must be even and >= 64";
      });
  cmd->add_option("--sensor-process-noise-rad2-per-s", args->sensor_process_noise_rad2_per_s,
                  "random-walk variance rate of a sensor's S_beta across passes; 0 = constant "
                  "bias (inverse-variance mean). (10 arcsec)^2 per day = 2.7e-14")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  cmd->add_option("--pointing-terms", args->pointing_terms,
                  "each sensor's pointing model (docs/method.md §10): comma-separated terms of "
                  "s_beta, refraction, flexure, collimation, axis_skew (alt-az sensors), fitted "
                  "over the bins of its ok passes; beyond s_beta each sensor gains "
                  "\"pointing_model\"")
      ->capture_default_str();
  cmd->add_option("--pointing-candidates", args->pointing_candidates,
                  "terms added to --pointing-terms only when a likelihood-ratio test at 1e-3 asks "
                  "for them (same names); \"\" = none")
      ->capture_default_str();
  cmd->add_option("--sensor-map", args->sensor_map,
                  "JSON file {\"CHANNEL_ID\": \"SENSOR_ID\", ...}: channels assigned to sensors "
                  "explicitly; others belong to the part of their id before the first '/'");
  cmd->add_option("--corrected-out", args->corrected_out,
                  "also write a CSV of every accepted sample with beta_corrected_rad = beta - "
                  "S_beta of its sensor (else of its channel when ok; else uncorrected, "
                  "correction_source none), the sigma widened by the estimate's (root-sum-square) "
                  "and the estimate applied (docs/service.md, \"Compensated angles\"); if it "
                  "cannot be written: exit 2, no JSON");
  CLI::Option* station = cmd->add_option(
      "--station", args->station,
      "station JSON {\"sensors\": {ID: {\"lat_deg\", \"lon_deg\", \"height_m\"}}} (WGS-84): "
      "joint two-sensor fits of the channels that share a target (docs/two_sensor.md); a "
      "malformed file: exit 2, no JSON");
  cmd->add_option("--joint-model", args->joint_model,
                  "with --station: trajectory of a joint track, constant_velocity (a straight "
                  "leg) or quadratic (constant acceleration: a short curved span)")
      ->capture_default_str()
      ->check(CLI::IsMember({"constant_velocity", "quadratic"}))
      ->needs(station);
  cmd->add_flag("--estimate-clock-offset", args->estimate_clock_offset,
                "with --station: also estimate the clock offset of the second sensor of each "
                "joint track (else it is 0 and a score test checks it)")
      ->needs(station);
  cmd->add_option("--threads", args->threads,
                  "estimating threads of a streamed CSV input (default: the cores): 1 reads and "
                  "estimates on one thread, n >= 2 reads on one and estimates on n (channels "
                  "shared out); the report is the same bytes for any n")
      ->capture_default_str()
      ->check(CLI::Range(1, 64));
  cmd->callback([args, exit_code, cmd]() {
    json truth;
    if (!args->truth.empty()) {
      std::ifstream tf(args->truth);
      truth = json::parse(tf, nullptr, /*allow_exceptions=*/false);
      if (!tf || truth.is_discarded() || !truth.contains("channels")) {
        std::fprintf(stderr, "%s: not a truth JSON file with a \"channels\" object\n",
                     args->truth.c_str());
        *exit_code = kExitUsage;
        return;
      }
    }
    EstimateSettings settings;
    if (!MakeEstimateSettings(*args, cmd->count("--sigma-beta-arcsec") > 0,
                              cmd->count("--sigma-alpha-arcsec") > 0, &settings)) {
      *exit_code = kExitUsage;
      return;
    }
    std::ifstream file;
    std::istream* in = &std::cin;
    if (args->input != "-") {
      file.open(args->input, std::ios::binary);
      if (!file) {
        std::fprintf(stderr, "%s: cannot open file\n", args->input.c_str());
        *exit_code = kExitUsage;
        return;
      }
      in = &file;
    }
    json out;
    bool done = false;
    // A CSV file streams (estimate_stream.h): memory grows with the channels, not the rows. A
    // TDM, standard input, --tdm-out and --station (they need every sample) are read whole.
    const bool known_csv =
        args->input != "-" &&
        (args->format == "csv" || (args->format == "auto" && IsCsvByItsStart(file)));
    if (known_csv && args->tdm_out.empty() && args->station.empty()) {
      StreamedEstimate streamed;
      io::ReadError err;
      std::string note;
      switch (StreamEstimateCsv(file, settings, args->threads, &streamed, &err, &note)) {
        case StreamOutcome::kMalformed:
          std::fprintf(stderr, "%s:%zu:%zu: %s\n", args->input.c_str(), err.line, err.column,
                       err.message.c_str());
          *exit_code = kExitUsage;
          return;
        case StreamOutcome::kOutOfOrder:
          std::fprintf(stderr,
                       "%s: note: %s: the rows are not in time order per channel, so the file "
                       "is read into memory and sorted (memory grows with the rows; a file "
                       "sorted by time, or by channel and then time, streams)\n",
                       args->input.c_str(), note.c_str());
          break;
        case StreamOutcome::kDone:
          done = true;
          for (const std::string& c : streamed.ignored_columns) {
            std::fprintf(stderr, "%s: note: column '%s' is not used\n", args->input.c_str(),
                         c.c_str());
          }
          out = std::move(streamed.report);
          if (!args->corrected_out.empty()) {
            // The samples again, from a second read of the file, in its row order.
            std::ofstream corrected(args->corrected_out);
            file.clear();
            file.seekg(0);
            if (corrected) {
              WriteCorrectedFromCsv(file, out, streamed.channel_estimates, settings, corrected);
            }
            corrected.close();
            if (!corrected) {
              std::fprintf(stderr, "%s: cannot write file\n", args->corrected_out.c_str());
              *exit_code = kExitUsage;
              return;
            }
          }
          break;
      }
      if (!done) {
        file.clear();
        file.seekg(0);
      }
    }
    if (!done && !EstimateInMemory(*args, *in, known_csv, settings, &out)) {
      *exit_code = kExitUsage;
      return;
    }
    if (!truth.is_null()) {
      for (json& ch : out["channels"]) {
        const json* t = nullptr;
        const std::string id = ch["channel_id"];
        if (truth["channels"].contains(id)) t = &truth["channels"][id];
        if (t == nullptr || !t->contains("s_beta_rad") || !(*t)["s_beta_rad"].is_number()) continue;
        const double truth_rad = (*t)["s_beta_rad"];
        ch["truth_s_beta_rad"] = truth_rad;
        if (ch["s_beta_rad"].is_number() && ch["sigma_s_beta_rad"].is_number()) {
          const double err_rad = ch["s_beta_rad"].get<double>() - truth_rad;
          ch["error_arcsec"] = err_rad * kRadToArcsec;
          ch["error_over_sigma"] = NumberOrNull(err_rad / ch["sigma_s_beta_rad"].get<double>());
        }
      }
    }
    if (!args->table) {
      std::cout << out.dump(2) << "\n";
      return;
    }
    std::fputs(EstimateTable(out).c_str(), stdout);
    std::fputs(JointTracksTable(out).c_str(), stdout);
  });
}

}  // namespace goniobias::cli
