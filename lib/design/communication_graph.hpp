#pragma once

#include <string>
#include <utility>
#include <vector>

#include "model/structure.hpp"

namespace dofc::design {

/// Which pairs exchange measurements: the sparsity pattern the gains C1, C2 may have (every
/// pair always uses its own measurement; C_ij may be nonzero only for an edge {i, j}).
struct CommunicationGraph {
  std::string spec = "full";  ///< As given: full, decentralized, neighbors:K, edges:I-J,...
  /// Undirected edges between distinct pairs, as indices (0-based, station order), i < j,
  /// sorted.
  std::vector<std::pair<int, int>> edges;
  int pairs = 0;
  /// n x n pattern: diagonal and both entries of every edge.
  bool Allowed(int i, int j) const;
  bool full() const { return static_cast<int>(edges.size()) == pairs * (pairs - 1) / 2; }
  /// Measurement deliveries per step: one each way per edge.
  int messages_per_step() const { return 2 * static_cast<int>(edges.size()); }
};

/// Builds the graph for pairs at `stations` (1-based DOFs) from `spec`:
/// - "full" (default): every pair with every other;
/// - "decentralized": no edge (each pair its own measurement: diagonal gains);
/// - "neighbors:K": each pair with its K nearest other pairs, nearest by graph distance in the
///   sparsity pattern of the stiffness matrix K (DOFs adjacent when K_ab != 0: the structure's
///   own connectivity, for chains and FE models alike), ties by station number; edges are made
///   symmetric (i's neighbour j gives the edge {i, j});
/// - "edges:I-J,I-J,...": explicit station pairs (1-based DOFs of the stations).
/// @throws model::InputError naming `origin` ("--communication" or "file:line: design.
///   communication") and the spec, e.g. "edges:2-7: station 7 carries no pair (stations 2, 9)".
CommunicationGraph MakeCommunicationGraph(const std::string& spec,
                                          const model::Structure& structure,
                                          const std::vector<int>& stations,
                                          const std::string& origin);

/// The spec of `graph` (built over `stations`) restricted to `live`, a subset of `stations`:
/// "full" if the graph is full, "decentralized" if no edge joins two live stations, else
/// "edges:I-J,..." of the edges that do (1-based DOFs, in graph order). Degraded mode redesigns
/// the survivors on it, so they keep the graph the run was designed and subscribed for.
std::string RestrictedSpec(const CommunicationGraph& graph, const std::vector<int>& stations,
                           const std::vector<int>& live);

}  // namespace dofc::design
