// Replaying a recording: the measurements and sensor samples of a lockstep run, played into a
// fresh `sa` node with the recorded gain row, make it compute the recorded commands bit for
// bit. And bad input to `dofc bag`/`dofc record`/the scenario: one clear line, exit 2.
#include <random>

#include "recording_fixture.hpp"

namespace dofc::testing {
namespace {

// A domain and partition of this test alone (ctest -j runs many at once).
std::pair<std::string, std::string> UniqueRun() {
  std::random_device rd;
  const unsigned v = rd();
  return {std::to_string(1 + v % 200), "dofc-replay-" + std::to_string(getpid()) + "-" +
                                           std::to_string(v)};
}

// force by step for `station`, from `bag export --topic dofc/command`.
std::map<int64_t, std::string> Forces(const std::vector<std::vector<std::string>>& rows,
                                      int station) {
  auto col = Columns(rows.at(0));
  std::map<int64_t, std::string> f;
  for (size_t k = 1; k < rows.size(); ++k) {
    if (std::stoi(rows[k][col["station"]]) != station) continue;
    f[std::stoll(rows[k][col["step"]])] = rows[k][col["force_N"]];
  }
  return f;
}

TEST_F(RecordingTest, ReplayedMeasurementsReproduceTheRecordedCommandsExactly) {
  const ScopedRunKey run_key;  // the nodes started here are one plain run
  const fs::path out = Dir("run");
  const auto r = RunDofc({"testbed", "run", Scenario("", 3), "--out", out.string()},
                         std::chrono::seconds(240));
  ASSERT_EQ(r.exit_code, 0) << r;
  const std::string bag = (out / "recording.mcap").string();

  // A fresh pair for station 2 and a recorder of its commands, on a domain of their own.
  const auto [domain, partition] = UniqueRun();
  const fs::path replay = Dir("replay.mcap");
  Background recorder({"record", "--domain", domain, "--partition", partition, "--topics",
                       "dofc/command", "--out", replay.string(), "--expect-pairs", "1",
                       "--max-duration", "120"},
                      Dir("recorder.log").string());
  Background sa({"sa", "--domain", domain, "--partition", partition, "--station", "2",
                 "--mode", "lockstep", "--peer-deadline", "2", "--out", Dir("").string()},
                Dir("sa.log").string());
  ASSERT_TRUE(WaitFor([&] { return Slurp(Dir("recorder.log")).find("ready (matched)") !=
                                   std::string::npos; },
                      std::chrono::seconds(60)))
      << Slurp(Dir("recorder.log"));
  // Gain row, sensor samples, everyone's measurements and the statuses (the plant's DONE ends
  // the pair and the recorder), in lockstep: step k+1 only after the pair's command of step k,
  // as the plant did, so the machine's load cannot reorder anything.
  const auto play = RunDofc({"bag", "play", bag, "--domain", domain, "--partition", partition,
                             "--topics", "dofc/gain,dofc/sensor,dofc/measurement,dofc/status",
                             "--lockstep", "--wait-readers", "30"},
                            std::chrono::seconds(180));
  ASSERT_EQ(play.exit_code, 0) << play;
  EXPECT_EQ(sa.Wait(std::chrono::seconds(30)), 0) << Slurp(Dir("sa.log"));
  EXPECT_EQ(recorder.Wait(std::chrono::seconds(30)), 0) << Slurp(Dir("recorder.log"));

  const auto a = RunDofc({"bag", "export", bag, "--topic", "dofc/command"});
  const auto b = RunDofc({"bag", "export", replay.string(), "--topic", "dofc/command"});
  ASSERT_EQ(a.exit_code, 0) << a;
  ASSERT_EQ(b.exit_code, 0) << b;
  const auto recorded = Forces(Csv(a.out), 2);
  const auto replayed = Forces(Csv(b.out), 2);
  ASSERT_EQ(recorded.size(), 300u);
  ASSERT_EQ(replayed.size(), recorded.size()) << Slurp(Dir("sa.log"));
  size_t same = 0;
  for (const auto& [step, force] : recorded) {
    const auto it = replayed.find(step);
    ASSERT_NE(it, replayed.end()) << "no replayed command for step " << step;
    // Shortest round-trip decimal text: equal strings are equal doubles, bit for bit.
    EXPECT_EQ(it->second, force) << "step " << step;
    same += it->second == force;
  }
  EXPECT_EQ(same, recorded.size());
}

TEST_F(RecordingTest, BadInputIsRefusedWithFileOffsetAndWhatToDo) {
  // Missing file.
  auto r = RunDofc({"bag", "info", Dir("nope.mcap").string()});
  EXPECT_EQ(r.exit_code, 2) << r;
  EXPECT_THAT(r.err, AllOf(HasSubstr(Dir("nope.mcap").string()), HasSubstr("No such file")));
  // Not MCAP.
  std::ofstream(Dir("t.csv")) << "step,time\n0,0\n";
  r = RunDofc({"bag", "export", Dir("t.csv").string(), "--topic", "dofc/sensor"});
  EXPECT_EQ(r.exit_code, 2) << r;
  EXPECT_THAT(r.err, AllOf(HasSubstr("t.csv: offset 0"), HasSubstr("not an MCAP file")));
  // A recording with one flipped byte inside its only chunk: the CRC names file and offset.
  const fs::path out = Dir("run");
  // One chunk: closed by size only (chunk_ms one hour), not every 250 ms.
  ASSERT_EQ(RunDofc({"testbed", "run",
                     Scenario("recording { compression: \"none\" chunk_ms: 3600000 }", 1),
                     "--out", out.string()},
                    std::chrono::seconds(240))
                .exit_code,
            0);
  const json info = json::parse(RunDofc({"bag", "info", (out / "recording.mcap").string(),
                                         "--json"}).out);
  EXPECT_EQ(info["chunks"], 1);
  std::string bytes = Slurp(out / "recording.mcap");
  const size_t at = bytes.size() / 2;  // inside the chunk (the summary is far smaller)
  bytes[at] = static_cast<char>(bytes[at] ^ 0x10);
  std::ofstream(Dir("bad.mcap"), std::ios::binary) << bytes;
  r = RunDofc({"bag", "export", Dir("bad.mcap").string(), "--topic", "dofc/plant_state"});
  EXPECT_EQ(r.exit_code, 2) << r;
  EXPECT_THAT(r.err, AllOf(HasSubstr("bad.mcap: offset"), HasSubstr("CRC mismatch"),
                           HasSubstr("bag recover")));
  // Unknown topic: the file's topics are listed.
  r = RunDofc({"bag", "export", (out / "recording.mcap").string(), "--topic", "dofc/nope"});
  EXPECT_EQ(r.exit_code, 2) << r;
  EXPECT_THAT(r.err, AllOf(HasSubstr("no topic 'dofc/nope'"), HasSubstr("dofc/plant_state")));
  r = RunDofc({"record", "--domain", "7", "--topics", "dofc/nope", "--out",
               Dir("x.mcap").string()});
  EXPECT_EQ(r.exit_code, 2) << r;
  EXPECT_THAT(r.err, HasSubstr("unknown topic 'dofc/nope'"));
  // A bad recording section is refused with file:line before any process starts.
  r = RunDofc({"testbed", "run", Scenario("recording {\n  encoding: \"json\"\n}", 1), "--out",
               Dir("never").string()});
  EXPECT_EQ(r.exit_code, 2) << r;
  EXPECT_THAT(r.err, AllOf(HasSubstr("scenario.pbtxt:8"), HasSubstr("recording.encoding")));
  EXPECT_FALSE(fs::exists(Dir("never") / "nodes.json"));
}

}  // namespace
}  // namespace dofc::testing
