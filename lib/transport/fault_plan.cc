#include "transport/fault_plan.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "transport/node_names.hpp"
#include "transport/topic_names.hpp"

namespace dofc::transport {
namespace {

using nlohmann::json;

const char* KindName(JitterSpec::Kind k) {
  switch (k) {
    case JitterSpec::Kind::kNone: return "none";
    case JitterSpec::Kind::kUniform: return "uniform";
    case JitterSpec::Kind::kNormal: return "normal";
    case JitterSpec::Kind::kShiftedExponential: return "shifted_exponential";
    case JitterSpec::Kind::kPareto: return "pareto";
  }
  return "none";
}

JitterSpec::Kind KindFromName(const std::string& s, const std::string& where) {
  for (auto k : {JitterSpec::Kind::kNone, JitterSpec::Kind::kUniform, JitterSpec::Kind::kNormal,
                 JitterSpec::Kind::kShiftedExponential, JitterSpec::Kind::kPareto}) {
    if (s == KindName(k)) return k;
  }
  throw std::invalid_argument(fmt::format(
      "{}: jitter distribution '{}', expected none, uniform, normal, shifted_exponential or "
      "pareto",
      where, s));
}

std::string Label(const LinkRule& r) {
  return r.origin.empty() ? std::string("network.rule") : r.origin + ": network.rule";
}

void CheckProbability(double p, const char* field, const std::string& where) {
  if (!(p >= 0.0 && p <= 1.0)) {
    throw std::invalid_argument(
        fmt::format("{}: {} = {}, expected a probability in [0, 1]", where, field, p));
  }
}

void CheckNode(const std::string& name, const char* field, const std::string& where) {
  if (!name.empty() && !IsNodeName(name)) {
    throw std::invalid_argument(fmt::format(
        "{}: {} = \"{}\" is not a node name; expected plant, coordinator, recorder or "
        "sa-<station>",
        where, field, name));
  }
}

bool Overlap(double a0, double a1, double b0, double b1) { return a0 < b1 && b0 < a1; }

template <class T>
T Get(const json& j, const char* key, const T& fallback, const std::string& where) {
  if (!j.contains(key)) return fallback;
  try {
    return j.at(key).get<T>();
  } catch (const json::exception& e) {
    throw std::invalid_argument(fmt::format("{}: field '{}': {}", where, key, e.what()));
  }
}

double GetEnd(const json& j, const std::string& where) {
  if (!j.contains("end_s") || j.at("end_s").is_null()) {
    return std::numeric_limits<double>::infinity();
  }
  return Get<double>(j, "end_s", 0.0, where);
}

}  // namespace

bool IsNodeName(const std::string& name) {
  if (name == kPlantNode || name == kCoordinatorNode || name == kRecorderNode) return true;
  return StationOfNode(name) > 0;
}

uint32_t StationOfNode(const std::string& name) {
  if (name.rfind(kPairNodePrefix, 0) != 0 || name.size() < 4 || name.size() > 13) return 0;
  uint64_t v = 0;
  for (size_t i = 3; i < name.size(); ++i) {
    if (name[i] < '0' || name[i] > '9') return 0;
    v = v * 10 + static_cast<uint64_t>(name[i] - '0');
  }
  return v > 0 && v <= 0xffffffffu ? static_cast<uint32_t>(v) : 0;
}

void ValidateFaultPlan(const FaultPlan& plan) {
  if (!(plan.period_s > 0.0)) {
    throw std::invalid_argument(
        fmt::format("network: period_s = {}, expected > 0", plan.period_s));
  }
  for (const LinkRule& r : plan.rules) {
    const std::string where = Label(r);
    CheckNode(r.from, "from", where);
    CheckNode(r.to, "to", where);
    if (!r.from.empty() && r.from == r.to) {
      throw std::invalid_argument(
          fmt::format("{}: from and to are both \"{}\": a node has no link to itself", where,
                      r.from));
    }
    if (!r.topic.empty() && std::none_of(std::begin(kInjectableTopics),
                                         std::end(kInjectableTopics),
                                         [&](const char* t) { return r.topic == t; })) {
      throw std::invalid_argument(fmt::format(
          "{}: topic = \"{}\" cannot be injected; expected {}, {} or {} (or none: "
          "all three)",
          where, r.topic, kInjectableTopics[0], kInjectableTopics[1], kInjectableTopics[2]));
    }
    if (!(r.delay_ms >= 0.0) || !std::isfinite(r.delay_ms)) {
      throw std::invalid_argument(
          fmt::format("{}: delay_ms = {}, expected a finite delay >= 0", where, r.delay_ms));
    }
    if (r.jitter.kind != JitterSpec::Kind::kNone && !(r.jitter.scale_ms > 0.0)) {
      throw std::invalid_argument(fmt::format("{}: jitter.scale_ms = {}, expected > 0 for {}",
                                              where, r.jitter.scale_ms,
                                              KindName(r.jitter.kind)));
    }
    if (r.jitter.kind == JitterSpec::Kind::kPareto && !(r.jitter.shape > 0.0)) {
      throw std::invalid_argument(fmt::format(
          "{}: jitter.shape = {}, expected a Pareto tail index > 0", where, r.jitter.shape));
    }
    CheckProbability(r.loss, "loss", where);
    CheckProbability(r.duplicate, "duplicate", where);
    CheckProbability(r.reorder, "reorder", where);
    if (r.burst.enabled) {
      CheckProbability(r.burst.p_good_to_bad, "burst_loss.p_good_to_bad", where);
      CheckProbability(r.burst.p_bad_to_good, "burst_loss.p_bad_to_good", where);
      CheckProbability(r.burst.loss_good, "burst_loss.loss_good", where);
      CheckProbability(r.burst.loss_bad, "burst_loss.loss_bad", where);
      if (r.burst.p_bad_to_good == 0.0 && r.burst.p_good_to_bad > 0.0) {
        throw std::invalid_argument(fmt::format(
            "{}: burst_loss.p_bad_to_good = 0: the first burst would never end; give the "
            "probability of leaving the bad state (mean burst length = 1 / p_bad_to_good)",
            where));
      }
    }
    if (!(r.start_s >= 0.0) || !(r.end_s > r.start_s)) {
      throw std::invalid_argument(fmt::format(
          "{}: window [start_s, end_s) = [{}, {}), expected 0 <= start_s < end_s", where,
          r.start_s, r.end_s));
    }
  }
  // Contradictions: two rules on the same selectors, overlapping in time, both setting the
  // same quantity — which one holds would be a guess.
  for (size_t a = 0; a < plan.rules.size(); ++a) {
    for (size_t b = a + 1; b < plan.rules.size(); ++b) {
      const LinkRule& x = plan.rules[a];
      const LinkRule& y = plan.rules[b];
      if (x.from != y.from || x.to != y.to || x.topic != y.topic) continue;
      if (!Overlap(x.start_s, x.end_s, y.start_s, y.end_s)) continue;
      const bool both_delay = (x.delay_ms > 0 || x.jitter.kind != JitterSpec::Kind::kNone) &&
                              (y.delay_ms > 0 || y.jitter.kind != JitterSpec::Kind::kNone);
      const bool both_loss =
          (x.loss > 0 || x.burst.enabled) && (y.loss > 0 || y.burst.enabled);
      if (both_delay || both_loss) {
        throw std::invalid_argument(fmt::format(
            "{}: contradicts the rule at {}: same link (from \"{}\" to \"{}\" topic \"{}\"), "
            "overlapping windows [{}, {}) and [{}, {}), both set the {}; merge them or make "
            "the windows disjoint",
            Label(y), x.origin.empty() ? "earlier" : x.origin, y.from, y.to, y.topic,
            x.start_s, x.end_s, y.start_s, y.end_s, both_delay ? "delay" : "loss"));
      }
    }
  }
  for (size_t a = 0; a < plan.partitions.size(); ++a) {
    const PartitionSpec& p = plan.partitions[a];
    const std::string where =
        (p.origin.empty() ? std::string() : p.origin + ": ") + "network.partition";
    if (p.nodes.empty()) {
      throw std::invalid_argument(fmt::format("{}: no nodes listed", where));
    }
    for (const auto& n : p.nodes) CheckNode(n, "nodes", where);
    if (!(p.start_s >= 0.0) || !(p.end_s > p.start_s)) {
      throw std::invalid_argument(fmt::format(
          "{}: window [start_s, end_s) = [{}, {}), expected 0 <= start_s < end_s", where,
          p.start_s, p.end_s));
    }
    for (size_t b = 0; b < a; ++b) {
      const PartitionSpec& q = plan.partitions[b];
      if (!Overlap(p.start_s, p.end_s, q.start_s, q.end_s)) continue;
      for (const auto& n : p.nodes) {
        if (std::find(q.nodes.begin(), q.nodes.end(), n) != q.nodes.end() &&
            (p.nodes.size() != q.nodes.size() ||
             !std::is_permutation(p.nodes.begin(), p.nodes.end(), q.nodes.begin()))) {
          throw std::invalid_argument(fmt::format(
              "{}: node \"{}\" is in two different partitions over overlapping windows "
              "[{}, {}) and [{}, {}) ({}); a node can be on one side only",
              where, n, q.start_s, q.end_s, p.start_s, p.end_s,
              q.origin.empty() ? "earlier partition" : q.origin));
        }
      }
    }
  }
}

json FaultPlanToJson(const FaultPlan& plan) {
  json rules = json::array();
  for (const LinkRule& r : plan.rules) {
    json jr = {{"from", r.from},         {"to", r.to},
               {"topic", r.topic},       {"delay_ms", r.delay_ms},
               {"loss", r.loss},         {"duplicate", r.duplicate},
               {"reorder", r.reorder},   {"start_s", r.start_s},
               {"origin", r.origin}};
    jr["end_s"] = std::isfinite(r.end_s) ? json(r.end_s) : json(nullptr);
    jr["jitter"] = {{"distribution", KindName(r.jitter.kind)},
                    {"scale_ms", r.jitter.scale_ms},
                    {"shape", r.jitter.shape}};
    if (r.burst.enabled) {
      jr["burst_loss"] = {{"p_good_to_bad", r.burst.p_good_to_bad},
                          {"p_bad_to_good", r.burst.p_bad_to_good},
                          {"loss_good", r.burst.loss_good},
                          {"loss_bad", r.burst.loss_bad}};
    }
    rules.push_back(jr);
  }
  json parts = json::array();
  for (const PartitionSpec& p : plan.partitions) {
    parts.push_back(
        {{"nodes", p.nodes}, {"start_s", p.start_s}, {"end_s", p.end_s}, {"origin", p.origin}});
  }
  return {{"seed", plan.seed},
          {"clock", plan.clock == FaultPlan::Clock::kRealtime ? "realtime" : "lockstep"},
          {"period_s", plan.period_s},
          {"rules", rules},
          {"partitions", parts}};
}

FaultPlan FaultPlanFromJson(const json& j, const std::string& origin) {
  if (!j.is_object()) {
    throw std::invalid_argument(fmt::format("{}: expected a JSON object", origin));
  }
  FaultPlan p;
  p.seed = Get<uint64_t>(j, "seed", 0, origin);
  const std::string clock = Get<std::string>(j, "clock", "lockstep", origin);
  if (clock != "lockstep" && clock != "realtime") {
    throw std::invalid_argument(
        fmt::format("{}: clock = \"{}\", expected lockstep or realtime", origin, clock));
  }
  p.clock = clock == "realtime" ? FaultPlan::Clock::kRealtime : FaultPlan::Clock::kLockstep;
  p.period_s = Get<double>(j, "period_s", 0.0, origin);
  const json rules = j.value("rules", json::array());
  for (size_t i = 0; i < rules.size(); ++i) {
    const json& jr = rules[i];
    const std::string where = fmt::format("{}: rules[{}]", origin, i);
    LinkRule r;
    r.from = Get<std::string>(jr, "from", "", where);
    r.to = Get<std::string>(jr, "to", "", where);
    r.topic = Get<std::string>(jr, "topic", "", where);
    r.delay_ms = Get<double>(jr, "delay_ms", 0.0, where);
    r.loss = Get<double>(jr, "loss", 0.0, where);
    r.duplicate = Get<double>(jr, "duplicate", 0.0, where);
    r.reorder = Get<double>(jr, "reorder", 0.0, where);
    r.start_s = Get<double>(jr, "start_s", 0.0, where);
    r.end_s = GetEnd(jr, where);
    r.origin = Get<std::string>(jr, "origin", where, where);
    if (jr.contains("jitter")) {
      const json& jj = jr.at("jitter");
      r.jitter.kind = KindFromName(Get<std::string>(jj, "distribution", "none", where), where);
      r.jitter.scale_ms = Get<double>(jj, "scale_ms", 0.0, where);
      r.jitter.shape = Get<double>(jj, "shape", 0.0, where);
    }
    if (jr.contains("burst_loss")) {
      const json& jb = jr.at("burst_loss");
      r.burst.enabled = true;
      r.burst.p_good_to_bad = Get<double>(jb, "p_good_to_bad", 0.0, where);
      r.burst.p_bad_to_good = Get<double>(jb, "p_bad_to_good", 0.0, where);
      r.burst.loss_good = Get<double>(jb, "loss_good", 0.0, where);
      r.burst.loss_bad = Get<double>(jb, "loss_bad", 1.0, where);
    }
    p.rules.push_back(std::move(r));
  }
  const json parts = j.value("partitions", json::array());
  for (size_t i = 0; i < parts.size(); ++i) {
    const std::string where = fmt::format("{}: partitions[{}]", origin, i);
    PartitionSpec s;
    s.nodes = Get<std::vector<std::string>>(parts[i], "nodes", {}, where);
    s.start_s = Get<double>(parts[i], "start_s", 0.0, where);
    s.end_s = Get<double>(parts[i], "end_s", 0.0, where);
    s.origin = Get<std::string>(parts[i], "origin", where, where);
    p.partitions.push_back(std::move(s));
  }
  ValidateFaultPlan(p);
  return p;
}

FaultPlan LoadFaultPlan(const std::string& path) {
  std::ifstream in(path);
  if (!in) {
    throw std::invalid_argument(
        fmt::format("faults: cannot open '{}': {}", path, std::strerror(errno)));
  }
  json j;
  try {
    j = json::parse(in);
  } catch (const json::exception& e) {
    throw std::invalid_argument(fmt::format("faults: '{}' is not valid JSON: {}", path, e.what()));
  }
  return FaultPlanFromJson(j, path);
}

}  // namespace dofc::transport
