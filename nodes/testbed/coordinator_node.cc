#include "testbed/coordinator_node.hpp"

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <iostream>
#include <vector>

#include "design/design_command.hpp"
#include "testbed/run_model.hpp"
#include "transport/topics.hpp"

namespace dofc::nodes {

int RunCoordinatorNode(const CoordinatorNodeOptions& o) {
  InstallStopHandlers();
  const RunModel model = LoadRunModel(o.scenario, "", 0.0, 0.0);
  transport::Participant participant(o.join.transport());
  StatusPublisher status(participant, "coordinator");
  const auto& cert = model.design.certificate;
  if (!cert.stable) {
    const std::string why = fmt::format("certificate does not hold: {}", cert.basis);
    std::cerr << "dofc coordinator: refusing to distribute gains: " << why << '\n';
    status.Publish(dofc_wire_NODE_FAILED, 0, 0, why);
    status.Flush(std::chrono::seconds(2));
    return kExitNotCertified;
  }
  transport::Writer<dofc_wire_GainRow> writer(participant);
  transport::Reader<dofc_wire_NodeStatus> status_reader(participant);
  const auto& stations = model.design.stations;
  const auto n = static_cast<Eigen::Index>(stations.size());
  std::vector<uint32_t> st(stations.begin(), stations.end());
  const uint32_t epoch = 1;
  for (Eigen::Index i = 0; i < n; ++i) {
    std::vector<double> c1(static_cast<size_t>(n)), c2(static_cast<size_t>(n));
    for (Eigen::Index j = 0; j < n; ++j) {
      c1[static_cast<size_t>(j)] = model.design.gains.rate(i, j);
      c2[static_cast<size_t>(j)] = model.design.gains.displacement(i, j);
    }
    dofc_wire_GainRow row{};
    row.station = st[static_cast<size_t>(i)];
    row.epoch = epoch;
    row.activation_step = 0;
    row.stations = {static_cast<uint32_t>(n), static_cast<uint32_t>(n), st.data(), false};
    row.rate_gain = {static_cast<uint32_t>(n), static_cast<uint32_t>(n), c1.data(), false};
    row.displacement_gain = {static_cast<uint32_t>(n), static_cast<uint32_t>(n), c2.data(), false};
    const dds_return_t rc = writer.Write(row);
    if (rc < 0) {
      std::cerr << fmt::format("dofc coordinator: error: dds_write(dofc/gain, station {}): {}\n",
                               row.station, dds_strretcode(rc));
      status.Publish(dofc_wire_NODE_FAILED, 0, epoch, "gain write failed");
      return 1;
    }
  }
  status.Publish(dofc_wire_NODE_READY, 0, epoch, fmt::format("{} gain rows", n));
  std::cerr << fmt::format("dofc coordinator: epoch {} distributed to stations {}\n", epoch,
                           fmt::join(stations, ","));
  DataWait wait(participant.handle());
  wait.Attach(status_reader.handle());
  std::vector<dofc_wire_NodeStatus> got;
  auto heartbeat = std::chrono::steady_clock::now();
  while (!StopRequested()) {
    wait.Wait(std::chrono::milliseconds(200));
    status_reader.Take(got, 32);
    bool done = false;
    for (const auto& s : got) {
      if (std::string(s.name) == "plant" &&
          (s.state == dofc_wire_NODE_DONE || s.state == dofc_wire_NODE_FAILED)) {
        done = true;
      }
    }
    if (done) break;
    if (std::chrono::steady_clock::now() - heartbeat > std::chrono::milliseconds(500)) {
      status.Publish(dofc_wire_NODE_READY, 0, epoch, "");
      heartbeat = std::chrono::steady_clock::now();
    }
  }
  status.Publish(dofc_wire_NODE_DONE, 0, epoch, "");
  status.Flush(std::chrono::seconds(1));
  return 0;
}

}  // namespace dofc::nodes
