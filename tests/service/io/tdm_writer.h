// Test helper: writes synthetic samples (core::MakeTrack) as a CCSDS TDM, KVN or XML, so tests can
// feed `goniobias estimate` a message whose S_beta is known.
#pragma once

#include <chrono>
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <string>
#include <vector>

#include "goniobias/core/types.h"

namespace goniobias::testing {

// TAI ns since 1958-01-01T00:00:00 (the reader's scale) -> "YYYY-MM-DDThh:mm:ss.fffffffff".
// The writer uses TIME_SYSTEM = TAI, so no leap second enters.
inline std::string TaiEpoch(std::int64_t t_ns) {
  using std::chrono::days;
  constexpr std::int64_t kNsPerDay = 86'400'000'000'000;
  const std::chrono::sys_days epoch1958 =
      std::chrono::sys_days{std::chrono::year{1958} / std::chrono::January / 1};
  std::int64_t day = t_ns / kNsPerDay;
  std::int64_t ns = t_ns % kNsPerDay;
  if (ns < 0) {
    ns += kNsPerDay;
    --day;
  }
  const std::chrono::year_month_day ymd{epoch1958 + days{day}};
  const std::int64_t s = ns / 1'000'000'000;
  char buf[64];
  std::snprintf(buf, sizeof buf, "%04d-%02u-%02uT%02lld:%02lld:%02lld.%09lld", int(ymd.year()),
                unsigned(ymd.month()), unsigned(ymd.day()), static_cast<long long>(s / 3600),
                static_cast<long long>(s / 60 % 60), static_cast<long long>(s % 60),
                static_cast<long long>(ns % 1'000'000'000));
  return buf;
}

struct TdmTrack {
  std::string participant_1;
  std::string participant_2;
  std::vector<core::Sample> samples;  // t_ns relative to t0_tai_ns
  // Written into the metadata with CORRECTIONS_APPLIED = NO, and subtracted from the angles in
  // the file, so a reader that adds it back sees the samples unchanged.
  double correction_angle_2_deg = 0.0;
};

// Writes `tracks` (one segment each, AZEL) as TDM 2.0; xml selects the XML form. Interleaves a
// RANGE observation after every tenth direction. Returns false when the file cannot be written.
inline bool WriteTdm(const std::string& path, const std::vector<TdmTrack>& tracks, bool xml,
                     std::int64_t t0_tai_ns) {
  std::ofstream out(path);
  out.precision(15);
  auto deg = [](double rad) { return rad * core::kRadToDeg; };
  if (xml) {
    out << "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
           "<tdm id=\"CCSDS_TDM_VERS\" version=\"2.0\">\n"
           "  <header><CREATION_DATE>2025-01-01T00:00:00</CREATION_DATE>"
           "<ORIGINATOR>GONIOBIAS-TEST</ORIGINATOR></header>\n  <body>\n";
  } else {
    out << "CCSDS_TDM_VERS = 2.0\nCREATION_DATE = 2025-01-01T00:00:00\n"
           "ORIGINATOR = GONIOBIAS-TEST\n";
  }
  for (const TdmTrack& tr : tracks) {
    const char* applied = tr.correction_angle_2_deg != 0.0 ? "NO" : "";
    if (xml) {
      out << "    <segment>\n      <metadata>\n"
          << "        <TIME_SYSTEM>TAI</TIME_SYSTEM>\n"
          << "        <PARTICIPANT_1>" << tr.participant_1 << "</PARTICIPANT_1>\n"
          << "        <PARTICIPANT_2>" << tr.participant_2 << "</PARTICIPANT_2>\n"
          << "        <PATH>2,1</PATH>\n        <ANGLE_TYPE>AZEL</ANGLE_TYPE>\n";
      if (*applied != '\0') {
        out << "        <CORRECTION_ANGLE_2>" << tr.correction_angle_2_deg
            << "</CORRECTION_ANGLE_2>\n        <CORRECTIONS_APPLIED>NO</CORRECTIONS_APPLIED>\n";
      }
      out << "      </metadata>\n      <data>\n";
    } else {
      out << "META_START\nTIME_SYSTEM = TAI\nPARTICIPANT_1 = " << tr.participant_1
          << "\nPARTICIPANT_2 = " << tr.participant_2 << "\nPATH = 2,1\nANGLE_TYPE = AZEL\n";
      if (*applied != '\0') {
        out << "CORRECTION_ANGLE_2 = " << tr.correction_angle_2_deg
            << "\nCORRECTIONS_APPLIED = NO\n";
      }
      out << "META_STOP\nDATA_START\n";
    }
    for (std::size_t i = 0; i < tr.samples.size(); ++i) {
      const core::Sample& s = tr.samples[i];
      const std::string epoch = TaiEpoch(t0_tai_ns + s.t_ns);
      const double a1 = deg(s.alpha_rad);
      const double a2 = deg(s.beta_rad) - tr.correction_angle_2_deg;
      auto obs = [&](const char* key, double v) {
        if (xml) {
          out << "        <observation><EPOCH>" << epoch << "</EPOCH><" << key << ">" << v << "</"
              << key << "></observation>\n";
        } else {
          out << key << " = " << epoch << " " << v << "\n";
        }
      };
      obs("ANGLE_1", a1);
      obs("ANGLE_2", a2);
      if (i % 10 == 0) obs("RANGE", 1000.0 + static_cast<double>(i));
    }
    out << (xml ? "      </data>\n    </segment>\n" : "DATA_STOP\n");
  }
  if (xml) out << "  </body>\n</tdm>\n";
  out.close();
  return static_cast<bool>(out);
}

}  // namespace goniobias::testing
