// ReadCsv's contracts: what a malformed file reports (line and field), what a well-formed but
// unusable row leaves to the estimator, and the spellings of CSV that spreadsheets and Windows
// tools write (byte-order mark, RFC 4180 quoting, CRLF line ends).
#include "io/csv_reader.h"

#include <gtest/gtest.h>

#include <cmath>
#include <sstream>
#include <string>

namespace goniobias::io {
namespace {

bool Parse(const std::string& text, CsvData* data, CsvError* err) {
  std::istringstream in(text);
  return ReadCsv(in, data, err);
}

constexpr const char* kHeader = "channel_id,t_s,beta_deg,alpha_deg\n";

TEST(CsvReader, MissingRequiredColumnIsAnErrorOnTheHeaderLine) {
  CsvData data;
  CsvError err;
  EXPECT_FALSE(Parse("# recorded\n\nchannel_id,t_s,alpha_deg\na,0,1\n", &data, &err));
  EXPECT_EQ(err.line, 3u);
  EXPECT_EQ(err.column, 0u);
  EXPECT_NE(err.message.find("beta_deg|beta_rad"), std::string::npos) << err.message;
}

TEST(CsvReader, NonNumberFieldNamesLineAndColumn) {
  CsvData data;
  CsvError err;
  EXPECT_FALSE(Parse(std::string(kHeader) + "a,0,1,2\na,1,2,east\n", &data, &err));
  EXPECT_EQ(err.line, 3u);
  EXPECT_EQ(err.column, 4u);
  EXPECT_NE(err.message.find("'east'"), std::string::npos) << err.message;
}

TEST(CsvReader, NanRowIsKeptWithItsLineNumberForTheEstimatorToRefuse) {
  CsvData data;
  CsvError err;
  ASSERT_TRUE(Parse(std::string(kHeader) + "a,0,1,2\na,1,nan,2\n", &data, &err)) << err.message;
  ASSERT_EQ(data.rows.size(), 2u);
  EXPECT_EQ(data.rows[1].line, 3u);
  EXPECT_TRUE(std::isnan(data.rows[1].sample.beta_rad));
}

TEST(CsvReader, AcceptsUtf8ByteOrderMarkBeforeTheHeader) {
  CsvData data;
  CsvError err;
  ASSERT_TRUE(Parse("\xEF\xBB\xBF" + std::string(kHeader) + "a,0,1,2\n", &data, &err))
      << err.line << ":" << err.column << ": " << err.message;
  ASSERT_EQ(data.rows.size(), 1u);
  EXPECT_EQ(data.rows[0].channel_id, "a");
  EXPECT_TRUE(data.ignored_columns.empty());
}

TEST(CsvReader, ParsesRfc4180QuotedFieldsWithCommasAndDoubledQuotes) {
  CsvData data;
  CsvError err;
  ASSERT_TRUE(
      Parse("\"channel_id\",t_s,beta_deg,alpha_deg,note\n"
            "\"station 1, az \"\"A\"\"\",\"1.5\",10,20,\"x, y\"\n"
            "plain,2,11,21,\"\"\n",
            &data, &err))
      << err.line << ":" << err.column << ": " << err.message;
  ASSERT_EQ(data.rows.size(), 2u);
  EXPECT_EQ(data.rows[0].channel_id, "station 1, az \"A\"");
  EXPECT_EQ(data.rows[0].sample.t_ns, 1'500'000'000);
  EXPECT_DOUBLE_EQ(data.rows[0].sample.beta_rad, 10 * core::kDegToRad);
  EXPECT_DOUBLE_EQ(data.rows[0].sample.alpha_rad, 20 * core::kDegToRad);
  EXPECT_EQ(data.rows[1].channel_id, "plain");
  EXPECT_EQ(data.rows[1].line, 3u);
}

TEST(CsvReader, QuotedFieldMayHoldALineBreakAndRowsKeepTheirStartLine) {
  CsvData data;
  CsvError err;
  ASSERT_TRUE(
      Parse("channel_id,t_s,beta_deg,alpha_deg,note\n"
            "a,0,1,2,\"two\nlines\"\n"
            "a,1,1,2,x\n",
            &data, &err))
      << err.line << ":" << err.column << ": " << err.message;
  ASSERT_EQ(data.rows.size(), 2u);
  EXPECT_EQ(data.rows[0].line, 2u);
  EXPECT_EQ(data.rows[1].line, 4u);
}

TEST(CsvReader, MalformedQuotingNamesLineAndField) {
  CsvData data;
  CsvError err;
  EXPECT_FALSE(Parse(std::string(kHeader) + "a,0,\"1\"x,2\n", &data, &err));
  EXPECT_EQ(err.line, 2u);
  EXPECT_EQ(err.column, 3u);
  EXPECT_NE(err.message.find("quote"), std::string::npos) << err.message;
  EXPECT_FALSE(Parse(std::string(kHeader) + "a,0,1,\"2\n", &data, &err));
  EXPECT_EQ(err.line, 2u);
  EXPECT_EQ(err.column, 4u);
  EXPECT_NE(err.message.find("unterminated"), std::string::npos) << err.message;
}

TEST(CsvReader, AcceptsCrlfLineEnds) {
  CsvData data;
  CsvError err;
  ASSERT_TRUE(
      Parse("# exported\r\nchannel_id,t_s,beta_deg,alpha_deg,sigma_beta_arcsec\r\n"
            "\r\n"
            "a,0,1,2,\r\n"
            "a,1,1,2,3\r\n",
            &data, &err))
      << err.line << ":" << err.column << ": " << err.message;
  ASSERT_EQ(data.rows.size(), 2u);
  EXPECT_EQ(data.rows[0].line, 4u);
  EXPECT_EQ(data.rows[0].sample.sigma_beta_rad, 0.0);
  EXPECT_DOUBLE_EQ(data.rows[1].sample.sigma_beta_rad, 3 * core::kArcsecToRad);
  EXPECT_TRUE(data.ignored_columns.empty());
}

TEST(CsvReader, AcceptsBomQuotingAndCrlfTogether) {
  CsvData data;
  CsvError err;
  ASSERT_TRUE(
      Parse("\xEF\xBB\xBF"
            "\"channel_id\",t_s,beta_deg,alpha_deg,note\r\n"
            "\"a,1\",0,1,2,\"n\"\r\n"
            "\"a,1\",1,1,\"2\",\r\n",
            &data, &err))
      << err.line << ":" << err.column << ": " << err.message;
  ASSERT_EQ(data.rows.size(), 2u);
  EXPECT_EQ(data.rows[0].channel_id, "a,1");
  EXPECT_EQ(data.rows[1].line, 3u);
  EXPECT_DOUBLE_EQ(data.rows[1].sample.alpha_rad, 2 * core::kDegToRad);
  ASSERT_EQ(data.ignored_columns.size(), 1u);
  EXPECT_EQ(data.ignored_columns[0], "note");
}

}  // namespace
}  // namespace goniobias::io
