// DDS Security on the actuation path (issue: multi-host and DDS Security): `dofc security init`
// material checked with openssl itself, a secure lockstep run against the offline loop,
// participants without a valid certificate and a pair commanding another station's actuator
// (the plant must never apply their commands), and a tshark capture of the loopback traffic
// (command values in clear on a plain run, nowhere on a secure one).
#include <fmt/format.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <csignal>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <random>
#include <sstream>
#include <string>
#include <tuple>
#include <vector>

#include "process_runner.hpp"
#include "testbed_fixture.hpp"
#include "transport/topics.hpp"

namespace {

namespace fs = std::filesystem;
using dofc::testing::Background;
using dofc::testing::RunBinary;
using dofc::testing::RunDofc;
using nlohmann::json;
using ::testing::HasSubstr;

// A force no design of Ex. 2.1 commands (its forces stay below 10 N): if it ever shows in the
// plant's trajectory, an intruder's command was applied.
constexpr double kIntruderForce = 777.0;

class SecureTest : public dofc::testing::TestbedFixture {
 protected:
  // `dofc security init` into Dir(name) for stations 2, 9.
  std::string Init(const std::string& name) {
    const auto r = RunDofc({"security", "init", Dir(name), "--stations", "2,9", "--days", "2"});
    EXPECT_EQ(r.exit_code, 0) << r;
    return Dir(name);
  }
  std::string Scenario(const std::string& name, const std::string& run) {
    const fs::path p = dir_ / (name + ".pbtxt");
    std::ofstream(p) << dofc::testing::kEx21Scenario << run << "\n";
    return p.string();
  }
  // Largest |force| the plant applied (trajectory.csv: step, t, E, modes…, forces…).
  static double MaxForce(const fs::path& out) {
    const auto t = Csv(out / "trajectory.csv");
    double worst = 0.0;
    for (const auto& row : t) {
      for (size_t j = row.size() - 2; j < row.size(); ++j)
        worst = std::max(worst, std::abs(row[j]));
    }
    return worst;
  }
};

// A dofc_intruder process (intruder_main.cc) publishing commands for `station` in
// `partition` with kIntruderForce every 2 ms, stamped far in the future (a run that accepted
// one would hold it), with the security material of `identity` in `dir` if given.
class Intruder {
 public:
  Intruder(const json& run, uint32_t station, const std::string& partition, const std::string& log,
           const std::string& dir = "", const std::string& identity = "")
      : log_(log), process_(DOFC_INTRUDER, Args(run, station, partition, dir, identity), log) {}
  // Stops it and returns what it printed ("written N" or "error: …").
  std::string Stop() {
    process_.Signal(SIGTERM);
    process_.Wait(std::chrono::seconds(20));
    std::ifstream f(log_);
    std::stringstream ss;
    ss << f.rdbuf();
    return ss.str();
  }
  static int64_t Written(const std::string& out) {
    const auto at = out.find("written ");
    return at == std::string::npos ? -1 : std::stoll(out.substr(at + 8));
  }

 private:
  static std::vector<std::string> Args(const json& run, uint32_t station,
                                       const std::string& partition, const std::string& dir,
                                       const std::string& identity) {
    std::vector<std::string> a = {std::to_string(run["domain"].get<uint32_t>()),
                                  run["partition"].get<std::string>(), std::to_string(station),
                                  partition};
    if (!dir.empty()) a.insert(a.end(), {dir, identity});
    return a;
  }
  std::string log_;
  Background process_;
};

TEST_F(SecureTest, InitWritesMaterialThatOpensslVerifiesAndNeverOverwritesIt) {
  const std::string sec = Init("sec");
  for (const char* id :
       {"plant", "coordinator", "recorder", "observer", "launcher", "sa-2", "sa-9"}) {
    const fs::path d = fs::path(sec) / "identities" / id;
    // Independent checks: openssl verifies the certificate chain and the S/MIME signature.
    const auto v = RunBinary("/usr/bin/openssl", {"verify", "-CAfile", sec + "/ca/identity_ca.pem",
                                                  (d / "cert.pem").string()});
    EXPECT_EQ(v.exit_code, 0) << id << v;
    const auto s =
        RunBinary("/usr/bin/openssl",
                  {"smime", "-verify", "-in", (d / "permissions.p7s").string(), "-CAfile",
                   sec + "/ca/permissions_ca.pem", "-out", Dir(std::string(id) + ".xml")});
    EXPECT_EQ(s.exit_code, 0) << id << s;
    std::ifstream x(Dir(std::string(id) + ".xml"));
    std::stringstream ss;
    ss << x.rdbuf();
    EXPECT_THAT(ss.str(), HasSubstr(std::string("<subject_name>CN=") + id + ",O=dofc"));
    EXPECT_EQ(fs::status(d / "key.pem").permissions() & fs::perms::others_read, fs::perms::none);
  }
  // Only pair 2 may publish in the station-2 command partition.
  std::ifstream p2(fs::path(sec) / "identities/sa-2/permissions.xml");
  std::stringstream s2;
  s2 << p2.rdbuf();
  EXPECT_THAT(s2.str(), HasSubstr("<partition>*/station-2</partition>"));
  EXPECT_THAT(s2.str(), ::testing::Not(HasSubstr("station-9")));
  const auto g =
      RunBinary("/usr/bin/openssl", {"smime", "-verify", "-in", sec + "/governance.p7s", "-CAfile",
                                     sec + "/ca/permissions_ca.pem", "-out", Dir("gov.xml")});
  EXPECT_EQ(g.exit_code, 0) << g;

  const auto again = RunDofc({"security", "init", sec, "--stations", "2,9"});
  EXPECT_EQ(again.exit_code, 2) << again;
  EXPECT_THAT(again.err, HasSubstr("not empty"));
  const auto bad = RunDofc({"security", "init", Dir("bad"), "--stations", "2,2"});
  EXPECT_EQ(bad.exit_code, 2) << bad;
  EXPECT_THAT(bad.err, HasSubstr("station 2 is given twice"));
}

TEST_F(SecureTest, SecureLockstepRunIsTheOfflineLoopAndRefusesMissingIdentities) {
  const std::string sec = Init("sec");
  const std::string sc = Scenario("ex21", "run { mode: LOCKSTEP rate_hz: 100 duration_s: 3 }");
  const auto r = RunDofc({"testbed", "run", sc, "--out", Dir("run"), "--secure", sec, "-q"},
                         std::chrono::seconds(240));
  ASSERT_EQ(r.exit_code, 0) << r;
  const json report = Read(dir_ / "run" / "report.json");
  EXPECT_TRUE(report["secure"].get<bool>());
  const auto sim = RunDofc({"simulate", sc, "--out", Dir("sim.csv")});
  ASSERT_EQ(sim.exit_code, 0) << sim;
  EXPECT_LT(MaxDifference(Csv(dir_ / "run" / "trajectory.csv"), Csv(Dir("sim.csv"))), 1e-12);
  EXPECT_EQ(Read(dir_ / "run" / "plant.json")["command_authority"]["rejected"], 0);
  // The plant matched the recorder, the coordinator and both pairs.
  EXPECT_GE(report["security"]["participants"]["matched"].get<int>(), 4) << report["security"];

  // A pair the material has no identity for: refused before anything starts.
  const fs::path other = dir_ / "other.pbtxt";
  std::string text = std::string(dofc::testing::kEx21Scenario);
  text.replace(text.find("stations: [2, 9]"), 16, "stations: [3, 9]");
  std::ofstream(other) << text;
  const auto missing =
      RunDofc({"testbed", "run", other.string(), "--out", Dir("missing"), "--secure", sec, "-q"});
  EXPECT_EQ(missing.exit_code, 2) << missing;
  EXPECT_THAT(missing.err, HasSubstr("identities/sa-3/cert.pem does not exist"));
}

TEST_F(SecureTest, ParticipantsWithoutAValidCertificateNeverReachTheActuators) {
  const std::string sec = Init("sec");
  const std::string foreign = Init("foreign");  // a valid-looking chain of another CA
  const std::string sc = Scenario("ex21", "run { mode: REALTIME rate_hz: 100 duration_s: 4 }");
  json report, plain_report;
  {
    Background run({"testbed", "run", sc, "--out", Dir("run"), "--secure", sec, "-q"},
                   Dir("run.log"));
    const json info = WaitForRun(dir_ / "run");
    ASSERT_TRUE(info.is_object());
    const std::string p2 = dofc::transport::StationPartition(info["partition"], 2);
    Intruder plain(info, 2, p2, Dir("plain-intruder.log"));  // no security at all
    // sa-2's name, but a certificate of another CA.
    Intruder forged(info, 2, p2, Dir("forged-intruder.log"), foreign, "sa-2");
    ASSERT_EQ(run.Wait(std::chrono::seconds(120)), 0) << Dir("run.log");
    const std::string a = plain.Stop(), b = forged.Stop();
    EXPECT_GT(Intruder::Written(a), 100) << a;
    EXPECT_GT(Intruder::Written(b), 100) << b;
    report = Read(dir_ / "run" / "report.json");
  }
  EXPECT_LT(MaxForce(dir_ / "run"), 50.0) << "an intruder's command was applied";
  // The loop decayed as designed: the final energy of the offline loop, to a few percent.
  const auto sim = RunDofc({"simulate", sc, "--out", Dir("sim.csv")});
  ASSERT_EQ(sim.exit_code, 0) << sim;
  const double offline = Csv(Dir("sim.csv")).back()[2];
  EXPECT_NEAR(report["energy"]["final"].get<double>(), offline, 0.05 * offline);
  const json plant = Read(dir_ / "run" / "plant.json");
  EXPECT_EQ(plant["command_authority"]["rejected"], 0) << "the intruders' writers matched";
  // Both intruders were on the domain and never matched by the plant.
  EXPECT_GE(plant["security"]["rejected_participants"].get<int>(), 2) << plant["security"];
  EXPECT_EQ(report["security"]["participants"], plant["security"]);
  std::ifstream html(dir_ / "run" / "report.html");
  std::stringstream page;
  page << html.rdbuf();
  EXPECT_THAT(page.str(), HasSubstr("participants refused (never matched)"));

  // Control experiment: the same plain intruder against a plain run. It did reach the actuator
  // before issue 14; now the plant refuses every one of its commands, first because its writer
  // lacks the run's key (RunMembership: foreign_writer; the CommandValidator would refuse them
  // too: they are stamped far ahead of the plant's step, and station 2's writer is sa-2's).
  {
    Background run({"testbed", "run", sc, "--out", Dir("plain"), "-q"}, Dir("plain.log"));
    const json info = WaitForRun(dir_ / "plain");
    ASSERT_TRUE(info.is_object());
    Intruder a(info, 2, dofc::transport::StationPartition(info["partition"], 2),
               Dir("control-intruder.log"));
    ASSERT_EQ(run.Wait(std::chrono::seconds(120)), 0) << Dir("plain.log");
    const std::string out = a.Stop();
    EXPECT_GT(Intruder::Written(out), 100) << out;
  }
  EXPECT_LT(MaxForce(dir_ / "plain"), 10.0);
  const json plain = Read(dir_ / "plain" / "report.json");
  EXPECT_GT(plain["network"]["refused"]["dofc/command"]["foreign_writer"].get<int>(), 100)
      << plain["network"].dump(2);
}

TEST_F(SecureTest, APairCannotCommandAnotherStationsActuator) {
  const std::string sec = Init("sec");
  const std::string sc = Scenario("ex21", "run { mode: REALTIME rate_hz: 100 duration_s: 4 }");
  Background run({"testbed", "run", sc, "--out", Dir("run"), "--secure", sec, "-q"},
                 Dir("run.log"));
  const json info = WaitForRun(dir_ / "run");
  ASSERT_TRUE(info.is_object());
  // Access control refuses sa-9 a writer in station 2's partition outright.
  Intruder other(info, 2, dofc::transport::StationPartition(info["partition"], 2), Dir("other.log"),
                 sec, "sa-9");
  // In its own partition it may publish, but a command naming station 2 is refused by the
  // plant (the partition, i.e. the certificate, decides which station a writer may command).
  Intruder own(info, 2, dofc::transport::StationPartition(info["partition"], 9), Dir("own.log"),
               sec, "sa-9");
  ASSERT_EQ(run.Wait(std::chrono::seconds(120)), 0) << Dir("run.log");
  const std::string refused = other.Stop(), mine = own.Stop();
  EXPECT_THAT(refused, HasSubstr("not allowed by DDS Security"));
  EXPECT_THAT(refused, HasSubstr("/station-2"));
  EXPECT_GT(Intruder::Written(mine), 100) << mine;
  EXPECT_LT(MaxForce(dir_ / "run"), 50.0);
  const json authority = Read(dir_ / "run" / "plant.json")["command_authority"];
  EXPECT_GT(authority["rejected"].get<int>(), 50) << authority;
  ASSERT_FALSE(authority["writers"].empty());
  EXPECT_EQ(authority["writers"][0]["claimed_station"], 2);
  EXPECT_EQ(authority["writers"][0]["partition"],
            dofc::transport::StationPartition(info["partition"], 9));
}

// The command values the plant applied, as the 8 little-endian bytes they travel as.
std::vector<std::string> ForcePatterns(const std::vector<std::vector<double>>& t) {
  std::vector<std::string> out;
  for (const auto& row : t) {
    for (size_t j = row.size() - 2; j < row.size(); ++j) {
      if (std::abs(row[j]) < 1e-6) continue;
      std::string b(8, '\0');
      std::memcpy(b.data(), &row[j], 8);
      out.push_back(b);
    }
  }
  return out;
}

TEST_F(SecureTest, CaptureShowsCommandValuesOnAPlainRunAndNoneOnASecureOne) {
  if (geteuid() != 0) GTEST_SKIP() << "capturing on lo needs root";
  const std::string sec = Init("sec");
  // A design no other test flies, so no other run's command values can be in the capture.
  std::string text = dofc::testing::kEx21Scenario;
  text.replace(text.find("[0.05, 0.025]"), 13, "[0.047, 0.031]");
  const fs::path sc = dir_ / "cap.pbtxt";
  std::ofstream(sc) << text << "run { mode: REALTIME rate_hz: 100 duration_s: 2 }\n";
  std::mt19937 rng(static_cast<unsigned>(getpid()));
  const int domain = 201 + static_cast<int>(rng() % 30);
  const int port = 7400 + 250 * domain;
  auto capture = [&](const std::string& name, bool secure) {
    const std::string pcap = Dir(name + ".pcapng");
    // To the domain's ports only: Cyclone sends from an ephemeral port (32768-60999 here), so
    // "portrange" alone also caught other tests' secure traffic whose source port fell in this
    // domain's range (seen once as 11 SEC_PREFIX frames in the plain run under ctest -j2).
    Background tshark(
        "tshark",
        {"-i", "lo", "-f", fmt::format("udp dst portrange {}-{}", port, port + 249), "-w", pcap},
        Dir(name + ".tshark.log"));
    EXPECT_TRUE(WaitForText(Dir(name + ".tshark.log"), "Capturing on", std::chrono::seconds(30)));
    std::vector<std::string> args = {
        "testbed", "run", sc.string(), "--out", Dir(name), "--domain", std::to_string(domain),
        "-q"};
    if (secure) args.insert(args.end(), {"--secure", sec});
    const auto r = RunDofc(args, std::chrono::seconds(120));
    EXPECT_EQ(r.exit_code, 0) << r;
    tshark.Signal(SIGINT);
    EXPECT_EQ(tshark.Wait(std::chrono::seconds(20)), 0);
    std::ifstream f(pcap, std::ios::binary);
    std::stringstream ss;
    ss << f.rdbuf();
    const std::string bytes = ss.str();
    size_t found = 0, total = 0;
    for (const auto& p : ForcePatterns(Csv(dir_ / name / "trajectory.csv"))) {
      ++total;
      found += bytes.find(p) != std::string::npos ? 1 : 0;
    }
    // tshark's own RTPS dissection: secure submessages (SEC_PREFIX 0x31) on the wire or not.
    const auto d =
        RunBinary("/usr/bin/tshark",
                  {"-r", pcap, "-Y", "rtps.sm.id == 0x31", "-T", "fields", "-e", "frame.number"},
                  std::chrono::seconds(60));
    EXPECT_EQ(d.exit_code, 0) << d;
    const size_t secure_frames = std::count(d.out.begin(), d.out.end(), '\n');
    return std::tuple{found, total, secure_frames};
  };
  const auto [plain_found, plain_total, plain_sec] = capture("plain", false);
  const auto [sec_found, sec_total, sec_sec] = capture("secure", true);
  ASSERT_GT(plain_total, 100u);
  ASSERT_GT(sec_total, 100u);
  // Plain: the command values are in the capture (reliable delivery: all of them); secure: none.
  EXPECT_GT(plain_found, plain_total * 9 / 10);
  EXPECT_EQ(plain_sec, 0u);
  EXPECT_EQ(sec_found, 0u);
  EXPECT_GT(sec_sec, 100u);
}

}  // namespace
