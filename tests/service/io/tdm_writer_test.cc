// The TDM writer's contracts (`goniobias estimate --tdm-out`): epochs are the exact inverse of
// the reader's (leap second included); the written message reads back to the samples the
// estimate used, so re-estimating it gives the same S_beta (KVN, XML and CSV inputs); the
// correction the reader adds is -S_beta; --tdm-out-applied removes the bias; a channel without an
// estimate gets no correction; no NaN is ever written.
#include "io/tdm_writer.h"

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "cli/estimate_command.h"
#include "goniobias/core/synthetic.h"
#include "io/csv_reader.h"
#include "io/tdm_reader.h"
#include "service/cli/command_runner.h"
#include "service/io/tdm_writer.h"
#include "test_units.h"

namespace goniobias::io {
namespace {

using cli::EstimateChannels;
using cli::EstimatedChannel;
using nlohmann::json;
using testing::RunGoniobias;
using testing::TempPath;

using test_units::kSecondNs;

std::string ReadAll(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

std::string TdmDataPath(const std::string& name) {
  return std::string(GONIOBIAS_SOURCE_DIR) + "/tests/data/tdm/" + name;
}

// ---- epochs ----------------------------------------------------------------------------------

TEST(TdmEpochOut, IsTheInverseOfTheReaderInEveryTimeSystem) {
  std::string_view reason;
  const auto t = EpochToTaiNs("2024-03-01T06:00:00.123456789", "UTC", &reason);
  ASSERT_TRUE(t);
  for (const char* ts : {"UTC", "TAI", "GPS", "GST", "QZSST", "BDT", "TT", "TDB", "UT1"}) {
    const auto text = TaiNsToEpoch(*t, ts, &reason);
    ASSERT_TRUE(text) << ts;
    EXPECT_EQ(EpochToTaiNs(*text, ts, &reason), *t) << ts << " " << *text;
  }
  EXPECT_EQ(TaiNsToEpoch(*t, "UTC", &reason), "2024-03-01T06:00:00.123456789");
  EXPECT_EQ(TaiNsToEpoch(*t, "TAI", &reason), "2024-03-01T06:00:37.123456789");
  EXPECT_EQ(TaiNsToEpoch(*t, "GPS", &reason), "2024-03-01T06:00:18.123456789");
  EXPECT_EQ(TaiNsToEpoch(*t, "TT", &reason), "2024-03-01T06:01:09.307456789");
  // Before 1958 (negative TAI ns) and near the ends of the years the reader accepts.
  for (const char* epoch : {"1957-12-31T23:59:59.999999999", "1900-01-01T00:00:00.000000000",
                            "2199-12-31T23:59:59.999999999"}) {
    const auto ns = EpochToTaiNs(epoch, "TAI", &reason);
    ASSERT_TRUE(ns) << epoch;
    EXPECT_EQ(TaiNsToEpoch(*ns, "TAI", &reason), epoch);
  }
}

TEST(TdmEpochOut, RoundTripsAcrossALeapSecondShowingSecond60) {
  std::string_view reason;
  const auto before = EpochToTaiNs("2016-12-31T23:59:58", "UTC", &reason);
  ASSERT_TRUE(before);
  // Every quarter second over 4 SI seconds: 23:59:58, :59, :60, 00:00:00, :01.
  for (std::int64_t t = *before; t < *before + 4 * kSecondNs; t += kSecondNs / 4) {
    const auto text = TaiNsToEpoch(t, "UTC", &reason);
    ASSERT_TRUE(text) << t;
    EXPECT_EQ(EpochToTaiNs(*text, "UTC", &reason), t) << *text;
  }
  EXPECT_EQ(TaiNsToEpoch(*before + 2 * kSecondNs + kSecondNs / 2, "UTC", &reason),
            "2016-12-31T23:59:60.500000000");
  EXPECT_EQ(TaiNsToEpoch(*before + 3 * kSecondNs, "UTC", &reason), "2017-01-01T00:00:00.000000000");
  EXPECT_EQ(TaiNsToEpoch(*before + 2 * kSecondNs - 1, "UTC", &reason),
            "2016-12-31T23:59:59.999999999");
  // The first leap second of the table (1972-06-30) and the table's start.
  const auto leap72 = EpochToTaiNs("1972-06-30T23:59:60", "UTC", &reason);
  ASSERT_TRUE(leap72);
  EXPECT_EQ(TaiNsToEpoch(*leap72, "UTC", &reason), "1972-06-30T23:59:60.000000000");
  const auto start = EpochToTaiNs("1972-01-01T00:00:00", "UTC", &reason);
  ASSERT_TRUE(start);
  EXPECT_EQ(TaiNsToEpoch(*start, "UTC", &reason), "1972-01-01T00:00:00.000000000");
}

TEST(TdmEpochOut, RefusesWhatTheReaderCouldNotReadBack) {
  std::string_view reason;
  const auto start = EpochToTaiNs("1972-01-01T00:00:00", "UTC", &reason);
  ASSERT_TRUE(start);
  EXPECT_FALSE(TaiNsToEpoch(*start - 1, "UTC", &reason));
  EXPECT_EQ(reason, "utc_before_1972");
  EXPECT_FALSE(TaiNsToEpoch(0, "TCB", &reason));
  EXPECT_EQ(reason, "unsupported_time_system");
  EXPECT_FALSE(TaiNsToEpoch(0, "NOT-A-SCALE", &reason));
  EXPECT_EQ(reason, "unsupported_time_system");
  const auto end = EpochToTaiNs("2199-12-31T23:59:59.999999999", "TAI", &reason);
  EXPECT_FALSE(TaiNsToEpoch(*end + 1, "TAI", &reason));
  EXPECT_EQ(reason, "malformed");
}

// ---- in-process: the written file reads back to the samples estimated ------------------------

// Estimates `data` and writes it; returns the text.
std::string EstimateAndWrite(const RecordedData& data, const std::string& input_text,
                             std::vector<EstimatedChannel>* estimated, bool applied = false) {
  EstimateChannels(data, {}, estimated);
  std::vector<TdmOutChannel> channels;
  for (const EstimatedChannel& e : *estimated) {
    TdmOutChannel ch;
    ch.channel_id = e.channel_id;
    ch.samples = e.samples;
    ch.status = core::ToString(e.estimate.status);
    ch.method = core::ToString(e.estimate.method);
    ch.has_estimate = core::HasEstimate(e.estimate.status);
    ch.s_beta_rad = e.estimate.s_beta_rad;
    ch.sigma_s_beta_rad = e.estimate.sigma_s_beta_rad;
    ch.n_samples = e.estimate.n_samples;
    channels.push_back(std::move(ch));
  }
  TdmOutOptions options;
  options.apply_correction = applied;
  options.creation_date = "2026-01-01T00:00:00";
  std::string out;
  std::string error;
  EXPECT_TRUE(
      WriteTdmKvn(data, channels, TdmChannelTimeSystems(input_text, data), options, &out, &error))
      << error;
  return out;
}

TEST(TdmWriter, FixturesReadBackToTheSameSamplesInTheirOwnTimeSystems) {
  for (const char* name : {"azel_utc_v2.kvn", "radec_tai_v1.kvn", "xeyn_gps_v1.xml",
                           "xsye_tt_v2.xml", "refusals.kvn"}) {
    SCOPED_TRACE(name);
    const std::string input = ReadAll(TdmDataPath(name));
    RecordedData data;
    ReadError err;
    ASSERT_TRUE(ReadTdm(std::string_view(input), &data, &err)) << err.message;
    std::vector<EstimatedChannel> first;
    const std::string written = EstimateAndWrite(data, input, &first);
    RecordedData back;
    ASSERT_TRUE(ReadTdm(std::string_view(written), &back, &err))
        << err.line << ": " << err.message << "\n"
        << written;
    EXPECT_TRUE(back.refused.empty()) << back.refused.front().reason;
    std::size_t i = 0;
    for (const EstimatedChannel& ch : first) {
      for (const core::Sample& s : ch.samples) {
        ASSERT_LT(i, back.rows.size());
        const RecordedRow& row = back.rows[i++];
        EXPECT_EQ(row.channel_id, ch.channel_id);
        EXPECT_EQ(row.sample.t_ns, s.t_ns);  // nanosecond epochs in the input's time system
        // With an estimate the reader adds CORRECTION_ANGLE_2 = -S_beta; without, none.
        const double s_beta_rad =
            core::HasEstimate(ch.estimate.status) ? ch.estimate.s_beta_rad : 0.0;
        EXPECT_NEAR(row.sample.beta_rad, s.beta_rad - s_beta_rad, 1e-13);
        // ANGLE_1 = 360 deg (359.99 + a 0.01 input correction) is written as 0, in range.
        EXPECT_NEAR(std::remainder(row.sample.alpha_rad - s.alpha_rad, 2.0 * core::kPi), 0.0,
                    1e-13);
      }
      EXPECT_EQ(back.sources[ch.channel_id].angle_type, data.sources[ch.channel_id].angle_type);
      EXPECT_EQ(back.sources[ch.channel_id].reference_frame,
                data.sources[ch.channel_id].reference_frame);
    }
    EXPECT_EQ(i, back.rows.size());
  }
  RecordedData data;
  ReadError err;
  const std::string utc = ReadAll(TdmDataPath("azel_utc_v2.kvn"));
  ASSERT_TRUE(ReadTdm(std::string_view(utc), &data, &err));
  EXPECT_EQ(TdmChannelTimeSystems(utc, data),
            (std::map<std::string, std::string>{{"STATION-A/OBJECT-7", "UTC"}}));
  const std::string gps = ReadAll(TdmDataPath("xeyn_gps_v1.xml"));
  data = {};
  ASSERT_TRUE(ReadTdm(std::string_view(gps), &data, &err));
  EXPECT_EQ(TdmChannelTimeSystems(gps, data).begin()->second, "GPS");
}

TEST(TdmWriter, ChannelOverSeveralTimeSystemsIsWrittenInTai) {
  const std::string seg =
      "META_START\nTIME_SYSTEM = %s\nPARTICIPANT_1 = S\nPARTICIPANT_2 = T\n"
      "ANGLE_TYPE = AZEL\nMETA_STOP\nDATA_START\n"
      "ANGLE_1 = 2024-01-01T00:00:0%d 10\nANGLE_2 = 2024-01-01T00:00:0%d 20\n"
      "DATA_STOP\n";
  char utc[256], gps[256];
  std::snprintf(utc, sizeof utc, seg.c_str(), "UTC", 1, 1);
  std::snprintf(gps, sizeof gps, seg.c_str(), "GPS", 2, 2);
  const std::string input = std::string(
                                "CCSDS_TDM_VERS = 2.0\nCREATION_DATE = 2024-01-01T00:00:00\n"
                                "ORIGINATOR = T\n") +
                            utc + gps;
  RecordedData data;
  ReadError err;
  ASSERT_TRUE(ReadTdm(std::string_view(input), &data, &err)) << err.message;
  EXPECT_TRUE(TdmChannelTimeSystems(input, data).empty());
  std::vector<EstimatedChannel> first;
  const std::string written = EstimateAndWrite(data, input, &first);
  EXPECT_NE(written.find("TIME_SYSTEM = TAI\n"), std::string::npos) << written;
  RecordedData back;
  ASSERT_TRUE(ReadTdm(std::string_view(written), &back, &err)) << err.message;
  ASSERT_EQ(back.rows.size(), 2u);
  // Time order: 00:00:02 GPS (TAI + 19 s) comes before 00:00:01 UTC (TAI + 37 s).
  EXPECT_EQ(back.rows[0].sample.t_ns, data.rows[1].sample.t_ns);
  EXPECT_EQ(back.rows[1].sample.t_ns, data.rows[0].sample.t_ns);
  // One XML line holding both segments: which one a row belongs to cannot be told by line.
  const std::string one_line =
      "<tdm version=\"2.0\"><body><segment><metadata><TIME_SYSTEM>UTC</TIME_SYSTEM>"
      "<PARTICIPANT_1>S</PARTICIPANT_1><PARTICIPANT_2>T</PARTICIPANT_2><ANGLE_TYPE>AZEL"
      "</ANGLE_TYPE></metadata><data><observation><EPOCH>2024-01-01T00:00:01</EPOCH><ANGLE_1>10"
      "</ANGLE_1></observation><observation><EPOCH>2024-01-01T00:00:01</EPOCH><ANGLE_2>20"
      "</ANGLE_2></observation></data></segment><segment><metadata>"
      "<TIME_SYSTEM>GPS</TIME_SYSTEM><PARTICIPANT_1>S</PARTICIPANT_1></metadata><data>"
      "</data></segment></body></tdm>";
  data = {};
  ASSERT_TRUE(ReadTdm(std::string_view(one_line), &data, &err)) << err.message;
  ASSERT_EQ(data.rows.size(), 1u);
  EXPECT_TRUE(TdmChannelTimeSystems(one_line, data).empty());
}

TEST(TdmWriter, InputCorrectionsStayInTheAnglesAndAreNotRepeated) {
  const std::string input = ReadAll(TdmDataPath("radec_tai_v1.kvn"));
  ASSERT_NE(input.find("CORRECTIONS_APPLIED = NO"), std::string::npos);
  RecordedData data;
  ReadError err;
  ASSERT_TRUE(ReadTdm(std::string_view(input), &data, &err));
  std::vector<EstimatedChannel> first;
  const std::string written = EstimateAndWrite(data, input, &first);
  EXPECT_EQ(written.find("\nCORRECTION_ANGLE_1"), std::string::npos) << written;
  EXPECT_EQ(written.find("\nCORRECTION_ANGLE_2"), std::string::npos) << written;  // no estimate
  EXPECT_NE(written.find("added by goniobias"), std::string::npos) << written;
  RecordedData back;
  ASSERT_TRUE(ReadTdm(std::string_view(written), &back, &err));
  for (const auto& [id, src] : back.sources) {
    for (const CorrectionSet& c : src.corrections) EXPECT_FALSE(c.added_by_reader) << id;
  }
}

// ---- the process: TDM/CSV -> estimate -> TDM -> estimate --------------------------------------

core::TrackSpec BiasedTrack() {
  core::TrackSpec spec;
  spec.inclination_rad = 40.0 * core::kDegToRad;
  spec.node_rad = 25.0 * core::kDegToRad;
  spec.arc_rad = 90.0 * core::kDegToRad;
  spec.n_samples = 240;
  spec.s_beta_rad = 0.05 * core::kDegToRad;  // 180 arcsec
  spec.s_alpha_rad = 0.2 * core::kDegToRad;
  return spec;
}

json Estimate(const std::string& args) {
  const testing::CommandResult run = RunGoniobias("estimate " + args);
  EXPECT_EQ(run.exit_code, 0) << run.err;
  return run.exit_code == 0 ? json::parse(run.out) : json{{"channels", json::array()}};
}

struct RoundTrip {
  json first, second, applied;
  std::string written;  // the --tdm-out file (CORRECTIONS_APPLIED = NO)
};

RoundTrip RunRoundTrip(const std::string& input, const std::string& extra = "") {
  RoundTrip r;
  const std::string out = input + ".out.tdm";
  const std::string out_applied = input + ".applied.tdm";
  r.first = Estimate("--input " + input + " --tdm-out " + out + " " + extra);
  Estimate("--input " + input + " --tdm-out " + out_applied + " --tdm-out-applied " + extra);
  r.second = Estimate("--input " + out);
  r.applied = Estimate("--input " + out_applied);
  r.written = ReadAll(out);
  std::filesystem::remove(out);
  std::filesystem::remove(out_applied);
  return r;
}

// The second estimate is of the written angles with -S_beta added by the reader; the angles as
// written give S_beta(second) - correction = S_beta(first).
void ExpectSameEstimate(const RoundTrip& r) {
  ASSERT_EQ(r.first["channels"].size(), r.second["channels"].size());
  for (std::size_t c = 0; c < r.first["channels"].size(); ++c) {
    const json& a = r.first["channels"][c];
    const json& b = r.second["channels"][c];
    SCOPED_TRACE(a["channel_id"].get<std::string>());
    ASSERT_EQ(a["status"], "ok") << a.dump();
    ASSERT_EQ(b["status"], "ok") << b.dump();
    EXPECT_EQ(a["n_samples"], b["n_samples"]);
    ASSERT_EQ(b["corrections_applied"]["added_by_reader"], true);
    const double s1 = a["s_beta_rad"].get<double>();
    const double corr_rad = b["corrections_applied"]["angle_2_deg"].get<double>() * core::kDegToRad;
    const double s2_of_written = b["s_beta_rad"].get<double>() - corr_rad;
    EXPECT_NEAR(corr_rad, -s1, 1e-10 * std::abs(s1));  // CORRECTION_ANGLE_2 = -S_beta
    EXPECT_NEAR(s2_of_written, s1, 1e-9 * std::abs(s1)) << a.dump() << "\n" << b.dump();
    const double sig1 = a["sigma_s_beta_rad"].get<double>();
    EXPECT_NEAR(b["sigma_s_beta_rad"].get<double>(), sig1, 1e-9 * sig1);
    std::printf(
        "round trip %s: S1 = %.12e rad, S2 - corr = %.12e rad (rel %.2e), sigma rel %.2e,"
        " S2 = %.3e rad\n",
        a["channel_id"].get<std::string>().c_str(), s1, s2_of_written,
        std::abs(s2_of_written - s1) / std::abs(s1),
        std::abs(b["sigma_s_beta_rad"].get<double>() - sig1) / sig1, b["s_beta_rad"].get<double>());
    // --tdm-out-applied: the bias is removed from the angles.
    const json& z = r.applied["channels"][c];
    ASSERT_TRUE(z["s_beta_rad"].is_number()) << z.dump();
    EXPECT_LT(std::abs(z["s_beta_rad"].get<double>()), 4.0 * z["sigma_s_beta_rad"].get<double>());
    EXPECT_EQ(z["n_samples"], a["n_samples"]);
  }
}

void TdmRoundTrip(bool xml) {
  std::mt19937_64 rng(20240601);
  const core::TrackSpec spec = BiasedTrack();
  testing::TdmTrack track{"OPT-STATION", "TARGET-1", core::MakeTrack(spec, rng), 0.004};
  testing::TdmTrack other{"OPT-STATION", "TARGET-2", core::MakeTrack(spec, rng), 0.0};
  const std::string path = TempPath(xml ? "rt.xml" : "rt.tdm");
  std::string_view reason;
  const std::int64_t t0 = *EpochToTaiNs("2025-03-01T12:00:00", "TAI", &reason);
  ASSERT_TRUE(testing::WriteTdm(path, {track, other}, xml, t0));
  const RoundTrip r = RunRoundTrip(path);
  ExpectSameEstimate(r);
  EXPECT_NE(r.written.find("TIME_SYSTEM = TAI"), std::string::npos);
  EXPECT_NE(r.written.find("PARTICIPANT_1 = OPT-STATION\nPARTICIPANT_2 = TARGET-1"),
            std::string::npos);
  std::filesystem::remove(path);
}

TEST(GoniobiasTdmOut, KvnRoundTripGivesTheSameEstimate) { TdmRoundTrip(false); }
TEST(GoniobiasTdmOut, XmlRoundTripGivesTheSameEstimate) { TdmRoundTrip(true); }

// A CSV with Unix times (t_s = POSIX seconds), one channel named as a pair, one not.
std::string WriteCsv(const std::string& name, double t0_s, bool extra_channels) {
  std::mt19937_64 rng(7);
  const core::TrackSpec spec = BiasedTrack();
  const std::string path = TempPath(name);
  std::ofstream out(path);
  out << "channel_id,t_s,beta_deg,alpha_deg\n";
  char buf[160];
  for (const char* id : {"ST-1/SAT-9", "sensor01"}) {
    for (const core::Sample& s : core::MakeTrack(spec, rng)) {
      std::snprintf(buf, sizeof buf, "%s,%.3f,%.15g,%.15g\n", id,
                    t0_s + static_cast<double>(s.t_ns) * 1e-9, s.beta_rad * core::kRadToDeg,
                    s.alpha_rad * core::kRadToDeg);
      out << buf;
    }
  }
  if (extra_channels) {
    out << "two-rows,1750000001,10,20\ntwo-rows,1750000002,11,21\nall-nan,1750000001,nan,20\n";
  }
  return path;
}

TEST(GoniobiasTdmOut, CsvRoundTripGivesTheSameEstimate) {
  const std::string csv = WriteCsv("rt.csv", 1.75e9, false);
  const RoundTrip r = RunRoundTrip(csv, "--tdm-angle-type RADEC");
  ExpectSameEstimate(r);
  EXPECT_NE(r.written.find("TIME_SYSTEM = UTC"), std::string::npos);
  EXPECT_NE(r.written.find("ANGLE_TYPE = RADEC"), std::string::npos);
  EXPECT_NE(r.written.find("PARTICIPANT_1 = ST-1\nPARTICIPANT_2 = SAT-9"), std::string::npos);
  EXPECT_NE(r.written.find("PARTICIPANT_1 = sensor01\nPARTICIPANT_2 = UNKNOWN"), std::string::npos);
  // t_s = 1.75e9 is 2025-06-15T15:06:40 UTC (`date -u -d @1750000000`).
  EXPECT_NE(r.written.find("START_TIME = 2025-06-15T15:06:40.000000000"), std::string::npos);
  EXPECT_EQ(r.second["channels"][1]["channel_id"], "sensor01/UNKNOWN");
  std::filesystem::remove(csv);
}

TEST(GoniobiasTdmOut, ReaderAppliesMinusSBetaToTheWrittenAngles) {
  const std::string csv = WriteCsv("corr.csv", 1.75e9, false);
  const std::string out = csv + ".tdm";
  const json est = Estimate("--input " + csv + " --tdm-out " + out);
  RecordedData original;
  RecordedData back;
  ReadError err;
  std::ifstream in(csv);
  ASSERT_TRUE(ReadCsv(in, &original, &err));
  std::ifstream tdm(out);
  ASSERT_TRUE(ReadTdm(tdm, &back, &err)) << err.message;
  ASSERT_EQ(back.rows.size(), original.rows.size());
  const double s_rad = est["channels"][0]["s_beta_rad"].get<double>();
  ASSERT_GT(std::abs(s_rad), 1e-4);
  for (std::size_t i : {std::size_t{0}, std::size_t{17}, std::size_t{239}}) {
    const core::Sample& a = original.rows[i].sample;
    const core::Sample& b = back.rows[i].sample;
    EXPECT_NEAR(b.beta_rad, a.beta_rad - s_rad, 1e-13) << i;  // beta - S_beta
    EXPECT_NEAR(b.alpha_rad, a.alpha_rad, 1e-13) << i;
    EXPECT_EQ(b.t_ns - back.rows[0].sample.t_ns, a.t_ns - original.rows[0].sample.t_ns);
  }
  EXPECT_EQ(back.sources["ST-1/SAT-9"].corrections.at(0).added_by_reader, true);
  std::filesystem::remove(csv);
  std::filesystem::remove(out);
}

TEST(GoniobiasTdmOut, ChannelWithoutEstimateGetsNoCorrectionAndNoNanIsWritten) {
  const std::string csv = WriteCsv("err.csv", 1.75e9, true);
  const std::string out = csv + ".tdm";
  for (const char* mode : {"", " --tdm-out-applied"}) {
    SCOPED_TRACE(mode);
    const json est = Estimate("--input " + csv + " --tdm-out " + out + mode);
    ASSERT_EQ(est["channels"].size(), 4u);
    EXPECT_EQ(est["channels"][2]["status"], "too_few_samples");
    const std::string text = ReadAll(out);
    const std::size_t seg = text.find("PARTICIPANT_1 = two-rows");
    ASSERT_NE(seg, std::string::npos) << text;
    const std::size_t meta_start = text.rfind("META_START", seg);
    const std::string meta = text.substr(meta_start, text.find("META_STOP", seg) - meta_start);
    EXPECT_EQ(meta.find("\nCORRECTION_ANGLE_2"), std::string::npos) << meta;
    EXPECT_EQ(meta.find("\nCORRECTIONS_APPLIED"), std::string::npos) << meta;
    EXPECT_NE(meta.find("COMMENT no estimate (too_few_samples"), std::string::npos) << meta;
    // The all-NaN channel has nothing to write: a header COMMENT only.
    EXPECT_NE(text.find("COMMENT channel all-nan: no usable sample, not written"),
              std::string::npos);
    EXPECT_EQ(text.find("PARTICIPANT_1 = all-nan"), std::string::npos);
    std::string lower = text;
    for (char& c : lower) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    EXPECT_EQ(lower.find("nan "), std::string::npos);
    EXPECT_EQ(lower.find(" nan"), std::string::npos);
    EXPECT_EQ(lower.find("inf"), std::string::npos);
    // The estimated channels do carry the correction, and the file reads back whole.
    EXPECT_NE(text.find("\nCORRECTION_ANGLE_2 = -0.0"), std::string::npos);
    RecordedData back;
    ReadError err;
    ASSERT_TRUE(ReadTdm(std::string_view(text), &back, &err)) << err.message;
    EXPECT_TRUE(back.refused.empty());
    EXPECT_EQ(back.rows.size(), 2u * 240u + 2u);
  }
  std::filesystem::remove(csv);
  std::filesystem::remove(out);
}

TEST(GoniobiasTdmOut, CsvTimesBefore1972NeedTheT0Flag) {
  const std::string csv = WriteCsv("t0.csv", 0.0, false);
  const std::string out = csv + ".tdm";
  const testing::CommandResult refused =
      RunGoniobias("estimate --input " + csv + " --tdm-out " + out);
  EXPECT_EQ(refused.exit_code, 2);
  EXPECT_TRUE(refused.out.empty());
  EXPECT_NE(refused.err.find("before 1972"), std::string::npos) << refused.err;
  const json est =
      Estimate("--input " + csv + " --tdm-out " + out + " --tdm-t0 2025-03-01T12:00:00");
  EXPECT_NE(ReadAll(out).find("START_TIME = 2025-03-01T12:00:00.000000000"), std::string::npos);
  const testing::CommandResult applied_alone =
      RunGoniobias("estimate --input " + csv + " --tdm-out-applied");
  EXPECT_NE(applied_alone.exit_code, 0);
  std::filesystem::remove(csv);
  std::filesystem::remove(out);
}

// A t_s of 4.5e9 s (accepted: below 2^62 ns) after a --tdm-t0 in 2199 is past int64 nanoseconds:
// refused with the channel named (before, the sum overflowed, undefined behaviour).
TEST(GoniobiasTdmOut, ACsvTimeBeyondAnyEpochAfterTheT0IsRefused) {
  const std::string csv = WriteCsv("late.csv", 4.5e9, false);
  const std::string out = csv + ".tdm";
  const testing::CommandResult r = RunGoniobias("estimate --input " + csv + " --tdm-out " + out +
                                                " --tdm-t0 2199-01-01T00:00:00");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("beyond any epoch"), std::string::npos) << r.err;
  std::filesystem::remove(csv);
  std::filesystem::remove(out);
}

}  // namespace
}  // namespace goniobias::io
