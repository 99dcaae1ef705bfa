#include "testbed/node_summaries.hpp"

#include <fmt/format.h>

#include <cerrno>
#include <cstring>
#include <fstream>
#include <limits>
#include <type_traits>
#include <utility>

#include "transport/node_names.hpp"

namespace dofc::nodes {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

template <typename T>
struct IsOptional : std::false_type {};
template <typename T>
struct IsOptional<std::optional<T>> : std::true_type {};
template <typename T>
struct IsVector : std::false_type {};
template <typename T>
struct IsVector<std::vector<T>> : std::true_type {};

// What a value of type T must be, in the words of the error messages.
template <typename T>
std::string Expected() {
  if constexpr (std::is_same_v<T, bool>) {
    return "boolean";
  } else if constexpr (std::is_same_v<T, std::string>) {
    return "string";
  } else if constexpr (std::is_floating_point_v<T>) {
    return "number";
  } else if constexpr (std::is_unsigned_v<T>) {
    return "unsigned integer";
  } else if constexpr (std::is_integral_v<T>) {
    return "integer";
  } else if constexpr (std::is_same_v<T, json>) {
    return "any value";
  } else if constexpr (IsOptional<T>::value) {
    return Expected<typename T::value_type>() + " or null";
  } else if constexpr (IsVector<T>::value) {
    return "array of " + Expected<typename T::value_type>();
  } else {
    return "object";
  }
}

// What `v` is, in the same words.
std::string Got(const json& v) {
  switch (v.type()) {
    case json::value_t::number_unsigned:
      return "unsigned integer";
    case json::value_t::number_integer:
      return v.get<int64_t>() < 0 ? "negative integer" : "integer";
    case json::value_t::number_float:
      return "floating-point number";
    default:
      return v.type_name();
  }
}

template <typename T>
[[noreturn]] void WrongType(const json& v) {
  throw SummaryKeyError("", fmt::format("got {}, expected {}", Got(v), Expected<T>()));
}

// `v` into the integer `out`, or SummaryKeyError when it is not an integer in T's range.
template <typename T>
void ConvertInteger(const json& v, T& out) {
  if (!v.is_number_integer()) WrongType<T>(v);
  bool fits = false;
  if (v.is_number_unsigned()) {
    fits = v.get<uint64_t>() <= static_cast<uint64_t>(std::numeric_limits<T>::max());
  } else if (const auto i = v.get<int64_t>(); i >= 0) {
    fits = static_cast<uint64_t>(i) <= static_cast<uint64_t>(std::numeric_limits<T>::max());
  } else {
    if constexpr (std::is_unsigned_v<T>) WrongType<T>(v);  // "got negative integer"
    fits = i >= static_cast<int64_t>(std::numeric_limits<T>::min());
  }
  if (!fits) {
    throw SummaryKeyError(
        "", fmt::format("got {}, expected {} in [{}, {}]", v.dump(), Expected<T>(),
                        std::numeric_limits<T>::min(), std::numeric_limits<T>::max()));
  }
  out = v.get<T>();
}

// Converters: `v` into `out`, or SummaryKeyError (its key relative to `v`).
// The templates first, so that each finds the others (optional<vector<int>>, vector<struct>).
template <typename T>
void Convert(const json& v, T& out);
template <typename T>
void Convert(const json& v, std::optional<T>& out);
template <typename T>
void Convert(const json& v, std::vector<T>& out);

void Convert(const json& v, bool& out) {
  if (!v.is_boolean()) WrongType<bool>(v);
  out = v.get<bool>();
}

void Convert(const json& v, std::string& out) {
  if (!v.is_string()) WrongType<std::string>(v);
  out = v.get<std::string>();
}

void Convert(const json& v, double& out) {
  if (!v.is_number()) WrongType<double>(v);
  out = v.get<double>();
}

void Convert(const json& v, json& out) { out = v; }

// An integer of T's range, or one of the summary structs (their from_json, found by ADL).
template <typename T>
void Convert(const json& v, T& out) {
  if constexpr (std::is_class_v<T>) {
    from_json(v, out);
  } else {
    static_assert(std::is_integral_v<T>, "a summary member of a type Convert does not know");
    ConvertInteger(v, out);
  }
}

template <typename T>
void Convert(const json& v, std::optional<T>& out) {
  if (v.is_null()) {
    out.reset();
    return;
  }
  T value{};
  try {
    Convert(v, value);
  } catch (const SummaryKeyError& e) {
    if (!e.key().empty()) throw;
    WrongType<std::optional<T>>(v);
  }
  out = std::move(value);
}

template <typename T>
void Convert(const json& v, std::vector<T>& out) {
  if (!v.is_array()) WrongType<std::vector<T>>(v);
  out.assign(v.size(), T{});
  for (size_t i = 0; i < v.size(); ++i) {
    try {
      Convert(v[i], out[i]);
    } catch (const SummaryKeyError& e) {
      throw e.Within(fmt::format("[{}]", i));
    }
  }
}

// The keys of one object: Fields f(j); f("steps", s.steps); … (SummaryKeyError with the key).
class Fields {
 public:
  explicit Fields(const json& j) : j_(j) {
    if (!j_.is_object()) throw SummaryKeyError("", fmt::format("got {}, expected object", Got(j_)));
  }

  template <typename T>
  void operator()(const char* key, T& out) const {
    const auto it = j_.find(key);
    if (it == j_.end()) {
      throw SummaryKeyError(key, fmt::format("missing, expected {}", Expected<T>()));
    }
    try {
      Convert(*it, out);
    } catch (const SummaryKeyError& e) {
      throw e.Within(key);
    }
  }

 private:
  const json& j_;
};

// A member as JSON: optionals as their value or null, the rest as nlohmann converts them.
template <typename T>
json ValueJson(const T& v) {
  if constexpr (IsOptional<T>::value) {
    return NullableJson(v);
  } else {
    return json(v);
  }
}

// Reads `file` written by the node `node`: parsed once, then from_json.
template <typename T>
T ReadSummary(const fs::path& file, const std::string& node) {
  const std::string hint =
      fmt::format("the {} node wrote a damaged summary — see {}.log", node, node);
  std::ifstream in(file);
  if (!in) {
    throw SummaryError(
        fmt::format("{}: cannot be read ({}); the {} node wrote no summary — see "
                    "{}.log",
                    file.string(), std::strerror(errno), node, node));
  }
  json j;
  try {
    j = json::parse(in);
  } catch (const json::parse_error& e) {
    // "[json.exception.parse_error.101] parse error at …": the text after the tag.
    std::string what = e.what();
    if (const auto tag = what.find("] "); what.starts_with("[json.") && tag != std::string::npos) {
      what.erase(0, tag + 2);
    }
    throw SummaryError(fmt::format("{}: not JSON: {}; {}", file.string(), what, hint));
  }
  try {
    return j.get<T>();
  } catch (const SummaryKeyError& e) {
    throw SummaryError(fmt::format("{}: {}; {}", file.string(), e.what(), hint));
  }
}

std::string KeyMessage(const std::string& key, const std::string& problem) {
  return key.empty() ? problem : fmt::format("key `{}`: {}", key, problem);
}

}  // namespace

SummaryKeyError::SummaryKeyError(std::string key, std::string problem)
    : SummaryError(KeyMessage(key, problem)), key_(std::move(key)), problem_(std::move(problem)) {}

SummaryKeyError SummaryKeyError::Within(const std::string& outer) const {
  if (key_.empty()) return SummaryKeyError(outer, problem_);
  return SummaryKeyError(key_.starts_with('[') ? outer + key_ : outer + "." + key_, problem_);
}

// One key list per struct, for both directions (nlohmann's NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE
// pattern, with Fields' validation instead of json::at): KeysToJson(j, s) sets the keys of `s`
// in `j`; KeysFromJson(f, s) reads them. Each key is named as the member it holds.
#define DOFC_KEY_TO(member) j[#member] = ValueJson(s.member);
#define DOFC_KEY_FROM(member) f(#member, s.member);
#define DOFC_SUMMARY_KEYS(Type, ...)                                      \
  void KeysToJson(json& j, const Type& s) {                               \
    NLOHMANN_JSON_EXPAND(NLOHMANN_JSON_PASTE(DOFC_KEY_TO, __VA_ARGS__))   \
  }                                                                       \
  void KeysFromJson(const Fields& f, Type& s) {                           \
    NLOHMANN_JSON_EXPAND(NLOHMANN_JSON_PASTE(DOFC_KEY_FROM, __VA_ARGS__)) \
  }
// A struct that is exactly its keys.
#define DOFC_SUMMARY(Type, ...)          \
  namespace {                            \
  DOFC_SUMMARY_KEYS(Type, __VA_ARGS__)   \
  }                                      \
  void to_json(json& j, const Type& s) { \
    j = json::object();                  \
    KeysToJson(j, s);                    \
  }                                      \
  void from_json(const json& j, Type& s) { KeysFromJson(Fields(j), s); }

// plant.json ----------------------------------------------------------------------------------

DOFC_SUMMARY(TrajectoryFileSummary, path, status, rows, bytes, last_step, max_bytes, stalls, error)
DOFC_SUMMARY(CommandEpochSummary, epoch, first_step, all_pairs_step)
DOFC_SUMMARY(CommandEventSummary, step, station, event)
DOFC_SUMMARY(CommandCountsSummary, latency_us, late_latency_us, latency_histogram_us, late, missing,
             held, stale, too_old, untimed_commands, command_age_steps_histogram, epochs, events)
DOFC_SUMMARY(InterlockSummary, tripped, kind, reason, step, pair, initial_energy, max_energy_ratio,
             max_force, action)
DOFC_SUMMARY(StepWindowSummary, behind, ahead)
DOFC_SUMMARY(CommandValidationSummary, max_force_n, command_step_window)
DOFC_SUMMARY(ScheduleSummary, policy, overruns, after_deadline, slips, slipped_ms, max_behind_ms)

// `commands` is not a key: the collector's keys are plant.json's own.
namespace {
DOFC_SUMMARY_KEYS(PlantSummary, mode, rate_hz, steps, interrupted, stop_reason, trajectory,
                  write_failures, interlock, saturated, overruns, schedule, unconverged_steps,
                  integrator, plant_threads, helper_share, reaction, realtime_priority, watchdog_s,
                  max_age_steps, injection, dds_sample_lost, command_authority, refused,
                  refused_writers, validation, secure, security, dds_sample_rejected)
}  // namespace

void to_json(json& j, const PlantSummary& s) {
  j = s.commands;
  KeysToJson(j, s);
}

void from_json(const json& j, PlantSummary& s) {
  const Fields f(j);
  from_json(j, s.commands);
  KeysFromJson(f, s);
}

// sa-<station>.json ---------------------------------------------------------------------------

DOFC_SUMMARY(PairTermsSummary, fresh, held, left_out)
DOFC_SUMMARY(PairCountsSummary, commands, silent_cycles, terms, term_age_steps_histogram,
             max_age_steps, epoch)

// `counts` is not a key (the controller's keys are the file's own); `listens_to` is "all" or
// the stations.
namespace {
DOFC_SUMMARY_KEYS(PairSummary, name, write_failures, peer_writers_matched, measurement_samples,
                  rows_needing_unheard_stations, dds_sample_lost, refused, refused_writers,
                  injection)
}  // namespace

void to_json(json& j, const PairSummary& s) {
  j = s.counts;
  KeysToJson(j, s);
  j["listens_to"] = ListensToJson(s.listens_to);
}

void from_json(const json& j, PairSummary& s) {
  const Fields f(j);
  from_json(j, s.counts);
  KeysFromJson(f, s);
  json listens;
  f("listens_to", listens);
  if (listens == "all") {
    s.listens_to.reset();
  } else if (listens.is_array()) {
    s.listens_to.emplace();
    f("listens_to", *s.listens_to);
  } else {
    throw SummaryKeyError(
        "listens_to", fmt::format("got {}, expected \"all\" or array of integer", Got(listens)));
  }
}

// coordinator.json ----------------------------------------------------------------------------

DOFC_SUMMARY(GainEpochSummary, epoch, stations, activation_step, reason, method, certified,
             design_ms, published_wall_ns)
DOFC_SUMMARY(NodeDetectionSummary, node, event, plant_step, wall_ns)
DOFC_SUMMARY(CoordinatorSummary, epochs, detections, contingencies_precomputed, refused,
             refused_writers, contingencies_ms, status_lease_s)

#undef DOFC_SUMMARY
#undef DOFC_SUMMARY_KEYS
#undef DOFC_KEY_FROM
#undef DOFC_KEY_TO

json ListensToJson(const std::optional<std::vector<int>>& listens_to) {
  return listens_to ? json(*listens_to) : json("all");
}

// Files ---------------------------------------------------------------------------------------

void WriteSummary(const fs::path& file, const json& summary) {
  std::ofstream(file) << summary.dump(2) << '\n';
}

PlantSummary ReadPlantSummary(const fs::path& file) {
  return ReadSummary<PlantSummary>(file, transport::kPlantNode);
}

PairSummary ReadPairSummary(const fs::path& file) {
  return ReadSummary<PairSummary>(file, file.stem().string());
}

CoordinatorSummary ReadCoordinatorSummary(const fs::path& file) {
  return ReadSummary<CoordinatorSummary>(file, transport::kCoordinatorNode);
}

}  // namespace dofc::nodes
