#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include "runtime/data_listener.hpp"
#include "testbed/gain_epoch_validator.hpp"
#include "testbed/node_common.hpp"
#include "testbed/sa_node.hpp"
#include "transport/injecting_reader.hpp"
#include "transport/measurement_validator.hpp"
#include "transport/refusal_log.hpp"
#include "transport/run_membership.hpp"
#include "transport/sensor_validator.hpp"
#include "transport/status_validator.hpp"

namespace dofc::nodes {

/// One S/A pair's DDS side: its participant, the validated readers of its own sensor samples,
/// of its peers' measurements (only the listened stations' partitions), of the gain rows and
/// of the statuses, its measurement and command writers (in its station's partition), its
/// status, the refusal counts and the waitset. Every sample is validated before use
/// (SensorValidator, MeasurementValidator against the newest plant step on the own link,
/// GainEpochValidator, StatusValidator) and, in a plain run, must come from the run's own
/// nodes (RunMembership); refusals are counted in `refusals` by topic, reason and writer.
/// Not copyable or movable: the readers' checks refer to the members.
struct PairEndpoints {
  /// @param options the pair's flags (join, station, max_age_steps, lockstep, listen_to).
  /// @throws std::invalid_argument naming the file and entry if the fault plan is bad, or if
  ///   the security material is missing (JoinOptions); model::InputError for a bad
  ///   DOFC_RUN_KEY; std::invalid_argument for a bad DOFC_REACTION; transport::TransportError
  ///   if DDS refuses an entity.
  explicit PairEndpoints(const SaNodeOptions& options);
  PairEndpoints(const PairEndpoints&) = delete;
  PairEndpoints& operator=(const PairEndpoints&) = delete;

  /// "sa-<station>".
  const std::string name;
  /// This pair's station (1-based).
  const uint32_t me;
  /// Null: no fault injection.
  std::unique_ptr<transport::FaultInjector> injector;
  transport::Participant participant;
  /// Realtime: best effort (no repair on the critical path; topics.hpp, CycleReliability).
  transport::InjectingReader<dofc_wire_SensorSample> sensors;
  transport::InjectingReader<dofc_wire_Measurement> peers;
  transport::Reader<dofc_wire_GainRow> gains;
  transport::Reader<dofc_wire_NodeStatus> status_reader;
  transport::Writer<dofc_wire_Measurement> measurement;
  transport::Writer<dofc_wire_Command> command;
  StatusPublisher status;
  transport::RefusalLog refusals;
  transport::SensorValidator sensor_check;
  transport::MeasurementValidator peer_check;
  GainEpochValidator gain_check;
  transport::StatusValidator status_check;
  transport::RunMembership gain_members;
  transport::RunMembership status_members;
  /// Where the cycle runs: Cyclone's receive thread (kListener, the default) or the node's
  /// thread woken by `wait` on sensor samples and peers' measurements too
  /// (DOFC_REACTION=waitset).
  runtime::DataListener::Reaction reaction;
  DataWait wait;  ///< Gain rows and statuses; with kWaitSet also the cycle's readers.
};

}  // namespace dofc::nodes
