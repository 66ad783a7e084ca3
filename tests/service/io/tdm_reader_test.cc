// The TDM reader's contracts: KVN and XML, versions 1.0 and 2.0, every ANGLE_TYPE, segments of
// one pair merged, other observables counted, corrections, time systems, and every fault either
// refused with its line or reported as FILE:LINE:COL; and the `goniobias estimate` process on a
// TDM (format detection, output fields, a synthetic message with known S_beta).
#include "io/tdm_reader.h"

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "cli/estimate_command.h"
#include "goniobias/core/synthetic.h"
#include "service/cli/command_runner.h"
#include "service/io/tdm_writer.h"

namespace goniobias::io {
namespace {

using cli::EstimateChannels;
using nlohmann::json;
using testing::RunGoniobias;
using testing::TempPath;

constexpr std::int64_t kNs = 1'000'000'000;

// Seconds since 1958-01-01 of a calendar date and time, counted without leap seconds
// (std::chrono's civil calendar: an independent check of the reader's date arithmetic).
std::int64_t CivilNs(int y, unsigned m, unsigned d, int hh = 0, int mm = 0, int ss = 0) {
  using namespace std::chrono;
  const sys_days day{year{y} / month{m} / d};
  const sys_days epoch{year{1958} / January / 1};
  return ((day - epoch).count() * 86'400LL + hh * 3600 + mm * 60 + ss) * kNs;
}

std::string DataPath(const std::string& name) {
  return std::string(GONIOBIAS_SOURCE_DIR) + "/tests/data/tdm/" + name;
}

bool ReadFile(const std::string& name, RecordedData* data, ReadError* err) {
  std::ifstream in(DataPath(name));
  EXPECT_TRUE(in) << name;
  return ReadTdm(in, data, err);
}

bool ReadText(const std::string& text, RecordedData* data, ReadError* err) {
  return ReadTdm(std::string_view(text), data, err);
}

std::string Where(const ReadError& e) {
  return std::to_string(e.line) + ":" + std::to_string(e.column) + ": " + e.message;
}

// Line numbers of the reader's refusals under `reason`.
std::vector<std::size_t> RefusedLines(const RecordedData& data, const std::string& reason) {
  std::vector<std::size_t> lines;
  for (const RefusedRow& r : data.refused) {
    if (r.reason == reason) lines.push_back(r.line);
  }
  return lines;
}

// A one-segment KVN message with the given metadata lines and data lines (metadata starts on
// line 5, data right after DATA_START).
std::string Kvn(const std::string& meta, const std::string& data_lines) {
  return "CCSDS_TDM_VERS = 2.0\nCREATION_DATE = 2024-01-01T00:00:00\nORIGINATOR = T\nMETA_START\n" +
         meta + "META_STOP\nDATA_START\n" + data_lines + "DATA_STOP\n";
}

const std::string kMeta =
    "TIME_SYSTEM = UTC\nPARTICIPANT_1 = S\nPARTICIPANT_2 = T\nANGLE_TYPE = AZEL\n";

// ---- time ------------------------------------------------------------------------------------

TEST(TdmEpoch, ConvertsEachTimeSystemToTaiSince1958) {
  std::string_view reason;
  const std::int64_t civil = CivilNs(2024, 3, 1, 6, 0, 0);
  EXPECT_EQ(EpochToTaiNs("2024-03-01T06:00:00", "TAI", &reason), civil);
  EXPECT_EQ(EpochToTaiNs("2024-03-01T06:00:00", "UTC", &reason), civil + 37 * kNs);
  EXPECT_EQ(EpochToTaiNs("2024-03-01T06:00:00", "UT1", &reason), civil + 37 * kNs);  // as UTC
  EXPECT_EQ(EpochToTaiNs("2024-03-01T06:00:00", "GPS", &reason), civil + 19 * kNs);
  EXPECT_EQ(EpochToTaiNs("2024-03-01T06:00:00", "GST", &reason), civil + 19 * kNs);
  EXPECT_EQ(EpochToTaiNs("2024-03-01T06:00:00", "BDT", &reason), civil + 33 * kNs);
  EXPECT_EQ(EpochToTaiNs("2024-03-01T06:00:00", "TT", &reason), civil - 32'184'000'000);
  EXPECT_EQ(EpochToTaiNs("2024-03-01T06:00:00", "TDB", &reason), civil - 32'184'000'000);
  EXPECT_EQ(EpochToTaiNs("1972-01-01T00:00:00", "UTC", &reason), CivilNs(1972, 1, 1) + 10 * kNs);
  EXPECT_EQ(EpochToTaiNs("1999-01-01T00:00:00", "UTC", &reason), CivilNs(1999, 1, 1) + 32 * kNs);
  EXPECT_EQ(EpochToTaiNs("1998-12-31T23:59:59", "UTC", &reason),
            CivilNs(1998, 12, 31, 23, 59, 59) + 31 * kNs);
}

TEST(TdmEpoch, DayOfYearFractionsAndZuluMatchTheCalendarForm) {
  std::string_view reason;
  EXPECT_EQ(EpochToTaiNs("2024-061T06:00:00", "TAI", &reason), CivilNs(2024, 3, 1, 6));
  EXPECT_EQ(EpochToTaiNs("2023-365T23:59:59Z", "TAI", &reason), CivilNs(2023, 12, 31, 23, 59, 59));
  EXPECT_EQ(EpochToTaiNs("2024-366T00:00:00", "TAI", &reason), CivilNs(2024, 12, 31));
  EXPECT_EQ(EpochToTaiNs("2024-01-01T00:00:00.5", "TAI", &reason), CivilNs(2024, 1, 1) + kNs / 2);
  EXPECT_EQ(EpochToTaiNs("2024-01-01T00:00:00.1234567894", "TAI", &reason),
            CivilNs(2024, 1, 1) + 123'456'789);
  EXPECT_EQ(EpochToTaiNs("2024-01-01T00:00:00.1234567895", "TAI", &reason),
            CivilNs(2024, 1, 1) + 123'456'790);
}

TEST(TdmEpoch, LeapSecondIsCountedAndOnlyAllowedOnItsDay) {
  std::string_view reason;
  const auto before = EpochToTaiNs("2016-12-31T23:59:59", "UTC", &reason);
  const auto leap = EpochToTaiNs("2016-12-31T23:59:60.5", "UTC", &reason);
  const auto after = EpochToTaiNs("2017-01-01T00:00:00", "UTC", &reason);
  ASSERT_TRUE(before && leap && after);
  EXPECT_EQ(*leap - *before, kNs + kNs / 2);
  EXPECT_EQ(*after - *before, 2 * kNs);  // two SI seconds across the leap second
  EXPECT_FALSE(EpochToTaiNs("2016-12-30T23:59:60", "UTC", &reason));
  EXPECT_EQ(reason, "malformed");
  EXPECT_FALSE(EpochToTaiNs("2016-12-31T23:59:60", "TAI", &reason));
  EXPECT_EQ(reason, "malformed");
}

TEST(TdmEpoch, RefusesWhatItCannotConvertAndFlagsMalformedText) {
  std::string_view reason;
  EXPECT_FALSE(EpochToTaiNs("1971-12-31T00:00:00", "UTC", &reason));
  EXPECT_EQ(reason, "utc_before_1972");
  EXPECT_TRUE(EpochToTaiNs("1971-12-31T00:00:00", "TAI", &reason));
  EXPECT_FALSE(EpochToTaiNs("2024-01-01T00:00:00", "TCB", &reason));
  EXPECT_EQ(reason, "unsupported_time_system");
  for (const char* bad :
       {"2024-01-01", "2024-13-01T00:00:00", "2023-02-29T00:00:00", "2023-366T00:00:00",
        "2024-01-01T24:00:00", "2024-01-01 00:00:00", "2024-01-01T00:00:00.",
        "2024-01-01T00:00:00ZZ", "24-01-01T00:00:00", "2400-01-01T00:00:00"}) {
    reason = {};
    EXPECT_FALSE(EpochToTaiNs(bad, "TAI", &reason)) << bad;
    EXPECT_EQ(reason, "malformed") << bad;
  }
}

// ---- the four angle types, KVN and XML, 1.0 and 2.0 --------------------------------------------

TEST(TdmReader, KvnAzelV2MergesSegmentsOfOnePairAndCountsOtherObservables) {
  RecordedData sut;
  ReadError err;
  ASSERT_TRUE(ReadFile("azel_utc_v2.kvn", &sut, &err)) << Where(err);
  EXPECT_EQ(sut.format, "tdm");
  ASSERT_EQ(sut.rows.size(), 4u);
  EXPECT_TRUE(sut.refused.empty());
  for (const RecordedRow& r : sut.rows) {
    EXPECT_EQ(r.channel_id, "STATION-A/OBJECT-7");
    EXPECT_EQ(r.sample.sigma_beta_rad, 0.0);  // no sigma in a TDM: the flag's default applies
    EXPECT_EQ(r.sample.sigma_alpha_rad, 0.0);
  }
  EXPECT_EQ(sut.rows[0].line, 22u);
  EXPECT_EQ(sut.rows[1].line, 25u);  // tabs around '='
  EXPECT_EQ(sut.rows[2].line, 28u);
  EXPECT_EQ(sut.rows[3].line, 40u);  // ANGLE_2 before ANGLE_1, day-of-year epoch
  EXPECT_DOUBLE_EQ(sut.rows[0].sample.alpha_rad, 120.5 * core::kDegToRad);  // ANGLE_1 = azimuth
  EXPECT_DOUBLE_EQ(sut.rows[0].sample.beta_rad, 10.25 * core::kDegToRad);   // ANGLE_2 = elevation
  EXPECT_DOUBLE_EQ(sut.rows[2].sample.alpha_rad, -30.0 * core::kDegToRad);
  EXPECT_DOUBLE_EQ(sut.rows[3].sample.alpha_rad, 200.0 * core::kDegToRad);
  EXPECT_DOUBLE_EQ(sut.rows[3].sample.beta_rad, 45.0 * core::kDegToRad);
  EXPECT_EQ(sut.rows[0].sample.t_ns, CivilNs(2024, 2, 29, 23, 59, 58) + 37 * kNs);
  EXPECT_EQ(sut.rows[1].sample.t_ns - sut.rows[0].sample.t_ns, kNs + kNs / 2);
  EXPECT_EQ(sut.rows[3].sample.t_ns, CivilNs(2024, 3, 1, 6) + 37 * kNs);
  EXPECT_EQ(sut.skipped_observables.at("RANGE"), 2u);
  EXPECT_EQ(sut.skipped_observables.at("RECEIVE_FREQ_2"), 1u);
  ASSERT_EQ(sut.sources.size(), 1u);
  const ChannelSource& src = sut.sources.at("STATION-A/OBJECT-7");
  EXPECT_EQ(src.angle_type, "AZEL");
  EXPECT_EQ(src.segments, 2u);
  ASSERT_EQ(src.corrections.size(), 1u);
  EXPECT_FALSE(src.corrections[0].added_by_reader);
  EXPECT_EQ(src.corrections[0].angle_2_deg, 0.0);
  EXPECT_EQ(src.corrections[0].n_samples, 4u);
}

TEST(TdmReader, KvnRadecV1AddsCorrectionsThatAreNotYetApplied) {
  RecordedData sut;
  ReadError err;
  ASSERT_TRUE(ReadFile("radec_tai_v1.kvn", &sut, &err)) << Where(err);
  ASSERT_EQ(sut.rows.size(), 2u);
  EXPECT_EQ(sut.rows[0].channel_id, "TELESCOPE-1/GEO-42");
  EXPECT_NEAR(sut.rows[0].sample.alpha_rad, (67.013 + 0.01) * core::kDegToRad, 1e-15);  // RA
  EXPECT_NEAR(sut.rows[0].sample.beta_rad, (-12.5 - 0.002) * core::kDegToRad, 1e-15);   // dec
  EXPECT_NEAR(sut.rows[1].sample.alpha_rad, 360.0 * core::kDegToRad, 1e-13);
  EXPECT_EQ(sut.rows[0].sample.t_ns, CivilNs(2007, 8, 29, 7, 0, 2));  // TAI: as written
  EXPECT_EQ(sut.skipped_observables.at("MAG"), 1u);
  const ChannelSource& src = sut.sources.at("TELESCOPE-1/GEO-42");
  EXPECT_EQ(src.angle_type, "RADEC");
  EXPECT_EQ(src.reference_frame, "EME2000");
  ASSERT_EQ(src.corrections.size(), 1u);
  EXPECT_TRUE(src.corrections[0].added_by_reader);
  EXPECT_DOUBLE_EQ(src.corrections[0].angle_1_deg, 0.01);
  EXPECT_DOUBLE_EQ(src.corrections[0].angle_2_deg, -0.002);
}

TEST(TdmReader, XmlXeynV1KeepsCorrectionsAlreadyApplied) {
  RecordedData sut;
  ReadError err;
  ASSERT_TRUE(ReadFile("xeyn_gps_v1.xml", &sut, &err)) << Where(err);
  ASSERT_EQ(sut.rows.size(), 2u);
  EXPECT_EQ(sut.rows[0].channel_id, "XY-ANTENNA/LEO-3");
  EXPECT_EQ(sut.rows[0].line, 27u);  // the parser's line of <ANGLE_1>
  EXPECT_EQ(sut.rows[1].line, 39u);
  EXPECT_DOUBLE_EQ(sut.rows[0].sample.alpha_rad, -20.5 * core::kDegToRad);  // X angle
  EXPECT_DOUBLE_EQ(sut.rows[0].sample.beta_rad, 30.75 * core::kDegToRad);   // Y angle, as given
  EXPECT_EQ(sut.rows[0].sample.t_ns, CivilNs(2010, 4, 30, 10) + 19 * kNs);  // GPS
  EXPECT_EQ(sut.rows[1].sample.t_ns - sut.rows[0].sample.t_ns, 10 * kNs);   // day-of-year form
  EXPECT_EQ(sut.skipped_observables.at("RANGE"), 1u);
  const ChannelSource& src = sut.sources.at("XY-ANTENNA/LEO-3");
  EXPECT_EQ(src.angle_type, "XEYN");
  ASSERT_EQ(src.corrections.size(), 1u);
  EXPECT_FALSE(src.corrections[0].added_by_reader);
  EXPECT_DOUBLE_EQ(src.corrections[0].angle_1_deg, 0.5);
  EXPECT_DOUBLE_EQ(src.corrections[0].angle_2_deg, -0.25);
}

TEST(TdmReader, XmlXsyeV2KeepsPairsApartAndRecordsCorrectionsPerSegment) {
  RecordedData sut;
  ReadError err;
  ASSERT_TRUE(ReadFile("xsye_tt_v2.xml", &sut, &err)) << Where(err);
  ASSERT_EQ(sut.rows.size(), 3u);
  EXPECT_EQ(sut.rows[0].channel_id, "MOUNT-S/SAT-9");
  EXPECT_EQ(sut.rows[1].channel_id, "MOUNT-S/SAT-9");
  EXPECT_EQ(sut.rows[2].channel_id, "MOUNT-N/SAT-9");
  EXPECT_DOUBLE_EQ(sut.rows[0].sample.beta_rad, (-40.0 + 0.125) * core::kDegToRad);  // NO: added
  EXPECT_DOUBLE_EQ(sut.rows[1].sample.beta_rad, -39.5 * core::kDegToRad);  // no correction
  EXPECT_EQ(sut.rows[1].line, 36u);
  EXPECT_EQ(sut.rows[0].sample.t_ns, CivilNs(2021, 6, 1) - 32'184'000'000);  // TT
  EXPECT_EQ(sut.skipped_observables.at("DOPPLER_INTEGRATED"), 2u);
  const ChannelSource& src = sut.sources.at("MOUNT-S/SAT-9");
  EXPECT_EQ(src.angle_type, "XSYE");
  EXPECT_EQ(src.segments, 2u);
  ASSERT_EQ(src.corrections.size(), 2u);
  EXPECT_TRUE(src.corrections[0].added_by_reader);
  EXPECT_DOUBLE_EQ(src.corrections[0].angle_2_deg, 0.125);
  EXPECT_FALSE(src.corrections[1].added_by_reader);
  EXPECT_EQ(sut.sources.at("MOUNT-N/SAT-9").segments, 1u);
}

// ---- refusals: counted with their line, the rest of the file still read -----------------------

TEST(TdmReader, RefusesUnusableObservationsByReasonWithTheirLines) {
  RecordedData sut;
  ReadError err;
  ASSERT_TRUE(ReadFile("refusals.kvn", &sut, &err)) << Where(err);
  ASSERT_EQ(sut.rows.size(), 4u);
  EXPECT_EQ(sut.rows[0].line, 11u);
  EXPECT_EQ(sut.rows[1].line, 14u);
  EXPECT_EQ(sut.rows[2].line, 23u);
  EXPECT_EQ(sut.rows[3].line, 25u);  // -180: the inclusive end is fine
  using Lines = std::vector<std::size_t>;
  EXPECT_EQ(RefusedLines(sut, "missing_angle_2"), Lines{13});
  EXPECT_EQ(RefusedLines(sut, "missing_angle_1"), Lines{16});
  EXPECT_EQ(RefusedLines(sut, "epoch_out_of_order"), Lines{17});
  EXPECT_EQ(RefusedLines(sut, "angle_1_out_of_range"), Lines{19});
  EXPECT_EQ(RefusedLines(sut, "angle_2_out_of_range"), Lines{22});
  EXPECT_EQ(RefusedLines(sut, "no_angle_type"), (Lines{35, 36}));
  EXPECT_EQ(RefusedLines(sut, "unsupported_time_system"), (Lines{46, 47}));
  EXPECT_EQ(RefusedLines(sut, "angle_frame_differs"), (Lines{57, 58}));
  EXPECT_EQ(sut.refused.size(), 11u);
  EXPECT_EQ(sut.skipped_observables.at("RANGE"), 1u);
  EXPECT_EQ(sut.sources.at("S1/T1").angle_type, "AZEL");
}

TEST(TdmReader, RefusesUtcBefore1972AndSegmentsWithoutTimeSystem) {
  RecordedData sut;
  ReadError err;
  ASSERT_TRUE(ReadText(
      Kvn(kMeta, "ANGLE_1 = 1970-01-01T00:00:00 1\nANGLE_2 = 1970-01-01T00:00:00 2\n"), &sut, &err))
      << Where(err);
  EXPECT_EQ(RefusedLines(sut, "utc_before_1972"), (std::vector<std::size_t>{11, 12}));
  RecordedData no_ts;
  ASSERT_TRUE(ReadText(Kvn("PARTICIPANT_1 = S\nPARTICIPANT_2 = T\nANGLE_TYPE = AZEL\n",
                           "ANGLE_1 = 2024-01-01T00:00:00 1\n"),
                       &no_ts, &err))
      << Where(err);
  EXPECT_EQ(RefusedLines(no_ts, "no_time_system"), (std::vector<std::size_t>{10}));
}

TEST(TdmReader, AngleRangeEndsAreInclusiveWhereTheStandardSaysSo) {
  RecordedData sut;
  ReadError err;
  ASSERT_TRUE(
      ReadText(Kvn(kMeta,
                   "ANGLE_1 = 2024-01-01T00:00:00 -180\nANGLE_2 = 2024-01-01T00:00:00 -90\n"
                   "ANGLE_1 = 2024-01-01T00:00:01 359.999\nANGLE_2 = 2024-01-01T00:00:01 90\n"
                   "ANGLE_1 = 2024-01-01T00:00:02 -180.001\nANGLE_2 = 2024-01-01T00:00:02 0\n"
                   "ANGLE_1 = 2024-01-01T00:00:03 0\nANGLE_2 = 2024-01-01T00:00:03 -90.001\n"),
               &sut, &err))
      << Where(err);
  EXPECT_EQ(sut.rows.size(), 2u);
  EXPECT_EQ(RefusedLines(sut, "angle_1_out_of_range"), (std::vector<std::size_t>{15}));
  EXPECT_EQ(RefusedLines(sut, "angle_2_out_of_range"), (std::vector<std::size_t>{18}));
}

TEST(TdmReader, Ut1AndTdbApproximationsAreNotedOncePerSegment) {
  RecordedData sut;
  ReadError err;
  ASSERT_TRUE(
      ReadText(Kvn("TIME_SYSTEM = UT1\nPARTICIPANT_1 = S\nPARTICIPANT_2 = T\nANGLE_TYPE = AZEL\n",
                   "ANGLE_1 = 2024-03-01T06:00:00 1\nANGLE_2 = 2024-03-01T06:00:00 2\n"),
               &sut, &err))
      << Where(err);
  ASSERT_EQ(sut.rows.size(), 1u);
  EXPECT_EQ(sut.rows[0].sample.t_ns, CivilNs(2024, 3, 1, 6) + 37 * kNs);
  ASSERT_EQ(sut.notes.size(), 1u);
  EXPECT_NE(sut.notes[0].find("line 4: TIME_SYSTEM UT1 taken as UTC"), std::string::npos)
      << sut.notes[0];
}

TEST(TdmReader, NonFiniteAngleIsKeptForTheEstimatorToRefuse) {
  RecordedData sut;
  ReadError err;
  ASSERT_TRUE(
      ReadText(Kvn(kMeta, "ANGLE_1 = 2024-01-01T00:00:00 nan\nANGLE_2 = 2024-01-01T00:00:00 2\n"),
               &sut, &err))
      << Where(err);
  ASSERT_EQ(sut.rows.size(), 1u);
  EXPECT_TRUE(std::isnan(sut.rows[0].sample.alpha_rad));
}

// A TAI count since 1958 beyond 2^62 ns (an epoch after 2104-02) is a value the estimate refuses on
// its line, as a CSV time beyond int64 is; the epochs before it are used.
TEST(EstimateChannels, ATdmEpochAfter2104IsRefusedTimeOutOfRangeOnItsLine) {
  RecordedData data;
  ReadError err;
  ASSERT_TRUE(ReadText(Kvn(kMeta,
                           "ANGLE_1 = 2024-01-01T00:00:00 10\nANGLE_2 = 2024-01-01T00:00:00 20\n"
                           "ANGLE_1 = 2104-01-01T00:00:00 11\nANGLE_2 = 2104-01-01T00:00:00 21\n"
                           "ANGLE_1 = 2150-01-01T00:00:00 12\nANGLE_2 = 2150-01-01T00:00:00 22\n"),
                       &data, &err))
      << Where(err);
  ASSERT_EQ(data.rows.size(), 3u);
  const json sut = EstimateChannels(data, {});
  const json& ch = sut["channels"][0];
  EXPECT_EQ(ch["rejected"]["count"], 1) << ch.dump();
  EXPECT_EQ(ch["rejected"]["by_reason"]["time_out_of_range"]["count"], 1) << ch.dump();
}

// ---- malformed files: FILE:LINE:COL, nothing estimated -----------------------------------------

TEST(TdmReader, UnknownAngleTypeIsAFileErrorAtItsValue) {
  RecordedData sut;
  ReadError err;
  EXPECT_FALSE(ReadFile("unknown_angle_type.kvn", &sut, &err));
  EXPECT_EQ(err.line, 8u);
  EXPECT_EQ(err.column, 14u);
  EXPECT_NE(err.message.find("AZ_EL"), std::string::npos) << err.message;
}

TEST(TdmReader, DataLineWithoutValueIsAFileError) {
  RecordedData sut;
  ReadError err;
  EXPECT_FALSE(ReadFile("malformed_data_line.kvn", &sut, &err));
  EXPECT_EQ(err.line, 12u);
  EXPECT_EQ(err.column, 11u);
  EXPECT_NE(err.message.find("EPOCH VALUE"), std::string::npos) << err.message;
}

TEST(TdmReader, MalformedXmlReportsTheParserLine) {
  RecordedData sut;
  ReadError err;
  EXPECT_FALSE(ReadFile("malformed.xml", &sut, &err));
  EXPECT_EQ(err.line, 16u) << Where(err);
  EXPECT_NE(err.message.find("XML"), std::string::npos) << err.message;
}

struct MalformedCase {
  const char* what;
  std::string text;
  std::size_t line;
  std::size_t column;
  const char* message_part;
};

TEST(TdmReader, EveryMalformedKvnConstructNamesLineAndColumn) {
  const std::string ok_data = "ANGLE_1 = 2024-01-01T00:00:00 1\n";
  const std::vector<MalformedCase> cases = {
      {"version", "CCSDS_TDM_VERS = 3.0\n", 1, 18, "CCSDS_TDM_VERS"},
      {"not first", "ORIGINATOR = X\nCCSDS_TDM_VERS = 2.0\n", 1, 1, "starts with CCSDS_TDM_VERS"},
      {"no segment", "CCSDS_TDM_VERS = 2.0\nORIGINATOR = X\n", 2, 0, "no segment"},
      {"DATA before META_STOP", "CCSDS_TDM_VERS = 2.0\nMETA_START\nDATA_START\n", 3, 1,
       "META_STOP"},
      {"unclosed",
       "CCSDS_TDM_VERS = 2.0\nMETA_START\n" + kMeta + "META_STOP\nDATA_START\n" + ok_data, 9, 0,
       "DATA_STOP missing"},
      {"no '='", Kvn(kMeta + "ANGLE_TYPE AZEL\n", ""), 9, 1, "KEYWORD = value"},
      {"bad epoch", Kvn(kMeta, "ANGLE_1 = 2024-02-30T00:00:00 1\n"), 11, 11, "malformed epoch"},
      {"bad number", Kvn(kMeta, "ANGLE_2 = 2024-01-01T00:00:00 1.2.3\n"), 11, 31, "not a number"},
      {"two values", Kvn(kMeta, "ANGLE_1 = 2024-01-01T00:00:00 1 2\n"), 11, 31, "one observable"},
      {"unit", Kvn(kMeta, "ANGLE_1 = 2024-01-01T00:00:00 1 [rad]\n"), 11, 31, "not a number"},
      {"duplicate", Kvn(kMeta + "ANGLE_TYPE = RADEC\n", ""), 9, 1, "given twice"},
      {"time system", Kvn("TIME_SYSTEM = MARS\n", ""), 5, 15, "unknown TIME_SYSTEM"},
      {"no participant 1", Kvn("TIME_SYSTEM = UTC\n", ""), 6, 1, "no PARTICIPANT_1"},
      {"no participant 2",
       Kvn("TIME_SYSTEM = UTC\nPARTICIPANT_1 = S\nANGLE_TYPE = AZEL\n", ok_data), 10, 1,
       "without PARTICIPANT_2"},
      {"slash in name", Kvn("TIME_SYSTEM = UTC\nPARTICIPANT_1 = A/B\n", ""), 6, 17, "contains '/'"},
      {"correction alone", Kvn(kMeta + "CORRECTION_ANGLE_2 = 0.1\n", ""), 10, 1,
       "not CORRECTIONS_APPLIED"},
      {"applied value", Kvn(kMeta + "CORRECTIONS_APPLIED = MAYBE\n", ""), 9, 23, "YES or NO"},
      {"header keyword", "CCSDS_TDM_VERS = 2.0\nANGLE_1 = 2024-01-01T00:00:00 1\n", 2, 1,
       "in the header"},
      {"data among metadata", "CCSDS_TDM_VERS = 2.0\nMETA_START\n" + kMeta + ok_data, 7, 1,
       "among the metadata"},
      {"data outside block", Kvn(kMeta, "") + ok_data, 12, 1, "outside a META or DATA block"},
  };
  for (const MalformedCase& c : cases) {
    RecordedData sut;
    ReadError err;
    EXPECT_FALSE(ReadText(c.text, &sut, &err)) << c.what;
    EXPECT_EQ(err.line, c.line) << c.what << ": " << Where(err);
    EXPECT_EQ(err.column, c.column) << c.what << ": " << Where(err);
    EXPECT_NE(err.message.find(c.message_part), std::string::npos) << c.what << ": " << err.message;
  }
}

TEST(TdmReader, EveryMalformedXmlConstructNamesItsLine) {
  const std::string head = "<?xml version=\"1.0\"?>\n<tdm id=\"CCSDS_TDM_VERS\" version=\"2.0\">\n";
  const std::string meta =
      "<metadata><TIME_SYSTEM>UTC</TIME_SYSTEM><PARTICIPANT_1>S</PARTICIPANT_1>"
      "<PARTICIPANT_2>T</PARTICIPANT_2><ANGLE_TYPE>AZEL</ANGLE_TYPE></metadata>\n";
  const std::vector<MalformedCase> cases = {
      {"root", "<?xml version=\"1.0\"?>\n<opm/>\n", 2, 1, "not <tdm>"},
      {"version", "<tdm id=\"CCSDS_TDM_VERS\" version=\"9.9\"><body/></tdm>\n", 1, 1, "version"},
      {"no body", head + "<header/>\n</tdm>\n", 2, 1, "no <body>"},
      {"no EPOCH",
       head + "<body><segment>\n" + meta +
           "<data>\n<observation><ANGLE_1>1</ANGLE_1></observation>\n"
           "</data></segment></body></tdm>\n",
       6, 1, "no <EPOCH>"},
      {"bad epoch",
       head + "<body><segment>\n" + meta +
           "<data>\n<observation><EPOCH>2024-1-1T00:00:00</EPOCH>"
           "<ANGLE_1>1</ANGLE_1></observation>\n</data></segment></body></tdm>\n",
       6, 14, "malformed epoch"},
      {"angle type",
       head + "<body><segment>\n<metadata><PARTICIPANT_1>S</PARTICIPANT_1>\n"
              "<ANGLE_TYPE>LATLON</ANGLE_TYPE></metadata><data/></segment></body></tdm>\n",
       5, 1, "unknown ANGLE_TYPE"},
      {"unclosed", head + "<body>\n", 3, 0, "XML"},
  };
  for (const MalformedCase& c : cases) {
    RecordedData sut;
    ReadError err;
    EXPECT_FALSE(ReadText(c.text, &sut, &err)) << c.what;
    EXPECT_EQ(err.line, c.line) << c.what << ": " << Where(err);
    EXPECT_EQ(err.column, c.column) << c.what << ": " << Where(err);
    EXPECT_NE(err.message.find(c.message_part), std::string::npos) << c.what << ": " << err.message;
  }
}

TEST(TdmReader, FormatIsToldByTheFirstKeywordOrAnXmlStart) {
  EXPECT_TRUE(LooksLikeTdm("CCSDS_TDM_VERS = 2.0\n"));
  EXPECT_TRUE(LooksLikeTdm("\xEF\xBB\xBF\n\nCOMMENT x\n  CCSDS_TDM_VERS=1.0\n"));
  EXPECT_TRUE(LooksLikeTdm("<?xml version=\"1.0\"?><tdm/>"));
  EXPECT_TRUE(LooksLikeTdm("  <tdm version=\"2.0\">"));
  EXPECT_FALSE(LooksLikeTdm("channel_id,t_s,beta_deg,alpha_deg\n"));
  EXPECT_FALSE(LooksLikeTdm("# CCSDS_TDM_VERS = 2.0\nchannel_id,t_s\n"));
  EXPECT_FALSE(LooksLikeTdm(""));
}

// ---- the estimate over a TDM -------------------------------------------------------------------

TEST(EstimateChannels, TdmChannelsCarryFormatCorrectionsAndReaderRefusals) {
  RecordedData data;
  ReadError err;
  ASSERT_TRUE(ReadFile("refusals.kvn", &data, &err)) << Where(err);
  const json sut = EstimateChannels(data, {});
  ASSERT_EQ(sut["channels"].size(), 1u);
  const json& ch = sut["channels"][0];
  EXPECT_EQ(ch["channel_id"], "S1/T1");
  EXPECT_EQ(ch["input_format"], "tdm");
  EXPECT_EQ(ch["angle_type"], "AZEL");
  EXPECT_EQ(ch["tdm_segments"], 4);
  EXPECT_EQ(ch["n_samples"], 4);
  EXPECT_EQ(ch["rejected"]["count"], 11);
  EXPECT_EQ(ch["rejected"]["by_reason"]["epoch_out_of_order"]["lines"], json::array({17}));
  EXPECT_EQ(ch["rejected"]["by_reason"]["no_angle_type"]["count"], 2);
  EXPECT_EQ(ch["corrections_applied"]["angle_2_deg"], 0.0);
  EXPECT_EQ(ch["corrections_applied"]["added_by_reader"], false);
  EXPECT_EQ(sut["skipped_observables"]["RANGE"], 1);
  EXPECT_EQ(sut["input_format"], "tdm");
}

TEST(EstimateChannels, DisagreeingCorrectionsAreListedNotMerged) {
  RecordedData data;
  ReadError err;
  ASSERT_TRUE(ReadFile("xsye_tt_v2.xml", &data, &err)) << Where(err);
  const json sut = EstimateChannels(data, {});
  ASSERT_EQ(sut["channels"].size(), 2u);
  const json& corr = sut["channels"][0]["corrections_applied"];
  EXPECT_TRUE(corr["angle_2_deg"].is_null()) << corr.dump();
  ASSERT_EQ(corr["sets"].size(), 2u);
  EXPECT_EQ(corr["sets"][0]["angle_2_deg"], 0.125);
  EXPECT_EQ(corr["sets"][0]["n_samples"], 1);
}

// A planar track with known S_beta, written as TDM (KVN or XML) with a CORRECTION_ANGLE_2 the
// reader must add back; `goniobias estimate` must find S_beta within 4 sigma.
void ExpectRecoversKnownBias(bool xml) {
  std::mt19937_64 rng(20240601);
  core::TrackSpec spec;
  spec.inclination_rad = 40.0 * core::kDegToRad;
  spec.node_rad = 25.0 * core::kDegToRad;
  spec.arc_rad = 90.0 * core::kDegToRad;
  spec.n_samples = 240;
  spec.s_beta_rad = 0.05 * core::kDegToRad;  // 180 arcsec
  spec.s_alpha_rad = 0.2 * core::kDegToRad;
  testing::TdmTrack track{"OPT-STATION", "TARGET-1", core::MakeTrack(spec, rng), 0.004};
  const std::string path = TempPath(xml ? "known_bias.xml" : "known_bias.tdm");
  ASSERT_TRUE(testing::WriteTdm(path, {track}, xml, CivilNs(2025, 3, 1, 12)));
  const testing::CommandResult run = RunGoniobias("estimate --input " + path);
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const json out = json::parse(run.out);
  ASSERT_EQ(out["channels"].size(), 1u) << run.out;
  const json& ch = out["channels"][0];
  EXPECT_EQ(ch["channel_id"], "OPT-STATION/TARGET-1");
  EXPECT_EQ(ch["input_format"], "tdm");
  ASSERT_EQ(ch["status"], "ok") << ch.dump();
  EXPECT_EQ(ch["n_samples"], 240);
  EXPECT_EQ(ch["corrections_applied"]["added_by_reader"], true);
  EXPECT_DOUBLE_EQ(ch["corrections_applied"]["angle_2_deg"].get<double>(), 0.004);
  EXPECT_EQ(out["skipped_observables"]["RANGE"], 24);
  const double err_sigma =
      (ch["s_beta_rad"].get<double>() - spec.s_beta_rad) / ch["sigma_s_beta_rad"].get<double>();
  EXPECT_LE(std::abs(err_sigma), 4.0) << ch.dump();
  EXPECT_NEAR(ch["t_first_s"].get<double>(), static_cast<double>(CivilNs(2025, 3, 1, 12)) * 1e-9,
              1e-3);
  std::filesystem::remove(path);
}

TEST(GoniobiasEstimate, RecoversKnownBiasFromSyntheticKvnTdm) { ExpectRecoversKnownBias(false); }
TEST(GoniobiasEstimate, RecoversKnownBiasFromSyntheticXmlTdm) { ExpectRecoversKnownBias(true); }

TEST(GoniobiasEstimate, MalformedTdmExitsTwoNamingFileLineAndColumn) {
  const std::string path = DataPath("malformed_data_line.kvn");
  const testing::CommandResult sut = RunGoniobias("estimate --input " + path);
  EXPECT_EQ(sut.exit_code, 2);
  EXPECT_TRUE(sut.out.empty()) << sut.out;
  EXPECT_NE(sut.err.find(path + ":12:11:"), std::string::npos) << sut.err;
}

TEST(GoniobiasEstimate, FormatFlagOverridesDetection) {
  const std::string tdm = DataPath("azel_utc_v2.kvn");
  const testing::CommandResult as_csv = RunGoniobias("estimate --format csv --input " + tdm);
  EXPECT_EQ(as_csv.exit_code, 2);
  EXPECT_NE(as_csv.err.find("lacks required column"), std::string::npos) << as_csv.err;
  const testing::CommandResult auto_tdm = RunGoniobias("estimate --input - < " + tdm);
  ASSERT_EQ(auto_tdm.exit_code, 0) << auto_tdm.err;
  const json out = json::parse(auto_tdm.out);
  EXPECT_EQ(out["channels"][0]["input_format"], "tdm");
  EXPECT_EQ(out["skipped_observables"]["RECEIVE_FREQ_2"], 1);
  const std::string csv = TempPath("fmt.csv");
  std::ofstream(csv) << "channel_id,t_s,beta_deg,alpha_deg\na,0,1,2\n";
  const testing::CommandResult as_tdm = RunGoniobias("estimate --format tdm --input " + csv);
  EXPECT_EQ(as_tdm.exit_code, 2);
  EXPECT_NE(as_tdm.err.find(csv + ":1:1:"), std::string::npos) << as_tdm.err;
  const testing::CommandResult auto_csv = RunGoniobias("estimate --input " + csv);
  ASSERT_EQ(auto_csv.exit_code, 0) << auto_csv.err;
  const json csv_out = json::parse(auto_csv.out);
  EXPECT_EQ(csv_out["channels"][0]["input_format"], "csv");
  EXPECT_FALSE(csv_out.contains("skipped_observables"));
  std::filesystem::remove(csv);
}

}  // namespace
}  // namespace goniobias::io
