#pragma once

#include <optional>
#include <string>
#include <vector>

#include "testbed/node_common.hpp"

namespace dofc::nodes {

struct SaNodeOptions {
  JoinOptions join;
  int station = 0;  ///< 1-based DOF index of this pair.
  /// How long to wait for peers' measurements of step k after the own sample [s]; then use
  /// the newest delivered (hold-last) if young enough, else leave the term out. Default 0.2.
  double peer_deadline_s = 0.2;
  /// Data-age discipline: no measurement (own or peer) older than this many steps enters u,
  /// counted from the plant step of its sensor sample. Default 100.
  int max_age_steps = 100;
  /// Lockstep: a cycle is one plant step; the pair waits for the *arrival* of every peer's
  /// measurement of the step (the fault injector may then delay or drop it). Default true.
  bool lockstep = true;
  std::string out_dir;  ///< sa-<station>.json goes here; empty: none.
  /// The stations whose measurements this pair subscribes to (their StationPartition only),
  /// e.g. its neighbours in the communication graph (the launcher passes
  /// RunModel::ListenTo). nullopt (default): every station (StationPartitionPattern). Rows that
  /// need a station outside this set are reported (status detail, stderr, sa-<i>.json).
  std::optional<std::vector<int>> listen_to;
  double gain_timeout_s = 60.0;  ///< Wait this long for the gain row.
  /// A recorder is part of the run: before READY, the command and measurement writers also wait
  /// (at most 20 s) until they have matched its readers, so that the recording has this pair's
  /// samples from step 0 (volatile writers send nothing to a reader they have not matched yet).
  /// Default false.
  bool expect_recorder = false;
};

/// Parses `--listen-to`: "all" (nullopt: every station), "none" (an empty set: a
/// decentralised pair), or comma-separated station numbers (sorted on return).
/// @throws model::InputError "dofc sa --listen-to 'TEXT': ...: got X, expected ..." for an
///   entry that is not a positive integer, a duplicate, or `own_station` itself.
std::optional<std::vector<int>> ParseListenTo(const std::string& text, int own_station);

/// One collocated S/A pair: forwards its sensor sample to the peers, assembles everyone's
/// measurements of step k, applies u_i = -C1_row z1 - C2_row z2 and commands the plant.
int RunSaNode(const SaNodeOptions& options);

}  // namespace dofc::nodes
