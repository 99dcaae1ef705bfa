#include "scenario/loop_delays.hpp"

#include <fmt/format.h>

#include <cmath>

#include "model/input_error.hpp"
#include "transport/node_names.hpp"
#include "transport/topic_names.hpp"

namespace dofc::scenario {

Eigen::MatrixXi LoopDelays(const transport::FaultPlan& plan, const std::vector<int>& stations,
                           bool ignore_random) {
  if (!ignore_random && !plan.partitions.empty()) {
    throw model::InputError(fmt::format(
        "{}: network.partition: the offline loop models constant delays only",
        plan.partitions.front().origin));
  }
  auto link_ms = [&](const std::string& from, const std::string& to, const char* topic) {
    double ms = 0.0;
    for (const auto& r : plan.rules) {
      if (!(r.from.empty() || r.from == from) || !(r.to.empty() || r.to == to) ||
          !(r.topic.empty() || r.topic == topic)) {
        continue;
      }
      const bool random = r.loss > 0 || r.burst.enabled || r.duplicate > 0 || r.reorder > 0 ||
                          r.jitter.kind != transport::JitterSpec::Kind::kNone ||
                          r.start_s > 0 || std::isfinite(r.end_s);
      if (random && !ignore_random) {
        throw model::InputError(fmt::format(
            "{}: network.rule: the offline loop models constant delays for the whole run only "
            "(no loss, jitter, duplication, reordering or time window)",
            r.origin));
      }
      ms += r.delay_ms;
    }
    return static_cast<int>(std::ceil(ms * 1e-3 / plan.period_s - 1e-9));
  };
  const auto n = static_cast<Eigen::Index>(stations.size());
  Eigen::MatrixXi d(n, n);
  for (Eigen::Index i = 0; i < n; ++i) {
    const std::string pi = transport::PairNodeName(stations[static_cast<size_t>(i)]);
    const int command = link_ms(pi, transport::kPlantNode, transport::kCommandTopic);
    for (Eigen::Index j = 0; j < n; ++j) {
      const std::string pj = transport::PairNodeName(stations[static_cast<size_t>(j)]);
      const int sensor = link_ms(transport::kPlantNode, pj, transport::kSensorTopic);
      d(i, j) = sensor + command + (i == j ? 0 : link_ms(pj, pi, transport::kMeasurementTopic));
    }
  }
  return d;
}

}  // namespace dofc::scenario
