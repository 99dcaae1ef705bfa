#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include "runtime/data_listener.hpp"
#include "testbed/node_common.hpp"
#include "testbed/plant_node.hpp"
#include "testbed/run_model.hpp"
#include "transport/command_validator.hpp"
#include "transport/injecting_reader.hpp"
#include "transport/participant_census.hpp"
#include "transport/refusal_log.hpp"
#include "transport/run_membership.hpp"
#include "transport/status_validator.hpp"

namespace dofc::nodes {

/// The plant node's DDS side, built once before its start gate: the participant, the sensor
/// and plant-state writers, the validated command and status readers, the node's status, the
/// refusal counts, the census of a secure run and the waitsets. Every command is validated
/// before use (CommandValidator: finite, a pair's station, within the command limit, step in
/// [current_step - max_age, current_step], the station's pinned writer); every status comes
/// from its name's pinned writer and from the run (RunMembership). Refusals are counted in
/// `refusals` by topic, reason and writer. Not copyable or movable: the readers' checks refer
/// to the members.
struct PlantEndpoints {
  /// @param options the plant's flags (join, max_age_steps, max_force_n).
  /// @param model the run: its stations, clock mode and actuator saturation [N].
  /// @throws std::invalid_argument naming the file and entry if the fault plan is bad, or if
  ///   the security material is missing (JoinOptions); model::InputError for a bad
  ///   DOFC_RUN_KEY; std::invalid_argument for a bad DOFC_REACTION; transport::TransportError
  ///   if DDS refuses an entity.
  PlantEndpoints(const PlantNodeOptions& options, const RunModel& model);
  PlantEndpoints(const PlantEndpoints&) = delete;
  PlantEndpoints& operator=(const PlantEndpoints&) = delete;

  /// With DDS Security: records who is on the domain and who matched the plant's readers and
  /// writers (ParticipantCensus::Poll). Does nothing in a plain run. Never throws.
  void PollCensus();

  std::unique_ptr<transport::FaultInjector> injector;  ///< Null: no fault injection.
  transport::Participant participant;
  /// Batching: the n samples of a step go out in one datagram per pair (dds_write_flush).
  transport::Writer<dofc_wire_SensorSample> sensor;
  transport::Writer<dofc_wire_PlantState> state_writer;
  /// Realtime: best effort (no repair on the critical path; topics.hpp, CycleReliability).
  transport::InjectingReader<dofc_wire_Command> commands;
  transport::Reader<dofc_wire_NodeStatus> status_reader;
  StatusPublisher status;
  transport::RefusalLog refusals;
  /// The plant's step k, the commands' reference; -1 before the loop. Written under the
  /// loop's lock (the command listener reads it).
  int64_t current_step = -1;
  /// The command limit [N]: max(options.max_force_n, the actuator's saturation).
  double max_force_n;
  transport::CommandValidator command_check;
  transport::StatusValidator status_check;
  transport::RunMembership status_members;
  /// With DDS Security: who was on the domain but never matched (refused participants).
  std::unique_ptr<transport::ParticipantCensus> census;
  /// The start gate's waitset (status). The loop waits on commands only, in `command_wait`: a
  /// status sample left unread in the loop would keep a shared waitset triggered and spin it.
  DataWait wait;
  /// Where commands are taken: Cyclone's receive thread (kListener, the default) or the loop's
  /// thread woken by `command_wait` (DOFC_REACTION=waitset).
  runtime::DataListener::Reaction reaction;
  DataWait command_wait;

 private:
  std::vector<dds_entity_t> census_readers_;
  std::vector<dds_entity_t> census_writers_;
};

}  // namespace dofc::nodes
