#include "scenario/scenario_loader.hpp"

#include <fmt/format.h>
#include <fmt/ranges.h>
#include <google/protobuf/io/tokenizer.h>
#include <google/protobuf/io/zero_copy_stream_impl_lite.h>
#include <google/protobuf/text_format.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>
#include <string>
#include <system_error>
#include <tuple>
#include <utility>
#include <vector>

#include "model/chain.hpp"
#include "model/input_checks.hpp"
#include "model/input_error.hpp"
#include "model/matrix_market.hpp"
#include "transport/topic_names.hpp"

namespace dofc::scenario {

using google::protobuf::TextFormat;
using model::InputError;

struct LoadedScenario::Locations {
  TextFormat::ParseInfoTree tree;
  std::string text;  // The parsed text, to find the entries of `field: [a, b, ...]` lists.
};

LoadedScenario::LoadedScenario() : locations_(std::make_unique<Locations>()) {}
LoadedScenario::~LoadedScenario() = default;
LoadedScenario::LoadedScenario(LoadedScenario&&) noexcept = default;
LoadedScenario& LoadedScenario::operator=(LoadedScenario&&) noexcept = default;

namespace {

using ParseLocation = TextFormat::ParseLocation;

class SilentErrors : public google::protobuf::io::ErrorCollector {
 public:
  void AddError(int, google::protobuf::io::ColumnNumber, const std::string&) override {}
};

bool Before(const google::protobuf::io::Tokenizer::Token& t, const ParseLocation& at) {
  return t.line < at.line || (t.line == at.line && t.column < at.column);
}

// The 0-based line of every entry of a repeated scalar field, in order. ParseInfoTree records
// one location per occurrence of the field (`stations: 2` or a whole list `stations: [2, 9]`),
// so each occurrence starting at `occurrences[k]` is re-tokenized here: a list gives the line
// of each of its values, a single `field: value` the field's line.
std::vector<int> EntryLines(const std::string& text,
                            const std::vector<ParseLocation>& occurrences) {
  using google::protobuf::io::Tokenizer;
  std::vector<int> lines;
  google::protobuf::io::ArrayInputStream input(text.data(), static_cast<int>(text.size()));
  SilentErrors errors;
  Tokenizer tok(&input, &errors);
  tok.set_allow_f_after_float(true);  // As TextFormat::Parser tokenizes.
  tok.set_comment_style(Tokenizer::SH_COMMENT_STYLE);
  tok.set_require_space_after_number(false);
  tok.Next();
  auto is = [&tok](const char* symbol) {
    return tok.current().type == Tokenizer::TYPE_SYMBOL && tok.current().text == symbol;
  };
  for (const ParseLocation& at : occurrences) {
    while (tok.current().type != Tokenizer::TYPE_END && Before(tok.current(), at)) tok.Next();
    if (tok.current().type == Tokenizer::TYPE_END) break;
    const int field_line = tok.current().line;
    tok.Next();  // The field name.
    if (is(":")) tok.Next();
    if (!is("[")) {
      lines.push_back(field_line);
      continue;
    }
    tok.Next();
    while (tok.current().type != Tokenizer::TYPE_END && !is("]")) {
      lines.push_back(tok.current().line);
      if (is("-")) tok.Next();  // A negative number is two tokens.
      tok.Next();
      if (is(",")) tok.Next();
    }
  }
  return lines;
}

}  // namespace

std::string LoadedScenario::Where(const std::string& dotted, int index) const {
  const google::protobuf::Descriptor* desc = Scenario::descriptor();
  const TextFormat::ParseInfoTree* tree = &locations_->tree;
  int line = -1;
  std::stringstream parts(dotted);
  std::string name;
  std::vector<std::string> names;
  while (std::getline(parts, name, '.')) names.push_back(name);
  for (size_t i = 0; i < names.size() && tree != nullptr && desc != nullptr; ++i) {
    const google::protobuf::FieldDescriptor* field = desc->FindFieldByName(names[i]);
    if (field == nullptr) break;
    const bool last = i + 1 == names.size();
    if (last && field->is_repeated() && index >= 0 &&
        field->cpp_type() != google::protobuf::FieldDescriptor::CPPTYPE_MESSAGE) {
      std::vector<ParseLocation> occurrences;
      for (int k = 0; tree->GetLocation(field, k).line >= 0; ++k) {
        occurrences.push_back(tree->GetLocation(field, k));
      }
      const std::vector<int> lines = EntryLines(locations_->text, occurrences);
      if (static_cast<size_t>(index) < lines.size()) {
        line = lines[static_cast<size_t>(index)];
      } else if (!occurrences.empty()) {
        line = occurrences.front().line;
      }
      break;
    }
    const int at = field->is_repeated() ? (last && index >= 0 ? index : 0) : -1;
    const auto loc = tree->GetLocation(field, at);
    if (loc.line >= 0) {
      line = loc.line;
    } else if (last && field->is_repeated()) {
      const auto first = tree->GetLocation(field, 0);  // list syntax: the field's own line
      if (first.line >= 0) line = first.line;
    }
    if (last) break;
    tree = tree->GetTreeForNested(field, at);
    desc = field->message_type();
  }
  return line >= 0 ? fmt::format("{}:{}", path_, line + 1) : path_;
}

namespace {

class Collector : public google::protobuf::io::ErrorCollector {
 public:
  explicit Collector(std::string name) : name_(std::move(name)) {}
  void AddError(int line, google::protobuf::io::ColumnNumber column,
                const std::string& message) override {
    if (first_.empty()) {
      first_ = fmt::format("{}:{}:{}: {}", name_, line + 1, column + 1, message);
    }
  }
  void AddWarning(int, google::protobuf::io::ColumnNumber, const std::string&) override {}
  const std::string& first() const { return first_; }

 private:
  std::string name_;
  std::string first_;
};

model::SparseMatrix DenseToSparse(const google::protobuf::RepeatedField<double>& v, uint32_t n,
                                  const std::string& where, const char* what) {
  if (static_cast<uint64_t>(v.size()) != static_cast<uint64_t>(n) * n) {
    throw InputError(fmt::format("{}: structure.matrices.{}: got {} entries, expected {} ({}x{}, "
                                 "row-major)",
                                 where, what, v.size(), static_cast<uint64_t>(n) * n, n, n));
  }
  Eigen::MatrixXd a(n, n);
  for (uint32_t i = 0; i < n; ++i) {
    for (uint32_t j = 0; j < n; ++j) a(i, j) = v[static_cast<int>(i * n + j)];
  }
  return a.sparseView(0.0, 0.0);
}

std::string Resolve(const LoadedScenario& s, const std::string& file) {
  const std::filesystem::path p(file);
  return p.is_absolute() ? file : (std::filesystem::path(s.directory()) / p).string();
}

model::Structure BuildStructure(const LoadedScenario& s) {
  const Scenario& sc = s.proto();
  if (!sc.has_structure() || sc.structure().source_case() == Structure::SOURCE_NOT_SET) {
    throw InputError(fmt::format(
        "{}: structure is missing: add structure {{ chain {{ ... }} }}, structure {{ matrix_market "
        "{{ mass: \"M.mtx\" stiffness: \"K.mtx\" }} }} or structure {{ matrices {{ ... }} }}",
        s.path()));
  }
  const Structure& st = sc.structure();
  model::Structure out;
  switch (st.source_case()) {
    case Structure::kChain: {
      const Chain& c = st.chain();
      model::ChainSpec spec;
      spec.dof = c.dof();
      spec.masses.assign(c.masses().begin(), c.masses().end());
      spec.springs.assign(c.springs().begin(), c.springs().end());
      switch (c.boundary()) {
        case Chain::FIXED_FIXED:
          spec.boundary = model::ChainSpec::Boundary::kFixedFixed;
          break;
        case Chain::FIXED_FREE:
          spec.boundary = model::ChainSpec::Boundary::kFixedFree;
          break;
        case Chain::FREE_FREE:
          spec.boundary = model::ChainSpec::Boundary::kFreeFree;
          break;
        default:
          throw InputError(fmt::format(
              "{}: structure.chain.boundary is missing: expected FIXED_FIXED, FIXED_FREE or "
              "FREE_FREE",
              s.Where("structure.chain")));
      }
      // The counts are checked here, not only in MakeChain, so the message points at the list.
      const Eigen::Index n = c.dof() > 0 ? Eigen::Index{c.dof()}
                                         : (c.masses_size() > 1 ? c.masses_size() : 0);
      if (n > 0 && c.masses_size() > 1 && c.masses_size() != n) {
        throw InputError(fmt::format(
            "{}: structure.chain.masses: got {} masses, expected {} (dof {}); give one mass per "
            "DOF, or a single value for all",
            s.Where("structure.chain.masses"), c.masses_size(), n, n));
      }
      const Eigen::Index springs = n > 0 ? model::SpringCount(n, spec.boundary) : 0;
      if (springs > 0 && c.springs_size() > 1 && c.springs_size() != springs) {
        throw InputError(fmt::format(
            "{}: structure.chain.springs: got {} springs, expected {} for {} masses {}; give one "
            "spring per link from the first end, or a single value for all",
            s.Where("structure.chain.springs"), c.springs_size(), springs, n,
            model::BoundaryName(spec.boundary)));
      }
      try {
        out = model::MakeChain(spec);
      } catch (const InputError& e) {
        throw InputError(fmt::format("{}: structure.chain: {}", s.Where("structure.chain"), e.what()));
      }
      // Later checks of the structure (ValidateStructure, the modal solver) name its source.
      out.source = fmt::format("{} ({})", s.Where("structure.chain"), out.source);
      break;
    }
    case Structure::kMatrixMarket: {
      const MatrixMarket& mm = st.matrix_market();
      if (mm.mass().empty() || mm.stiffness().empty()) {
        throw InputError(fmt::format(
            "{}: structure.matrix_market needs both mass and stiffness file names",
            s.Where("structure.matrix_market")));
      }
      // Errors name the scenario entry as well as the file: "s.pbtxt:3: ...mass: M.mtx:7: ...".
      auto read = [&s](const std::string& file, const std::string& field) {
        const std::string where = s.Where("structure.matrix_market." + field);
        const std::string path = Resolve(s, file);
        std::error_code error;
        if (!std::filesystem::exists(path, error)) {
          throw InputError(fmt::format(
              "{}: structure.matrix_market.{}: file '{}' does not exist (relative paths are "
              "resolved against the scenario's directory '{}'); fix the path or write the file",
              where, field, path, s.directory()));
        }
        try {
          return model::ReadMatrixMarket(path);
        } catch (const InputError& e) {
          throw InputError(
              fmt::format("{}: structure.matrix_market.{}: {}", where, field, e.what()));
        }
      };
      out.mass = read(mm.mass(), "mass");
      out.stiffness = read(mm.stiffness(), "stiffness");
      if (!mm.damping().empty()) out.damping = read(mm.damping(), "damping");
      out.source = fmt::format("{} (M {}, K {}{})", s.Where("structure.matrix_market"), mm.mass(),
                               mm.stiffness(),
                               mm.damping().empty() ? "" : ", D " + mm.damping());
      break;
    }
    case Structure::kMatrices: {
      const DenseMatrices& d = st.matrices();
      if (d.dof() == 0) {
        throw InputError(fmt::format(
            "{}: structure.matrices.dof is missing or 0; give the number of DOF (the matrices are "
            "dof x dof, row-major)",
            s.Where("structure.matrices")));
      }
      out.mass = DenseToSparse(d.mass(), d.dof(), s.Where("structure.matrices.mass"), "mass");
      out.stiffness = DenseToSparse(d.stiffness(), d.dof(),
                                    s.Where("structure.matrices.stiffness"), "stiffness");
      if (d.damping_size() > 0) {
        out.damping =
            DenseToSparse(d.damping(), d.dof(), s.Where("structure.matrices.damping"), "damping");
      }
      out.source = fmt::format("{} (inline matrices)", s.Where("structure.matrices"));
      break;
    }
    default:
      break;
  }
  out.name = sc.name().empty() ? out.name : sc.name();
  if (out.source.empty()) out.source = s.path();

  // Damping: at most one model. The message lists every one given and points at the second.
  std::vector<std::pair<std::string, std::string>> models;  // Field, where.
  auto given = [&](bool has, const std::string& field) {
    if (has) models.emplace_back(field, s.Where("structure." + field));
  };
  given(st.has_modal_damping(), "modal_damping");
  given(st.modal_damping_ratios_size() > 0, "modal_damping_ratios");
  given(st.has_rayleigh(), "rayleigh");
  given(out.damping.has_value(),
        st.has_matrix_market() ? "matrix_market.damping" : "matrices.damping");
  if (models.size() > 1) {
    std::vector<std::string> listed;
    for (const auto& [field, where] : models) {
      listed.push_back(fmt::format("{} ({})", field, where));
    }
    throw InputError(fmt::format(
        "{}: structure: more than one damping model: {}; keep one of modal_damping, "
        "modal_damping_ratios, rayleigh or an explicit damping matrix",
        models[1].second, fmt::join(listed, ", ")));
  }
  auto& dm = out.damping_model;
  if (st.has_modal_damping()) {
    dm.kind = model::DampingModel::Kind::kModal;
    dm.ratios = {st.modal_damping()};
  } else if (st.modal_damping_ratios_size() > 0) {
    dm.kind = model::DampingModel::Kind::kModal;
    dm.ratios.assign(st.modal_damping_ratios().begin(), st.modal_damping_ratios().end());
  } else if (st.has_rayleigh()) {
    dm.kind = model::DampingModel::Kind::kRayleigh;
    dm.alpha_per_s = st.rayleigh().alpha();
    dm.beta_s = st.rayleigh().beta();
  } else if (out.damping) {
    dm.kind = model::DampingModel::Kind::kExplicit;
  }
  return out;
}

}  // namespace

LoadedScenario ParseScenario(const std::string& text, const std::string& name,
                             const std::string& directory) {
  LoadedScenario out;
  out.path_ = name;
  out.directory_ = directory;
  TextFormat::Parser parser;
  Collector errors(name);
  parser.RecordErrorsTo(&errors);
  parser.WriteLocationsTo(&out.locations_->tree);
  out.locations_->text = text;
  if (!parser.ParseFromString(text, &out.proto_)) {
    throw InputError(fmt::format("{} (scenario syntax; schema idl/scenario.proto)", errors.first()));
  }
  return out;
}

LoadedScenario LoadScenario(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    throw InputError(fmt::format("Scenario: cannot open '{}': {}", path, std::strerror(errno)));
  }
  std::stringstream text;
  text << in.rdbuf();
  const std::filesystem::path p(path);
  return ParseScenario(text.str(), path, p.has_parent_path() ? p.parent_path().string() : ".");
}

design::DesignProblem ToDesignProblem(const LoadedScenario& s, bool require_targets) {
  const Scenario& sc = s.proto();
  design::DesignProblem p;
  p.structure = BuildStructure(s);
  const Eigen::Index big_n = p.structure.dof();

  const Pairs& pairs = sc.pairs();
  if (pairs.stations_size() > 0 && pairs.place() > 0) {
    throw InputError(fmt::format("{}: pairs: give stations or place, not both", s.Where("pairs")));
  }
  std::set<uint32_t> seen;
  for (int i = 0; i < pairs.stations_size(); ++i) {
    const uint32_t st = pairs.stations(i);
    if (st < 1 || st > big_n) {
      throw InputError(fmt::format(
          "{}: pairs.stations[{}] = {} is out of range 1..{} (stations are 1-based DOF indices of "
          "a {}-DOF structure)",
          s.Where("pairs.stations", i), i + 1, st, big_n, big_n));
    }
    if (!seen.insert(st).second) {
      throw InputError(fmt::format("{}: pairs.stations[{}] = {} is repeated; one S/A pair per "
                                   "station",
                                   s.Where("pairs.stations", i), i + 1, st));
    }
    p.stations.push_back(static_cast<int>(st));
  }
  p.place = pairs.place();
  if (p.stations.empty() && p.place == 0) {
    throw InputError(fmt::format(
        "{}: pairs are missing: add pairs {{ stations: [2, 9] }} or pairs {{ place: 2 }}",
        s.path()));
  }
  if (p.place > big_n) {
    throw InputError(fmt::format(
        "{}: pairs.place = {} but the structure has {} DOF; place at most {} pairs",
        s.Where("pairs.place"), p.place, big_n, big_n));
  }
  p.criterion = pairs.criterion() == THESIS ? design::Criterion::kThesis
                                             : design::Criterion::kConditioning;
  p.closed_loop.pair_mass_kg =
      model::CheckPairMassKg(pairs.mass(), p.structure.mass.diagonal().sum(),
                             {s.Where("pairs.mass"), "pairs.mass"});

  const Design& d = sc.design();
  const auto n = static_cast<int>(p.stations.empty() ? p.place : p.stations.size());
  auto take = [&](const google::protobuf::RepeatedField<double>& v, const char* field,
                  std::vector<double>& out, bool strict) {
    if (v.empty()) return;
    if (v.size() != n) {
      throw InputError(fmt::format("{}: design.{}: got {} entries, expected {} (one per pair)",
                                   s.Where(std::string("design.") + field), field, v.size(), n));
    }
    const std::string dotted = std::string("design.") + field;
    for (int i = 0; i < v.size(); ++i) {
      model::CheckNonNegative(v[i], {s.Where(dotted, i), fmt::format("{}[{}]", dotted, i + 1)}, "",
                              model::kMaxBandwidthPerS, strict);
    }
    out.assign(v.begin(), v.end());
  };
  take(d.added_damping(), "added_damping", p.added_damping, true);
  take(d.rate_diag(), "rate_diag", p.rate_diag, true);
  // A zero Omega-bar entry is meaningful: no displacement feedback on that mode.
  take(d.displacement_diag(), "displacement_diag", p.displacement_diag, false);
  if (require_targets && p.added_damping.empty() == p.rate_diag.empty()) {
    throw InputError(fmt::format(
        "{}: design needs exactly one of added_damping (ratios) or rate_diag (Lambda*)",
        s.Where("design")));
  }
  if (d.has_residual_modes()) p.residual_modes = d.residual_modes();
  if (d.has_max_condition()) p.max_condition = d.max_condition();
  if (!d.communication().empty()) {
    p.communication = d.communication();
    p.communication_origin =
        fmt::format("{}: design.communication", s.Where("design.communication"));
  }
  auto checked = [&s](double value, const std::string& dotted, const char* unit, double max) {
    return model::CheckNonNegative(value, {s.Where(dotted), dotted}, unit, max);
  };
  p.closed_loop.sensor_lag_beta_per_s =
      checked(d.sensor_lag_beta(), "design.sensor_lag_beta", "1/s", model::kMaxBandwidthPerS);
  p.closed_loop.actuator.beta1_per_s =
      checked(d.actuator().beta1(), "design.actuator.beta1", "1/s", model::kMaxBandwidthPerS);
  p.closed_loop.actuator.beta2_per_s2 =
      checked(d.actuator().beta2(), "design.actuator.beta2", "1/s^2",
              model::kMaxBandwidthPerS * model::kMaxBandwidthPerS);
  p.closed_loop.actuator.compensated = d.actuator().compensated();
  checked(d.actuator().saturation(), "design.actuator.saturation", "N", 1e300);
  if (d.has_max_condition()) {
    model::CheckNonNegative(d.max_condition(),
                            {s.Where("design.max_condition"), "design.max_condition"}, "",
                            1e300, /*strict=*/true);
  }
  p.stations_origin = "pairs.stations";
  ValidateRecording(s);
  if (!require_targets) return p;
  try {
    design::ValidateProblem(p);
  } catch (const InputError& e) {
    throw InputError(fmt::format("{}: {}", s.Where("design"), e.what()));
  }
  return p;
}

void ValidateRecording(const LoadedScenario& s) {
  const Recording& r = s.proto().recording();
  if (!r.encoding().empty() && r.encoding() != "protobuf" && r.encoding() != "cdr") {
    throw InputError(fmt::format("{}: recording.encoding: '{}' is not protobuf or cdr",
                                 s.Where("recording.encoding"), r.encoding()));
  }
  if (!r.compression().empty() && r.compression() != "zstd" && r.compression() != "lz4" &&
      r.compression() != "none") {
    throw InputError(fmt::format("{}: recording.compression: '{}' is not zstd, lz4 or none",
                                 s.Where("recording.compression"), r.compression()));
  }
  for (int i = 0; i < r.topics_size(); ++i) {
    if (std::none_of(std::begin(transport::kAllTopics), std::end(transport::kAllTopics),
                     [&](const char* t) { return r.topics(i) == t; })) {
      throw InputError(fmt::format("{}: recording.topics[{}] = '{}' is not a dofc topic (dofc/"
                                   "sensor, measurement, command, gain, status, plant_state)",
                                   s.Where("recording.topics", i), i + 1, r.topics(i)));
    }
  }
  // 0: the default; NaN and inf passed the former "< 0" test.
  for (const auto& [field, value, unit] :
       {std::tuple{"recording.split_size_mb", r.split_size_mb(), "MB"},
        std::tuple{"recording.split_duration_s", r.split_duration_s(), "s"},
        std::tuple{"recording.chunk_kb", r.chunk_kb(), "KiB"},
        std::tuple{"recording.chunk_ms", r.chunk_ms(), "ms"},
        std::tuple{"trajectory.max_size_mb", s.proto().trajectory().max_size_mb(), "MiB"}}) {
    model::CheckNonNegative(value, {s.Where(field), field}, unit);
  }
}

const char* DefaultScenarioText() {
  return R"pb(name: "ex21"
description: "Thesis Example 2.1: simply supported shear beam, 10 unit masses, springs 10"
structure {
  chain { dof: 10 masses: [1] springs: [10] boundary: FIXED_FIXED }
  modal_damping: 0.005
}
pairs { stations: [2, 9] }
design { added_damping: [0.05, 0.025] }
initial { thesis_step: true }
run { mode: LOCKSTEP rate_hz: 100 duration_s: 30 }
)pb";
}

}  // namespace dofc::scenario
