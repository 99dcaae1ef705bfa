#include "design/communication_graph.hpp"

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <algorithm>
#include <charconv>
#include <deque>
#include <limits>
#include <set>

#include "model/input_error.hpp"

namespace dofc::design {
namespace {

using model::InputError;

// Breadth-first graph distances from DOF `from` (0-based) over K's sparsity pattern.
std::vector<int> Distances(const model::SparseMatrix& k, Eigen::Index from) {
  std::vector<int> dist(static_cast<size_t>(k.rows()), std::numeric_limits<int>::max());
  std::deque<Eigen::Index> queue{from};
  dist[static_cast<size_t>(from)] = 0;
  while (!queue.empty()) {
    const Eigen::Index a = queue.front();
    queue.pop_front();
    // K is symmetric: column a lists a's neighbours.
    for (model::SparseMatrix::InnerIterator it(k, a); it; ++it) {
      const Eigen::Index b = it.row();
      if (it.value() == 0.0 || dist[static_cast<size_t>(b)] != std::numeric_limits<int>::max()) {
        continue;
      }
      dist[static_cast<size_t>(b)] = dist[static_cast<size_t>(a)] + 1;
      queue.push_back(b);
    }
  }
  return dist;
}

bool ParseInt(const std::string& s, int& out) {
  const auto r = std::from_chars(s.data(), s.data() + s.size(), out);
  return r.ec == std::errc() && r.ptr == s.data() + s.size();
}

}  // namespace

bool CommunicationGraph::Allowed(int i, int j) const {
  if (i == j) return true;
  const auto e = std::minmax(i, j);
  return std::binary_search(edges.begin(), edges.end(), std::pair<int, int>(e.first, e.second));
}

CommunicationGraph MakeCommunicationGraph(const std::string& spec,
                                          const model::Structure& structure,
                                          const std::vector<int>& stations,
                                          const std::string& origin) {
  CommunicationGraph g;
  g.spec = spec.empty() ? "full" : spec;
  g.pairs = static_cast<int>(stations.size());
  const int n = g.pairs;
  std::set<std::pair<int, int>> edges;
  auto fail = [&](const std::string& what) {
    throw InputError(fmt::format(
        "{}: communication '{}': {}; expected full, decentralized, neighbors:K (K >= 1) or "
        "edges:I-J,... with I, J stations of the pairs ({})",
        origin, g.spec, what, fmt::join(stations, ", ")));
  };
  if (g.spec == "full") {
    for (int i = 0; i < n; ++i) {
      for (int j = i + 1; j < n; ++j) edges.insert({i, j});
    }
  } else if (g.spec == "decentralized") {
  } else if (g.spec.rfind("neighbors:", 0) == 0) {
    int k = 0;
    if (!ParseInt(g.spec.substr(10), k) || k < 1) fail("K must be an integer >= 1");
    if (k > n - 1) fail(fmt::format("K = {} but there are only {} other pairs", k, n - 1));
    for (int i = 0; i < n; ++i) {
      const std::vector<int> dist =
          Distances(structure.stiffness, stations[static_cast<size_t>(i)] - 1);
      std::vector<int> others;
      for (int j = 0; j < n; ++j) {
        if (j != i) others.push_back(j);
      }
      std::stable_sort(others.begin(), others.end(), [&](int a, int b) {
        const int da = dist[static_cast<size_t>(stations[static_cast<size_t>(a)] - 1)];
        const int db = dist[static_cast<size_t>(stations[static_cast<size_t>(b)] - 1)];
        if (da != db) return da < db;
        return stations[static_cast<size_t>(a)] < stations[static_cast<size_t>(b)];
      });
      for (int q = 0; q < k; ++q) {
        const int j = others[static_cast<size_t>(q)];
        edges.insert({std::min(i, j), std::max(i, j)});
      }
    }
  } else if (g.spec.rfind("edges:", 0) == 0) {
    const std::string list = g.spec.substr(6);
    size_t at = 0;
    while (at <= list.size()) {
      const size_t comma = std::min(list.find(',', at), list.size());
      const std::string item = list.substr(at, comma - at);
      const size_t dash = item.find('-');
      int a = 0, b = 0;
      if (dash == std::string::npos || !ParseInt(item.substr(0, dash), a) ||
          !ParseInt(item.substr(dash + 1), b)) {
        fail(fmt::format("'{}' is not I-J", item));
      }
      auto index = [&](int station) {
        const auto it = std::find(stations.begin(), stations.end(), station);
        if (it == stations.end()) fail(fmt::format("station {} carries no pair", station));
        return static_cast<int>(it - stations.begin());
      };
      const int i = index(a), j = index(b);
      if (i == j) fail(fmt::format("'{}' joins a pair to itself", item));
      edges.insert({std::min(i, j), std::max(i, j)});
      at = comma + 1;
    }
  } else {
    fail("unknown kind");
  }
  g.edges.assign(edges.begin(), edges.end());
  return g;
}

std::string RestrictedSpec(const CommunicationGraph& graph, const std::vector<int>& stations,
                           const std::vector<int>& live) {
  if (graph.full()) return "full";
  auto is_live = [&](int index) {
    return std::find(live.begin(), live.end(), stations[static_cast<size_t>(index)]) != live.end();
  };
  std::vector<std::string> kept;
  for (const auto& [i, j] : graph.edges) {
    if (is_live(i) && is_live(j)) {
      kept.push_back(
          fmt::format("{}-{}", stations[static_cast<size_t>(i)], stations[static_cast<size_t>(j)]));
    }
  }
  if (kept.empty()) return "decentralized";
  return fmt::format("edges:{}", fmt::join(kept, ","));
}

}  // namespace dofc::design
