#include "testbed/plant_endpoints.hpp"

#include <algorithm>

#include "transport/node_names.hpp"
#include "transport/topics.hpp"

namespace dofc::nodes {
namespace {

// A sensor writer whose samples go out only on dds_write_flush (or when a packet is full): the
// n samples of a step, written back to back and flushed once, reach each pair in one datagram
// instead of n (n + 1 datagrams per step with the recorder instead of n (n + 1)). Cyclone 0.10
// copies the domain's batching flag into a writer when it is created, and dds_write_set_batch
// sets it for every domain of the process, so it is on around this one creation only (no other
// thread creates writers meanwhile).
// Its history keeps SensorWriterHistoryDepth(n) samples per station for the recorder's repairs.
transport::Writer<dofc_wire_SensorSample> MakeBatchingSensorWriter(
    transport::Participant& participant, int stations) {
  using Wire = transport::WireTopic<dofc_wire_SensorSample>;
  struct Batching {
    Batching() { dds_write_set_batch(true); }
    ~Batching() { dds_write_set_batch(false); }
  } batching;
  return transport::Writer<dofc_wire_SensorSample>(
      participant, Wire::kName, Wire::descriptor(), Wire::DefaultQos(),
      transport::SensorQos(transport::SensorWriterHistoryDepth(stations)), "");
}

}  // namespace

PlantEndpoints::PlantEndpoints(const PlantNodeOptions& o, const RunModel& model)
    : injector(o.join.MakeInjector(transport::kPlantNode)),
      participant(o.join.transport(transport::kPlantNode)),
      sensor(MakeBatchingSensorWriter(participant, static_cast<int>(model.design.stations.size()))),
      state_writer(participant),
      commands(participant, injector.get(),
               model.mode == ClockMode::kRealtime ? transport::CycleReliability::kBestEffort
                                                  : transport::CycleReliability::kReliable),
      status_reader(participant),
      status(participant, transport::kPlantNode),
      max_force_n(std::max(o.max_force_n, model.saturation_n)),
      command_check(
          std::vector<uint32_t>(model.design.stations.begin(), model.design.stations.end()),
          max_force_n, o.max_age_steps, MatchedBy(commands.handle())),
      status_check(MatchedBy(status_reader.handle())),
      status_members(
          transport::RunMembership::ForReader(status_reader.handle(), MembershipKey(participant))),
      wait(participant.handle()),
      reaction(runtime::DataListener::Reaction::kListener),
      command_wait(participant.handle()) {
  // A command counts only from its station's partition (with DDS Security: its pair's
  // certificate); tools' station-less commands only in a run without security.
  commands.RequireStationAuthority(participant.partition(), !participant.secure());
  // In a plain run only the run's own pairs count (their writers carry the run's key).
  commands.RequireRunMembership(MembershipKey(participant));
  commands.Validate(
      [this](const dofc_wire_Command& c, dds_instance_handle_t w) {
        return command_check.Check(c, w, current_step);
      },
      &refusals);
  if (participant.secure()) census = std::make_unique<transport::ParticipantCensus>(participant);
  census_readers_ = {commands.handle(), status_reader.handle()};
  census_writers_ = {sensor.handle(), state_writer.handle(), status.handle()};
  wait.Attach(status_reader.handle());
  reaction = runtime::DataListener::FromEnvironment();
  if (reaction == runtime::DataListener::Reaction::kWaitSet) command_wait.Attach(commands.handle());
}

void PlantEndpoints::PollCensus() {
  if (census) census->Poll(census_readers_, census_writers_);
}

}  // namespace dofc::nodes
