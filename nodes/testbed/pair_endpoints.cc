#include "testbed/pair_endpoints.hpp"

#include <optional>
#include <vector>

#include "transport/node_names.hpp"
#include "transport/topics.hpp"

namespace dofc::nodes {
namespace {

// Realtime: no repair on the critical path (topics.hpp, CycleReliability).
transport::CycleReliability ReliabilityOf(const SaNodeOptions& o) {
  return o.lockstep ? transport::CycleReliability::kReliable
                    : transport::CycleReliability::kBestEffort;
}

// Where the peers reader subscribes: the listened stations' partitions; a pair that listens to
// nobody subscribes to a partition no pair publishes in; nullopt: every station's (pattern).
std::vector<std::string> PeerPartitions(const std::string& run,
                                        const std::optional<std::vector<int>>& listen_to) {
  if (!listen_to) return {};
  if (listen_to->empty()) return {transport::NoStationPartition(run)};
  std::vector<std::string> p;
  for (int j : *listen_to) p.push_back(transport::StationPartition(run, j));
  return p;
}

}  // namespace

PairEndpoints::PairEndpoints(const SaNodeOptions& o)
    : name(transport::PairNodeName(o.station)),
      me(static_cast<uint32_t>(o.station)),
      injector(o.join.MakeInjector(name)),
      participant(o.join.transport(name)),
      sensors(participant, injector.get(), ReliabilityOf(o)),
      // Only the listened stations' measurements reach this pair (their partitions).
      peers(participant, injector.get(), ReliabilityOf(o),
            PeerPartitions(participant.partition(), o.listen_to)),
      gains(participant),
      status_reader(participant),
      measurement(participant, transport::StationPartition(participant.partition(), o.station)),
      command(participant, transport::StationPartition(participant.partition(), o.station)),
      status(participant, name),
      sensor_check(me, o.max_age_steps, o.lockstep, MatchedBy(sensors.handle())),
      peer_check(o.max_age_steps, MatchedBy(peers.handle())),
      gain_check(me, MatchedBy(gains.handle())),
      status_check(MatchedBy(status_reader.handle())),
      gain_members(transport::RunMembership::ForReader(gains.handle(), MembershipKey(participant))),
      status_members(
          transport::RunMembership::ForReader(status_reader.handle(), MembershipKey(participant))),
      reaction(runtime::DataListener::FromEnvironment()),
      wait(participant.handle()) {
  sensors.OnlyStation(me);
  // In a plain run only the run's own nodes count (their writers carry the run's key): an
  // intruder first on the sensor link is refused, never pinned.
  sensors.RequireRunMembership(MembershipKey(participant));
  // Each measurement counts only from its station's partition (with DDS Security: its pair's
  // certificate). Tools' station-less measurements (bag play, in the station-any partition,
  // which only a pair listening to every station subscribes to) count only in a run without
  // security.
  peers.RequireStationAuthority(participant.partition(), !participant.secure());
  peers.RequireRunMembership(MembershipKey(participant));
  sensors.Validate([this](const dofc_wire_SensorSample& s,
                          dds_instance_handle_t w) { return sensor_check.Check(s, w); },
                   &refusals);
  // The receiver's step for peers' data: the newest plant step that arrived on the own link.
  peers.Validate(
      [this](const dofc_wire_Measurement& m, dds_instance_handle_t w) {
        return peer_check.Check(m, w, sensors.ArrivedStep(me));
      },
      &refusals);
  for (dds_entity_t r : {gains.handle(), status_reader.handle()}) wait.Attach(r);
  if (reaction == runtime::DataListener::Reaction::kWaitSet) {
    wait.Attach(sensors.handle());
    wait.Attach(peers.handle());
  }
}

}  // namespace dofc::nodes
