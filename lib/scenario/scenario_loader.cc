#include "scenario/scenario_loader.hpp"

#include <fmt/format.h>
#include <fmt/ranges.h>
#include <google/protobuf/io/tokenizer.h>
#include <google/protobuf/text_format.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

#include "model/chain.hpp"
#include "model/input_error.hpp"
#include "model/matrix_market.hpp"

namespace dofc::scenario {

using google::protobuf::TextFormat;
using model::InputError;

struct LoadedScenario::Locations {
  TextFormat::ParseInfoTree tree;
};

LoadedScenario::LoadedScenario() : locations_(std::make_unique<Locations>()) {}
LoadedScenario::~LoadedScenario() = default;
LoadedScenario::LoadedScenario(LoadedScenario&&) noexcept = default;
LoadedScenario& LoadedScenario::operator=(LoadedScenario&&) noexcept = default;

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
      try {
        out = model::MakeChain(spec);
      } catch (const InputError& e) {
        throw InputError(fmt::format("{}: structure.chain: {}", s.Where("structure.chain"), e.what()));
      }
      break;
    }
    case Structure::kMatrixMarket: {
      const MatrixMarket& mm = st.matrix_market();
      if (mm.mass().empty() || mm.stiffness().empty()) {
        throw InputError(fmt::format(
            "{}: structure.matrix_market needs both mass and stiffness file names",
            s.Where("structure.matrix_market")));
      }
      out.mass = model::ReadMatrixMarket(Resolve(s, mm.mass()));
      out.stiffness = model::ReadMatrixMarket(Resolve(s, mm.stiffness()));
      if (!mm.damping().empty()) out.damping = model::ReadMatrixMarket(Resolve(s, mm.damping()));
      out.source = fmt::format("{} (M {}, K {}{})", s.path(), mm.mass(), mm.stiffness(),
                               mm.damping().empty() ? "" : ", D " + mm.damping());
      break;
    }
    case Structure::kMatrices: {
      const DenseMatrices& d = st.matrices();
      const std::string where = s.Where("structure.matrices");
      if (d.dof() == 0) {
        throw InputError(fmt::format("{}: structure.matrices.dof is missing or 0", where));
      }
      out.mass = DenseToSparse(d.mass(), d.dof(), where, "mass");
      out.stiffness = DenseToSparse(d.stiffness(), d.dof(), where, "stiffness");
      if (d.damping_size() > 0) out.damping = DenseToSparse(d.damping(), d.dof(), where, "damping");
      out.source = fmt::format("{} (inline matrices)", s.path());
      break;
    }
    default:
      break;
  }
  out.name = sc.name().empty() ? out.name : sc.name();
  if (out.source.empty()) out.source = s.path();

  // Damping: at most one model.
  const int models = (st.has_modal_damping() ? 1 : 0) + (st.modal_damping_ratios_size() > 0) +
                     (st.has_rayleigh() ? 1 : 0) + (out.damping ? 1 : 0);
  if (models > 1) {
    throw InputError(fmt::format(
        "{}: structure: more than one damping model (modal_damping, modal_damping_ratios, "
        "rayleigh, explicit D); keep one",
        s.Where("structure")));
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
    throw InputError(fmt::format("{}: pairs.place = {} but the structure has {} DOF",
                                 s.Where("pairs.place"), p.place, big_n));
  }
  p.criterion = pairs.criterion() == CONDITIONING ? design::Criterion::kConditioning
                                                   : design::Criterion::kThesis;
  p.closed_loop.pair_mass_kg = pairs.mass();

  const Design& d = sc.design();
  const auto n = static_cast<int>(p.stations.empty() ? p.place : p.stations.size());
  auto take = [&](const google::protobuf::RepeatedField<double>& v, const char* field,
                  std::vector<double>& out) {
    if (v.empty()) return;
    if (v.size() != n) {
      throw InputError(fmt::format("{}: design.{}: got {} entries, expected {} (one per pair)",
                                   s.Where(std::string("design.") + field), field, v.size(), n));
    }
    out.assign(v.begin(), v.end());
  };
  take(d.added_damping(), "added_damping", p.added_damping);
  take(d.rate_diag(), "rate_diag", p.rate_diag);
  take(d.displacement_diag(), "displacement_diag", p.displacement_diag);
  if (require_targets && p.added_damping.empty() == p.rate_diag.empty()) {
    throw InputError(fmt::format(
        "{}: design needs exactly one of added_damping (ratios) or rate_diag (Lambda*)",
        s.Where("design")));
  }
  if (d.has_residual_modes()) p.residual_modes = d.residual_modes();
  if (d.has_max_condition()) p.max_condition = d.max_condition();
  p.closed_loop.sensor_lag_beta_per_s = d.sensor_lag_beta();
  p.closed_loop.actuator.beta1_per_s = d.actuator().beta1();
  p.closed_loop.actuator.beta2_per_s2 = d.actuator().beta2();
  p.closed_loop.actuator.compensated = d.actuator().compensated();
  p.stations_origin = "pairs.stations";
  if (!require_targets) return p;
  try {
    design::ValidateProblem(p);
  } catch (const InputError& e) {
    throw InputError(fmt::format("{}: {}", s.path(), e.what()));
  }
  return p;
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
