#include "testbed/plant_node.hpp"

#include <fmt/format.h>

#include <chrono>
#include <iostream>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "runtime/data_listener.hpp"
#include "runtime/realtime_priority.hpp"
#include "testbed/plant_endpoints.hpp"
#include "testbed/plant_loop.hpp"
#include "testbed/run_model.hpp"
#include "testbed/start_gate.hpp"
#include "transport/node_names.hpp"
#include "transport/topic_names.hpp"

namespace dofc::nodes {
namespace {

using Clock = std::chrono::steady_clock;

// Says FAILED (the coordinator and the recorder end on it) and lets it reach them.
void PublishFailed(StatusPublisher& status, const std::string& detail) {
  status.Publish(dofc_wire_NODE_FAILED, 0, 0, detail);
  status.Flush(std::chrono::seconds(2));
}

// The start gate: waits until every pair and the coordinator (and the recorder, when expected)
// are ready: they have their gains and matched the plant. Returns false, after saying why on
// stderr and publishing FAILED, on a stop request, the start timeout or a node's FAILED.
bool WaitForStart(const PlantNodeOptions& o, const RunModel& model, PlantEndpoints& io) {
  const auto& stations = model.design.stations;
  std::set<std::string> expected{transport::kCoordinatorNode};
  for (int s : stations) expected.insert(transport::PairNodeName(s));
  if (o.expect_recorder) expected.insert(transport::kRecorderNode);
  StartGate gate(std::move(expected));
  io.status.Publish(dofc_wire_NODE_STARTING, 0, 0, "waiting for pairs");
  std::vector<std::pair<dofc_wire_NodeStatus, dds_sample_info_t>> st;
  const auto start_deadline = Clock::now() + std::chrono::duration_cast<Clock::duration>(
                                                  std::chrono::duration<double>(o.start_timeout_s));
  while (!gate.open()) {
    if (StopRequested() || Clock::now() > start_deadline) {
      std::cerr << "dofc plant: error: not ready after " << o.start_timeout_s
                << " s:" << gate.Missing() << '\n';
      PublishFailed(io.status, "start timeout");
      return false;
    }
    io.wait.Wait(std::chrono::milliseconds(50));
    io.status_reader.TakeWithInfo(st, 64);
    for (const auto& [s, info] : st) {
      if (!AcceptStatus(io.status_check, &io.status_members, io.refusals, io.status_reader.handle(),
                        s, info) ||
          !info.valid_data) {
        continue;
      }
      if (gate.Observe(s.name, s.state, s.detail)) {
        std::cerr << "dofc plant: error: " << s.name << " failed: " << s.detail << '\n';
        PublishFailed(io.status, std::string(s.name) + " failed");
        return false;
      }
    }
  }
  transport::WaitForMatched(io.commands.reader(), static_cast<uint32_t>(stations.size()),
                            start_deadline);
  // The writers' side of the matches, as a pair waits for its own: a node is READY once its
  // readers matched the plant's writers, but each side discovers the other on its own, and a
  // sample written before the writer knows a (volatile) reader never reaches it: a recording
  // without a station's step 0. The recorder's readers only on the topics it records.
  const bool recorder_sensor = o.expect_recorder && model.Records(transport::kSensorTopic);
  const bool recorder_state = o.expect_recorder && model.Records(transport::kPlantStateTopic);
  const auto sensor_readers = static_cast<uint32_t>(stations.size() + (recorder_sensor ? 1 : 0));
  const uint32_t state_readers = recorder_state ? 1 : 0;
  const auto match_deadline = Clock::now() + std::chrono::seconds(20);
  if (!transport::WaitForMatched(io.sensor, sensor_readers, match_deadline) ||
      !transport::WaitForMatched(io.state_writer, state_readers, match_deadline)) {
    std::cerr << fmt::format(
        "dofc plant: warning: after 20 s the sensor writer matched {} of {} readers (the pairs{}), "
        "the plant-state writer {} of {}; starting anyway (what they miss is not recorded)\n",
        io.sensor.Matched(), sensor_readers, recorder_sensor ? " and the recorder" : "",
        io.state_writer.Matched(), state_readers);
  }
  return true;
}

// Opt-in: the loop thread SCHED_FIFO (DOFC_RT_PRIORITY; the receive threads one above).
// Returns the priority in use, if any; warns when one was asked for and not granted.
std::optional<int> ApplyRealtimePriority() {
  const runtime::RealtimePriority rt = runtime::RealtimePriority::FromEnvironment();
  std::string rt_why;
  const bool rt_on = rt.ApplyToThisThread(&rt_why);
  if (rt.priority > 0 && !rt_on) {
    std::cerr << "dofc plant: warning: loop thread not real-time: " << rt_why << '\n';
  }
  return rt_on ? std::optional<int>(rt.priority) : std::nullopt;
}

}  // namespace

int RunPlantNode(const PlantNodeOptions& o) {
  InstallStopHandlers();
  const RunModel model =
      LoadRunModel(o.scenario, o.mode, o.rate_hz, o.duration_s, PlantCheck::kKeep);
  std::unique_ptr<LivePlant> plant = model.MakeLivePlant();
  PlantEndpoints io(o, model);
  if (!WaitForStart(o, model, io)) return 1;
  io.PollCensus();
  const bool realtime = model.mode == ClockMode::kRealtime;
  io.status.Publish(dofc_wire_NODE_RUNNING, 0, 0, realtime ? "realtime" : "lockstep");
  std::cerr << fmt::format("dofc plant: running {} steps ({}), {} pairs, reacting in {}\n",
                           model.steps(), realtime ? "realtime" : "lockstep",
                           model.design.stations.size(), runtime::DataListener::Name(io.reaction));
  const std::optional<int> realtime_priority = ApplyRealtimePriority();
  // The loop. Step logic (collection, watchdog, data age, statistics) is in CommandCollector,
  // the state's interlock check in PlantStateCheck; PlantLoop does the I/O and the timing.
  PlantLoop loop(o, model, *plant, io, realtime_priority);
  loop.Run();
  return loop.Finish();
}

}  // namespace dofc::nodes
