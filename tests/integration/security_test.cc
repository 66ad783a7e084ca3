// The DDS Security profile with real processes on loopback (docs/security.md): a test PKI from
// scripts/make-test-pki.sh; a secure `serve` with the service's identity; sensors, consumers and
// intruders as `simulate` / `monitor` / `serve` children with other identities or none. Every
// refusal must show in the service's /metrics or log with its reason.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <string>
#include <vector>

#include "integration/process_util.h"

namespace goniobias::service {
namespace {

using std::chrono::seconds;
using testing::Child;

using testing::kExe;

class Security : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    pki_ = new std::string(testing::TempDir("pki"));
    const std::string cmd = std::string(GONIOBIAS_SOURCE_DIR) + "/scripts/make-test-pki.sh " +
                            *pki_ + " > " + *pki_ + "/make-test-pki.log 2>&1";
    pki_ok_ = std::system(cmd.c_str()) == 0;
  }
  static void TearDownTestSuite() {
    delete pki_;
    pki_ = nullptr;
  }
  void SetUp() override {
    ASSERT_TRUE(pki_ok_) << Child::Slurp(*pki_ + "/make-test-pki.log");
    domain_ = testing::TestDomain(4);
    port_ = 25000 + static_cast<int>(::getpid() % 20000);
    dir_ = testing::TempDir(::testing::UnitTest::GetInstance()->current_test_info()->name());
  }

  // The six security flags of `identity` (a file stem of the PKI); `ca` is the identity CA.
  static std::vector<std::string> SecurityArgs(const std::string& identity,
                                               const std::string& ca = "ca") {
    const std::string& p = *pki_;
    return {"--security-identity-ca",
            p + "/" + ca + "_cert.pem",
            "--security-cert",
            p + "/" + identity + "_cert.pem",
            "--security-key",
            p + "/" + identity + "_key.pem",
            "--security-permissions-ca",
            p + "/ca_cert.pem",
            "--security-governance",
            p + "/governance.p7s",
            "--security-permissions",
            p + "/permissions.p7s"};
  }
  static std::vector<std::string> Join(std::vector<std::string> a,
                                       const std::vector<std::string>& b) {
    a.insert(a.end(), b.begin(), b.end());
    return a;
  }

  std::vector<std::string> ServeArgs(const std::string& identity) const {
    return Join({kExe, "serve", "--domain", std::to_string(domain_), "--workers", "1",
                 "--http-port", std::to_string(port_), "--estimate-period-ms", "200",
                 "--status-period-ms", "200", "--log-level", "info"},
                SecurityArgs(identity));
  }
  // A simulated sensor: `channels` channels PREFIX00000.. at 50 Hz for `duration_s`, waiting up
  // to `wait_match_s` for the service's readers.
  std::vector<std::string> SimulateArgs(const std::string& prefix, int channels, double duration_s,
                                        double wait_match_s = 15) const {
    return {kExe,
            "simulate",
            "--domain",
            std::to_string(domain_),
            "--channels",
            std::to_string(channels),
            "--rate-hz",
            "50",
            "--duration-s",
            std::to_string(duration_s),
            "--seed",
            "7",
            "--prefix",
            prefix,
            "--wait-match-s",
            std::to_string(wait_match_s),
            "--no-truth-stdout"};
  }
  std::vector<std::string> MonitorArgs(double duration_s) const {
    return {kExe,
            "monitor",
            "--domain",
            std::to_string(domain_),
            "--json",
            "--duration-s",
            std::to_string(duration_s)};
  }

  std::string Metrics() const { return testing::HttpGet(port_, "/metrics"); }
  // A labelled sample `name{reason="r"} value`, or -1.
  static double Rejected(const std::string& metrics, const std::string& reason) {
    return testing::MetricValue(metrics,
                                "goniobias_samples_rejected_total{reason=\"" + reason + "\"}");
  }
  bool WaitServing() const {
    return testing::WaitUntil([&] { return !Metrics().empty(); }, seconds(30));
  }
  static int Estimates(const std::string& monitor_stdout, const std::string& prefix) {
    int n = 0;
    for (const auto& j : testing::ReadJsonLines(monitor_stdout)) {
      if (j.value("type", "") == "estimate" && j.value("channel_id", "").rfind(prefix, 0) == 0) {
        ++n;
      }
    }
    return n;
  }
  static void Stop(Child& serve) {
    serve.Signal(SIGTERM);
    EXPECT_EQ(serve.Wait(seconds(20)).value_or(-1), 0) << serve.Stderr();
  }

  static std::string* pki_;
  static bool pki_ok_;
  int domain_ = 0;
  int port_ = 0;
  std::string dir_;
};

std::string* Security::pki_ = nullptr;
bool Security::pki_ok_ = false;

TEST_F(Security, PermittedSensorsEstimatesReachAPermittedConsumer) {
  Child serve(ServeArgs("service"), dir_ + "/serve.out", dir_ + "/serve.err");
  ASSERT_TRUE(WaitServing()) << serve.Stderr();
  Child monitor(Join(Join(MonitorArgs(40), {"--until-channels", "3", "--min-n-samples", "20"}),
                     SecurityArgs("consumer")),
                dir_ + "/mon.out", dir_ + "/mon.err");
  // Sensor A single samples, sensor B batches of 5: both topics under the secure profile. B starts
  // once A's writers matched: with the service, the monitor, A and B all starting within 0.2 s,
  // the service's handshake with B never completed in one CI run (neither side logged it in
  // 40 s), while every pair that authenticated went on normally.
  Child a(Join(SimulateArgs("A/", 2, 3), SecurityArgs("sensor_A")), dir_ + "/a.out",
          dir_ + "/a.err");
  EXPECT_TRUE(testing::WaitUntil(
      [&] { return testing::MetricValue(Metrics(), "goniobias_dds_sample_writers_matched") >= 1; },
      seconds(30)))
      << serve.Stderr();
  Child b(Join(Join(SimulateArgs("B/", 1, 3), {"--batch", "5"}), SecurityArgs("sensor_B")),
          dir_ + "/b.out", dir_ + "/b.err");
  EXPECT_EQ(a.Wait(seconds(40)).value_or(-1), 0) << a.Stderr();
  EXPECT_EQ(b.Wait(seconds(40)).value_or(-1), 0) << b.Stderr();
  EXPECT_EQ(monitor.Wait(seconds(40)).value_or(-1), 0) << monitor.Stderr();
  EXPECT_GT(Estimates(monitor.Stdout(), "A/"), 0) << monitor.Stdout() << serve.Stderr();
  EXPECT_GT(Estimates(monitor.Stdout(), "B/"), 0) << monitor.Stdout() << serve.Stderr();
  const std::string m = Metrics();
  EXPECT_GT(testing::MetricValue(m, "goniobias_samples_accepted_total"), 100) << m;
  EXPECT_EQ(Rejected(m, "sensor_not_permitted"), 0) << m;
  EXPECT_EQ(testing::MetricValue(m, "goniobias_dds_secure"), 1) << m;
  Stop(serve);
  EXPECT_NE(serve.Stderr().find("security on"), std::string::npos) << serve.Stderr();
}

// A recorded file replayed under a sensor's identity: every row of its sensor is accepted; a
// file that mixes sensors is refused before anything is sent (one identity, one partition).
TEST_F(Security, ReplayPublishesARecordedFileUnderItsSensorsIdentity) {
  const std::string csv = dir_ + "/pass.csv", mixed = dir_ + "/mixed.csv";
  {
    std::ofstream f(csv), g(mixed);
    f << "channel_id,t_s,beta_deg,alpha_deg\n";
    g << "channel_id,t_s,beta_deg,alpha_deg\n";
    for (int i = 0; i < 200; ++i) {
      const double alpha = -40.0 + 0.4 * i;
      const double beta =
          std::atan(std::tan(35.0 * M_PI / 180) * std::sin((alpha + 10) * M_PI / 180)) * 180 /
              M_PI +
          0.02;
      f << "A/rep," << 0.1 * i << ',' << beta << ',' << alpha << '\n';
      g << (i % 2 == 0 ? "A/rep," : "B/rep,") << 0.1 * i << ',' << beta << ',' << alpha << '\n';
    }
  }
  Child serve(ServeArgs("service"), dir_ + "/serve.out", dir_ + "/serve.err");
  ASSERT_TRUE(WaitServing()) << serve.Stderr();
  Child bad(Join({kExe, "replay", "--input", mixed, "--domain", std::to_string(domain_),
                  "--as-fast-as-possible"},
                 SecurityArgs("sensor_A")),
            dir_ + "/bad.out", dir_ + "/bad.err");
  EXPECT_EQ(bad.Wait(seconds(30)).value_or(-1), 2) << bad.Stderr();
  EXPECT_NE(bad.Stderr().find("channel B/rep belongs to sensor B"), std::string::npos)
      << bad.Stderr();
  Child replay(Join({kExe, "replay", "--input", csv, "--domain", std::to_string(domain_),
                     "--as-fast-as-possible", "--wait-match-s", "15"},
                    SecurityArgs("sensor_A")),
               dir_ + "/replay.out", dir_ + "/replay.err");
  EXPECT_EQ(replay.Wait(seconds(40)).value_or(-1), 0) << replay.Stderr();
  EXPECT_TRUE(testing::WaitUntil(
      [&] { return testing::MetricValue(Metrics(), "goniobias_samples_accepted_total") >= 200; },
      seconds(20)))
      << Metrics() << serve.Stderr();
  const std::string m = Metrics();
  EXPECT_EQ(testing::MetricValue(m, "goniobias_samples_accepted_total"), 200) << m;
  EXPECT_EQ(Rejected(m, "sensor_not_permitted"), 0) << m;
  Stop(serve);
}

TEST_F(Security, UnauthenticatedParticipantNeitherReceivesEstimatesNorGetsSamplesAccepted) {
  Child serve(ServeArgs("service"), dir_ + "/serve.out", dir_ + "/serve.err");
  ASSERT_TRUE(WaitServing()) << serve.Stderr();
  // A permitted sensor keeps the service estimating, so that there is something to leak.
  Child a(Join(SimulateArgs("A/", 1, 6), SecurityArgs("sensor_A")), dir_ + "/a.out",
          dir_ + "/a.err");
  Child plain_monitor(MonitorArgs(8), dir_ + "/mon.out", dir_ + "/mon.err");
  Child plain_sensor(SimulateArgs("A/x", 1, 3, 4), dir_ + "/plain.out", dir_ + "/plain.err");
  EXPECT_EQ(plain_sensor.Wait(seconds(30)).value_or(-1), 0) << plain_sensor.Stderr();
  EXPECT_NE(plain_sensor.Stderr().find("no subscriber matched"), std::string::npos)
      << plain_sensor.Stderr();
  EXPECT_EQ(plain_monitor.Wait(seconds(30)).value_or(-1), 0) << plain_monitor.Stderr();
  EXPECT_EQ(a.Wait(seconds(30)).value_or(-1), 0) << a.Stderr();
  EXPECT_EQ(Estimates(plain_monitor.Stdout(), ""), 0) << plain_monitor.Stdout();
  const std::string m = Metrics();
  EXPECT_GE(testing::MetricValue(m, "goniobias_dds_participants_unauthorized_total"), 1) << m;
  // Only the permitted sensor's channel exists: nothing of the plain sensor ("A/x...") arrived.
  EXPECT_EQ(testing::MetricValue(m, "goniobias_channels_active"), 1) << m;
  EXPECT_GT(testing::MetricValue(m, "goniobias_estimates_published_total"), 0) << m;
  Stop(serve);
  EXPECT_NE(serve.Stderr().find("(reason: not_authenticated"), std::string::npos) << serve.Stderr();
}

TEST_F(Security, SensorACannotInjectSensorBsChannels) {
  Child serve(ServeArgs("service"), dir_ + "/serve.out", dir_ + "/serve.err");
  ASSERT_TRUE(WaitServing()) << serve.Stderr();
  // Sensor A's identity, in its own partition, sending channels of sensor B: refused per sample.
  Child a(Join(Join(SimulateArgs("B/", 2, 2), {"--sensor-id", "A"}), SecurityArgs("sensor_A")),
          dir_ + "/a.out", dir_ + "/a.err");
  EXPECT_EQ(a.Wait(seconds(40)).value_or(-1), 0) << a.Stderr();
  const std::string m = Metrics();
  EXPECT_EQ(testing::MetricValue(m, "goniobias_channels_active"), 0) << m;
  // Received and refused, before any channel state: the identity counts them as received.
  EXPECT_GT(Rejected(m, "sensor_not_permitted"), 100) << m;
  EXPECT_EQ(testing::MetricValue(m, "goniobias_samples_received_total"),
            Rejected(m, "sensor_not_permitted"))
      << m;
  EXPECT_EQ(testing::MetricValue(m, "goniobias_samples_accepted_total"), 0) << m;
  // Sensor A's identity claiming sensor B's partition: its writer is refused by access control.
  Child claim(Join(Join(SimulateArgs("B/", 1, 1), {"--sensor-id", "B"}), SecurityArgs("sensor_A")),
              dir_ + "/claim.out", dir_ + "/claim.err");
  EXPECT_NE(claim.Wait(seconds(30)).value_or(0), 0) << claim.Stderr();
  EXPECT_NE(claim.Stderr().find("cannot create writer"), std::string::npos) << claim.Stderr();
  Stop(serve);
  const std::string log = serve.Stderr();
  EXPECT_NE(log.find("reason: sensor_not_permitted"), std::string::npos) << log;
  EXPECT_NE(log.find("channel 'B/"), std::string::npos) << log;
}

TEST_F(Security, ConsumerIdentityCannotPublishEstimates) {
  Child monitor(Join(MonitorArgs(6), SecurityArgs("consumer")), dir_ + "/mon.out",
                dir_ + "/mon.err");
  // A consumer's identity as the service: the estimate writers are refused at creation.
  Child fake(Join({kExe, "serve", "--domain", std::to_string(domain_), "--workers", "1",
                   "--max-runtime-s", "5"},
                  SecurityArgs("consumer")),
             dir_ + "/fake.out", dir_ + "/fake.err");
  EXPECT_EQ(fake.Wait(seconds(30)).value_or(0), 1) << fake.Stderr();
  EXPECT_NE(fake.Stderr().find("cannot create writer BiasEstimates"), std::string::npos)
      << fake.Stderr();
  // A sensor's identity as the service: the same.
  Child fake_sensor(Join({kExe, "serve", "--domain", std::to_string(domain_), "--workers", "1",
                          "--max-runtime-s", "5"},
                         SecurityArgs("sensor_A")),
                    dir_ + "/fake_a.out", dir_ + "/fake_a.err");
  EXPECT_EQ(fake_sensor.Wait(seconds(30)).value_or(0), 1) << fake_sensor.Stderr();
  EXPECT_EQ(monitor.Wait(seconds(30)).value_or(-1), 0) << monitor.Stderr();
  EXPECT_EQ(Estimates(monitor.Stdout(), ""), 0) << monitor.Stdout();
}

TEST_F(Security, ExpiredOrForeignCaCertificateIsRefused) {
  Child serve(ServeArgs("service"), dir_ + "/serve.out", dir_ + "/serve.err");
  ASSERT_TRUE(WaitServing()) << serve.Stderr();
  // Issued by another CA (and trusting that CA itself): the service refuses the handshake.
  Child foreign(Join(SimulateArgs("A/", 1, 2, 5), SecurityArgs("sensor_A_foreign", "foreign_ca")),
                dir_ + "/foreign.out", dir_ + "/foreign.err");
  EXPECT_EQ(foreign.Wait(seconds(30)).value_or(-1), 0) << foreign.Stderr();
  EXPECT_NE(foreign.Stderr().find("no subscriber matched"), std::string::npos) << foreign.Stderr();
  EXPECT_TRUE(testing::WaitUntil(
      [&] {
        return testing::MetricValue(Metrics(), "goniobias_dds_participants_unauthorized_total") >=
               1;
      },
      seconds(10)))
      << Metrics();
  // Expired: Fast DDS refuses to create a participant with it at all.
  Child expired(Join(SimulateArgs("A/", 1, 2), SecurityArgs("sensor_A_expired")),
                dir_ + "/expired.out", dir_ + "/expired.err");
  EXPECT_NE(expired.Wait(seconds(30)).value_or(0), 0) << expired.Stderr();
  EXPECT_NE(expired.Stderr().find("cannot create participant"), std::string::npos)
      << expired.Stderr();
  const std::string m = Metrics();
  EXPECT_EQ(testing::MetricValue(m, "goniobias_samples_received_total"), 0) << m;
  Stop(serve);
  EXPECT_NE(serve.Stderr().find("security refused participant"), std::string::npos)
      << serve.Stderr();
}

}  // namespace
}  // namespace goniobias::service
