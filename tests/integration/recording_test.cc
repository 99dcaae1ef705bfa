// Testbed recordings end to end: `dofc testbed run` records every topic (nodes/recorder); the
// file is checked by an independent reader (tests/js/check_recording.js: @mcap/core +
// protobufjs), against the nodes' own outputs (plant.json, sa-*.json, trajectory.csv,
// report.json). SIGKILL of the recorder and of the launcher: recording_crash_test.cc.
#include "recording_fixture.hpp"

namespace dofc::testing {
namespace {

TEST_F(RecordingTest, LockstepRecordingIsCompleteAndReadableByTheMcapJsLibrary) {
  const fs::path out = Dir("run");
  const auto r = RunDofc({"testbed", "run", Scenario("recording { compression: \"lz4\" }", 5),
                          "--out", out.string()},
                         std::chrono::seconds(240));
  ASSERT_EQ(r.exit_code, 0) << r;
  const json report = Read(out / "report.json");
  ASSERT_TRUE(report.contains("recording")) << report.dump(2);
  const json& rec = report["recording"];
  EXPECT_EQ(rec["file"], (out / "recording.mcap").string());
  // Loss figures: all zero for a fault-free reliable run ...
  EXPECT_EQ(rec["totals"]["lost_in_dds"], 0) << rec.dump(2);
  EXPECT_EQ(rec["totals"]["dropped_by_recorder"], 0);
  EXPECT_EQ(rec["totals"]["injected"], 0);
  EXPECT_EQ(rec["totals"]["step_gaps"], 0);
  // ... and the counts equal what the publishers say they sent.
  const json plant = Read(out / "plant.json");
  const int64_t steps = plant["steps"];
  ASSERT_EQ(steps, 500);
  int64_t commands = 0;
  for (int s : {2, 9}) commands += Read(out / SaJson(s))["commands"].get<int64_t>();
  EXPECT_EQ(rec["topics"]["dofc/sensor"]["messages"], 2 * steps);
  EXPECT_EQ(rec["topics"]["dofc/measurement"]["messages"], 2 * steps);
  EXPECT_EQ(rec["topics"]["dofc/command"]["messages"], commands);
  EXPECT_EQ(rec["topics"]["dofc/plant_state"]["messages"], steps + 1);
  EXPECT_EQ(rec["topics"]["dofc/gain"]["messages"], 2);

  // The independent reader: schemas, counts and every value against trajectory.csv.
  const RunResult js = Node({out.string()});
  EXPECT_EQ(js.exit_code, 0) << js;
  EXPECT_THAT(js.out, HasSubstr("\"dofc/plant_state\":501"));

  // bag info agrees and names the compression.
  const auto info = RunDofc({"bag", "info", (out / "recording.mcap").string(), "--json"});
  ASSERT_EQ(info.exit_code, 0) << info;
  const json ij = json::parse(info.out);
  EXPECT_TRUE(ij["complete"].get<bool>());
  EXPECT_EQ(ij["compression"], json::array({"lz4"}));
  EXPECT_EQ(ij["channels"].size(), 6u);
  EXPECT_EQ(ij["losses"]["dofc/sensor"]["lost_in_dds"], 0);
  EXPECT_LE(ij["start_time_ns"].get<uint64_t>(), ij["end_time_ns"].get<uint64_t>());

  // The energy curve recomputed from the exported modal state matches the plant's and the
  // report's: E = sum(w_i^2 x_i^2 + v_i^2), w_i = 2 sqrt(k/m) sin(i pi / (2 (N + 1))) for the
  // fixed-fixed chain (closed form, independent of the design engine).
  const auto ex = RunDofc({"bag", "export", (out / "recording.mcap").string(), "--topic",
                           "dofc/plant_state", "--csv"});
  ASSERT_EQ(ex.exit_code, 0) << ex;
  const auto rows = Csv(ex.out);
  ASSERT_EQ(rows.size(), static_cast<size_t>(steps + 2));  // header + steps + 1
  auto col = Columns(rows[0]);
  ASSERT_TRUE(col.count("modal_displacement_m_sqrt_kg[9]") &&
              col.count("modal_velocity_m_sqrt_kg_per_s[9]") && col.count("force_N[1]") &&
              col.count("energy_J"))
      << ex.out.substr(0, 400);
  double worst = 0.0;
  for (size_t k = 1; k < rows.size(); ++k) {
    double e = 0.0;
    for (int i = 0; i < 10; ++i) {
      const double w = 2.0 * std::sqrt(10.0) * std::sin((i + 1) * M_PI / 22.0);
      const double x = std::stod(rows[k][col[Indexed("modal_displacement_m_sqrt_kg", i)]]);
      const double v = std::stod(rows[k][col[Indexed("modal_velocity_m_sqrt_kg_per_s", i)]]);
      e += w * w * x * x + v * v;
    }
    const double recorded = std::stod(rows[k][col["energy_J"]]);
    worst = std::max(worst, std::abs(e - recorded) / recorded);
    EXPECT_EQ(std::stoll(rows[k][col["step"]]), static_cast<long long>(k - 1));
  }
  EXPECT_LT(worst, 1e-12);
  EXPECT_EQ(std::stod(rows[1][col["energy_J"]]), report["energy"]["initial"].get<double>());
  EXPECT_EQ(std::stod(rows.back()[col["energy_J"]]), report["energy"]["final"].get<double>());

  // The plant's live figures are typed fields of its status (NodeStatus.progress), flattened
  // into CSV columns, empty in its start status.
  const auto st = RunDofc(
      {"bag", "export", (out / "recording.mcap").string(), "--topic", "dofc/status", "--csv"});
  ASSERT_EQ(st.exit_code, 0) << st;
  const auto srows = Csv(st.out);
  auto scol = Columns(srows[0]);
  ASSERT_TRUE(scol.count("progress.steps") && scol.count("progress.energy_J") &&
              scol.count("progress.latency_p50_us") && scol.count("progress.late"))
      << st.out.substr(0, 400);
  int live = 0;
  for (size_t k = 1; k < srows.size(); ++k) {
    // (Only the plant's rows: another node's detail may hold a quoted comma, which Csv splits.)
    if (srows[k][scol["name"]] != "plant" || srows[k][scol["state"]] != "NODE_RUNNING") continue;
    ASSERT_EQ(srows[k].size(), srows[0].size()) << "row " << k;
    if (srows[k][scol["progress.steps"]].empty()) continue;  // the loop's start status
    ++live;
    EXPECT_EQ(std::stoll(srows[k][scol["progress.steps"]]), steps);
    EXPECT_GT(std::stod(srows[k][scol["progress.energy_J"]]), 0.0);
  }
  EXPECT_GT(live, 0) << st.out.substr(0, 2000);
}

TEST_F(RecordingTest, CdrEncodingStoresTheWireBytesWithTheIdlSchema) {
  const fs::path out = Dir("cdr");
  const auto r = RunDofc({"testbed", "run",
                          Scenario("recording { encoding: \"cdr\" compression: \"none\" }", 2),
                          "--out", out.string()},
                         std::chrono::seconds(240));
  ASSERT_EQ(r.exit_code, 0) << r;
  const auto info = RunDofc({"bag", "info", (out / "recording.mcap").string(), "--json"});
  ASSERT_EQ(info.exit_code, 0) << info;
  const json ij = json::parse(info.out);
  for (const auto& c : ij["channels"]) {
    EXPECT_EQ(c["message_encoding"], "cdr") << c;
    EXPECT_EQ(c["schema_encoding"], "omgidl") << c;
    EXPECT_THAT(c["schema"].get<std::string>(), HasSubstr("dofc::wire::"));
  }
  // Decoded from CDR, the plant state equals trajectory.csv bit for bit.
  const auto ex = RunDofc({"bag", "export", (out / "recording.mcap").string(), "--topic",
                           "dofc/plant_state"});
  ASSERT_EQ(ex.exit_code, 0) << ex;
  const auto rows = Csv(ex.out);
  const auto traj = Csv(Slurp(out / "trajectory.csv"));
  ASSERT_EQ(rows.size(), traj.size());
  auto col = Columns(rows[0]);
  auto tcol = Columns(traj[0]);
  for (size_t k = 1; k < rows.size(); ++k) {
    ASSERT_EQ(std::stod(rows[k][col["energy_J"]]), std::stod(traj[k][tcol["energy_J"]])) << k;
    ASSERT_EQ(std::stod(rows[k][col["modal_velocity_m_sqrt_kg_per_s[0]"]]),
              std::stod(traj[k][tcol["v1_m_sqrt_kg_per_s"]]))
        << k;
    ASSERT_EQ(std::stod(rows[k][col["force_N[1]"]]), std::stod(traj[k][tcol["u2_N"]])) << k;
  }
  // --json names its keys with the same units as the CSV columns, and holds the same values.
  const auto js = RunDofc({"bag", "export", (out / "recording.mcap").string(), "--topic",
                           "dofc/plant_state", "--json"});
  ASSERT_EQ(js.exit_code, 0) << js;
  const json jrows = json::parse(js.out);
  ASSERT_EQ(jrows.size(), rows.size() - 1);
  for (const char* key : {"time_s", "energy_J", "modal_displacement_m_sqrt_kg",
                          "modal_velocity_m_sqrt_kg_per_s", "force_N"}) {
    EXPECT_TRUE(jrows[0].contains(key)) << key << " missing from " << jrows[0].dump();
  }
  for (const char* bare : {"energy", "force", "modal_displacement"}) {
    EXPECT_FALSE(jrows[0].contains(bare)) << bare << " has no unit in " << jrows[0].dump();
  }
  for (size_t k = 1; k < rows.size(); ++k) {
    ASSERT_EQ(jrows[k - 1]["energy_J"].get<double>(), std::stod(rows[k][col["energy_J"]])) << k;
    ASSERT_EQ(jrows[k - 1]["force_N"][1].get<double>(), std::stod(rows[k][col["force_N[1]"]])) << k;
  }
  // Status decoded from CDR: the plant's progress, a nested object in JSON; null in the
  // statuses without one (steps 0 on the wire: every node's but the plant loop's).
  const auto sj = RunDofc(
      {"bag", "export", (out / "recording.mcap").string(), "--topic", "dofc/status", "--json"});
  ASSERT_EQ(sj.exit_code, 0) << sj;
  const json statuses = json::parse(sj.out);
  const int64_t steps = Read(out / "plant.json")["steps"];
  int live = 0;
  for (const json& s : statuses) {
    if (s["name"] != "plant" || s["state"] != "NODE_RUNNING") {
      EXPECT_TRUE(s["progress"].is_null()) << s.dump();
      continue;
    }
    if (s["progress"].is_null()) continue;  // the loop's start status
    ++live;
    EXPECT_EQ(s["progress"]["steps"].get<int64_t>(), steps) << s.dump();
    EXPECT_GT(s["progress"]["energy_J"].get<double>(), 0.0) << s.dump();
  }
  EXPECT_GT(live, 0) << sj.out.substr(0, 2000);
}

}  // namespace
}  // namespace dofc::testing
