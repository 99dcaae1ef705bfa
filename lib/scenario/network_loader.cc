#include "scenario/network_loader.hpp"

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "model/input_checks.hpp"
#include "model/input_error.hpp"
#include "transport/node_names.hpp"

namespace dofc::scenario {
namespace {

using model::InputError;

transport::JitterSpec::Kind KindOf(Jitter::Distribution d) {
  switch (d) {
    case Jitter::UNIFORM: return transport::JitterSpec::Kind::kUniform;
    case Jitter::NORMAL: return transport::JitterSpec::Kind::kNormal;
    case Jitter::SHIFTED_EXPONENTIAL: return transport::JitterSpec::Kind::kShiftedExponential;
    case Jitter::PARETO: return transport::JitterSpec::Kind::kPareto;
    default: return transport::JitterSpec::Kind::kNone;
  }
}

// A node named in the network section must exist in this run.
void CheckInRun(const std::string& node, const std::string& where, const std::string& field,
                const std::vector<int>& stations) {
  if (node.empty()) return;
  if (!transport::IsNodeName(node)) {
    throw InputError(fmt::format(
        "{}: {} = \"{}\" is not a node name; expected plant, coordinator, recorder or "
        "sa-<station> (stations {})",
        where, field, node, fmt::join(stations, ", ")));
  }
  const uint32_t st = transport::StationOfNode(node);
  if (st > 0 && std::find(stations.begin(), stations.end(), static_cast<int>(st)) ==
                    stations.end()) {
    throw InputError(fmt::format("{}: {} = \"{}\": no pair at station {} in this run (stations "
                                 "{})",
                                 where, field, node, st, fmt::join(stations, ", ")));
  }
}

}  // namespace

NetworkScenario LoadNetwork(const LoadedScenario& s, const std::vector<int>& stations,
                            bool realtime, double rate_hz, double duration_s) {
  const Network& n = s.proto().network();
  NetworkScenario out;
  out.plan.seed = n.seed();
  out.plan.clock =
      realtime ? transport::FaultPlan::Clock::kRealtime : transport::FaultPlan::Clock::kLockstep;
  out.plan.period_s = 1.0 / rate_hz;
  for (int i = 0; i < n.rule_size(); ++i) {
    const FaultRule& r = n.rule(i);
    const std::string where = s.Where("network.rule", i);
    CheckInRun(r.from(), where, fmt::format("network.rule[{}].from", i), stations);
    CheckInRun(r.to(), where, fmt::format("network.rule[{}].to", i), stations);
    const std::string field = fmt::format("network.rule[{}]", i);
    transport::LinkRule lr;
    lr.from = r.from();
    lr.to = r.to();
    lr.topic = r.topic();
    lr.delay_ms = model::CheckDelayMs(r.delay_ms(), duration_s, {where, field + ".delay_ms"});
    lr.jitter.kind = KindOf(r.jitter().distribution());
    lr.jitter.scale_ms = r.jitter().scale_ms();
    lr.jitter.shape = r.jitter().shape();
    if (lr.jitter.kind != transport::JitterSpec::Kind::kNone) {
      // A jitter's scale is a delay as well: positive, and within the run.
      model::CheckNonNegative(lr.jitter.scale_ms, {where, field + ".jitter.scale_ms"}, "ms",
                              duration_s * 1e3, /*strict=*/true);
    }
    if (lr.jitter.kind == transport::JitterSpec::Kind::kPareto &&
        !(std::isfinite(lr.jitter.shape) && lr.jitter.shape >= model::kMinParetoShape)) {
      throw InputError(fmt::format(
          "{}: {}.jitter.shape = {}: expected a finite Pareto tail index >= {}; below it the "
          "mean delay is infinite and most samples would be held beyond the run (use loss for "
          "samples that never arrive)",
          where, field, lr.jitter.shape, model::kMinParetoShape));
    }
    model::CheckRunTimeS(r.start_s(), {where, field + ".start_s"});
    if (r.has_end_s()) model::CheckRunTimeS(r.end_s(), {where, field + ".end_s"});
    lr.loss = r.loss();
    if (r.has_burst_loss()) {
      lr.burst.enabled = true;
      lr.burst.p_good_to_bad = r.burst_loss().p_good_to_bad();
      lr.burst.p_bad_to_good = r.burst_loss().p_bad_to_good();
      lr.burst.loss_good = r.burst_loss().loss_good();
      lr.burst.loss_bad = r.burst_loss().has_loss_bad() ? r.burst_loss().loss_bad() : 1.0;
    }
    lr.duplicate = r.duplicate();
    lr.reorder = r.reorder();
    lr.start_s = r.start_s();
    if (r.has_end_s()) lr.end_s = r.end_s();
    lr.origin = where;
    out.plan.rules.push_back(std::move(lr));
  }
  for (int i = 0; i < n.partition_size(); ++i) {
    const Partition& p = n.partition(i);
    const std::string where = s.Where("network.partition", i);
    for (const auto& node : p.nodes()) {
      CheckInRun(node, where, fmt::format("network.partition[{}].nodes", i), stations);
    }
    model::CheckRunTimeS(p.start_s(), {where, fmt::format("network.partition[{}].start_s", i)});
    model::CheckRunTimeS(p.end_s(), {where, fmt::format("network.partition[{}].end_s", i)});
    out.plan.partitions.push_back(
        {{p.nodes().begin(), p.nodes().end()}, p.start_s(), p.end_s(), where});
  }
  try {
    transport::ValidateFaultPlan(out.plan);
  } catch (const std::invalid_argument& e) {
    // The plan's messages start with the rule's origin ("file:line: ...") when it has one.
    const std::string what = e.what();
    throw InputError(what.rfind(s.path(), 0) == 0 ? what
                                                  : fmt::format("{}: {}", s.Where("network"), what));
  }
  for (int i = 0; i < n.crash_size(); ++i) {
    const Crash& c = n.crash(i);
    const std::string where = s.Where("network.crash", i);
    const std::string field = fmt::format("network.crash[{}]", i);
    CheckInRun(c.node(), where, field + ".node", stations);
    if (c.node().empty() || c.node() == transport::kPlantNode) {
      throw InputError(fmt::format(
          "{}: {}.node = \"{}\": expected a pair (sa-<station>), the coordinator or the "
          "recorder; the plant is the structure itself and cannot crash",
          where, field, c.node()));
    }
    if (!(c.at_s() >= 0.0 && c.at_s() < duration_s)) {
      throw InputError(fmt::format("{}: {}.at_s = {}, expected a run time in [0, {}) s", where,
                                   field, c.at_s(), duration_s));
    }
    CrashSpec spec{c.node(), c.at_s(), std::nullopt, where};
    if (c.has_restart_s()) {
      if (!(c.restart_s() > c.at_s()) || !std::isfinite(c.restart_s())) {
        throw InputError(fmt::format("{}: {}.restart_s = {}, expected a finite time later than "
                                     "at_s = {}",
                                     where, field, c.restart_s(), c.at_s()));
      }
      spec.restart_s = c.restart_s();
    }
    for (const CrashSpec& other : out.crashes) {
      if (other.node != spec.node) continue;
      const double a1 = other.restart_s.value_or(INFINITY);
      const double b1 = spec.restart_s.value_or(INFINITY);
      if (spec.at_s < a1 && other.at_s < b1) {
        throw InputError(fmt::format(
            "{}: {} crashes {} at {} s while it is still down from the crash at {} ({} s, "
            "restart {}); make the windows disjoint",
            where, field, spec.node, spec.at_s, other.origin, other.at_s,
            other.restart_s ? fmt::format("{} s", *other.restart_s) : "never"));
      }
    }
    out.crashes.push_back(std::move(spec));
  }
  for (int i = 0; i < n.link_cut_size(); ++i) {
    const LinkCut& c = n.link_cut(i);
    const std::string where = s.Where("network.link_cut", i);
    const std::string field = fmt::format("network.link_cut[{}]", i);
    CheckInRun(c.node(), where, field + ".node", stations);
    if (c.node().empty()) {
      throw InputError(
          fmt::format("{}: {}.node is empty; expected a node of this run (plant, "
                      "coordinator, recorder or sa-<station>)",
                      where, field));
    }
    if (!(c.start_s() >= 0.0 && c.start_s() < c.end_s() && c.end_s() <= duration_s)) {
      throw InputError(fmt::format(
          "{}: {} = [{}, {}) s, expected 0 <= start_s < end_s <= {} (the run's duration)", where,
          field, c.start_s(), c.end_s(), duration_s));
    }
    for (const LinkCutSpec& other : out.link_cuts) {
      if (other.node == c.node() && c.start_s() < other.end_s && other.start_s < c.end_s()) {
        throw InputError(
            fmt::format("{}: {} cuts {}'s link during its cut at {}; merge the "
                        "windows",
                        where, field, c.node(), other.origin));
      }
    }
    out.link_cuts.push_back({c.node(), c.start_s(), c.end_s(), where});
  }
  if (!(n.xmit_loss() >= 0.0 && n.xmit_loss() < 1.0)) {
    throw InputError(fmt::format("{}: network.xmit_loss = {}, expected a fraction in [0, 1)",
                                 s.Where("network.xmit_loss"), n.xmit_loss()));
  }
  out.xmit_loss = n.xmit_loss();
  if (n.has_max_data_age_ms()) {
    if (!(n.max_data_age_ms() > 0.0) || !std::isfinite(n.max_data_age_ms())) {
      throw InputError(fmt::format("{}: network.max_data_age_ms = {}, expected > 0",
                                   s.Where("network.max_data_age_ms"), n.max_data_age_ms()));
    }
    out.max_data_age_s = n.max_data_age_ms() * 1e-3;
  }
  return out;
}

}  // namespace dofc::scenario
