#include "design/design_report.hpp"

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <algorithm>
#include <cmath>

namespace dofc::design {
namespace {

using nlohmann::json;

json Matrix(const Eigen::MatrixXd& a) {
  json rows = json::array();
  for (Eigen::Index i = 0; i < a.rows(); ++i) {
    json row = json::array();
    for (Eigen::Index j = 0; j < a.cols(); ++j) row.push_back(a(i, j));
    rows.push_back(row);
  }
  return rows;
}

json Vector(const Eigen::VectorXd& v) {
  json out = json::array();
  for (Eigen::Index i = 0; i < v.size(); ++i) out.push_back(v(i));
  return out;
}

json Poles(const std::vector<ClosedLoopPole>& poles) {
  json out = json::array();
  for (const auto& p : poles) {
    out.push_back({{"mode", p.mode > 0 ? json(p.mode) : json(nullptr)},
                   {"damping_ratio", p.damping_ratio},
                   {"frequency", p.frequency_rad_s},
                   {"real_part", p.lambda.real()},
                   {"imag_part", p.lambda.imag()},
                   {"real", p.real}});
  }
  return out;
}

std::string DampingName(const model::DampingModel& d) {
  switch (d.kind) {
    case model::DampingModel::Kind::kNone:
      return "none";
    case model::DampingModel::Kind::kModal:
      return d.ratios.size() == 1 ? fmt::format("modal, xi = {:g} for every mode", d.ratios[0])
                                  : fmt::format("modal, xi = [{:g}]", fmt::join(d.ratios, ", "));
    case model::DampingModel::Kind::kRayleigh:
      return fmt::format("Rayleigh, alpha = {:g} 1/s, beta = {:g} s", d.alpha_per_s, d.beta_s);
    case model::DampingModel::Kind::kExplicit:
      return "explicit matrix D";
  }
  return "?";
}

json SampledToJson(const SampledCertificate* c) {
  if (c == nullptr) return nullptr;
  json worst = nullptr;
  if (!c->stable) {
    worst = {{"mode", c->worst.mode > 0 ? json(c->worst.mode) : json(nullptr)},
             {"frequency", c->worst.frequency_rad_s},
             {"share", c->worst.share},
             {"pole_frequency", c->worst_pole_frequency_rad_s},
             {"pole_damping_ratio", c->worst_pole_damping_ratio}};
  }
  return {{"rate_hz", c->rate_hz},
          {"spectral_radius",
           std::isfinite(c->spectral_radius) ? json(c->spectral_radius) : json(nullptr)},
          {"stable", c->stable},
          {"delay_steps", c->delay_steps},
          {"states", c->dim},
          {"worst_mode", worst},
          {"fixes", c->fixes}};
}

// Damping ratio and frequency of the first `count` structural modes' poles.
std::vector<std::pair<double, double>> Oscillatory(const ClosedLoop& loop, size_t count) {
  std::vector<std::pair<double, double>> out;
  for (const auto& pole : loop.modes) {
    if (out.size() == count) break;
    out.push_back({pole.damping_ratio, pole.frequency_rad_s});
  }
  return out;
}

// Per mode: this graph's damping, the full law's and the decentralized law's; the targeted
// modes and then up to 3 residual ones (spillover).
json CommunicationModes(const DesignResult& r) {
  const size_t n = r.stations.size();
  const size_t count = n + 3;
  const auto here = Oscillatory(r.closed_loop, count);
  const auto full = r.full_law ? Oscillatory(*r.full_law, count) : here;
  const auto none = r.decentralized_law ? Oscillatory(*r.decentralized_law, count) : here;
  json modes = json::array();
  for (size_t i = 0; i < here.size(); ++i) {
    modes.push_back({{"mode", i + 1},
                     {"targeted", i < n},
                     {"frequency", here[i].second},
                     {"damping_ratio", here[i].first},
                     {"full_law_damping_ratio", i < full.size() ? json(full[i].first) : json()},
                     {"decentralized_damping_ratio",
                      i < none.size() ? json(none[i].first) : json()}});
  }
  return modes;
}

json CommunicationJson(const DesignResult& r) {
  json edges = json::array();
  for (const auto& [i, j] : r.communication.edges) {
    edges.push_back({r.stations[static_cast<size_t>(i)], r.stations[static_cast<size_t>(j)]});
  }
  json c = {{"spec", r.communication.spec},
            {"edges", edges},
            {"messages_per_step", r.communication.messages_per_step()},
            {"modes", CommunicationModes(r)}};
  auto fit = [](const std::optional<SparseGain>& g) -> json {
    if (!g) return nullptr;
    return {{"objective", g->objective},
            {"objective_projected_full_law", g->objective_projected},
            {"iterations", g->iterations},
            {"converged", g->converged}};
  };
  c["rate_gain_fit"] = fit(r.rate_sparse);
  c["displacement_gain_fit"] = fit(r.displacement_sparse);
  return c;
}

json DesignJson(const DesignProblem& p, const DesignResult& r) {
  json j;
  j["structure"] = {{"name", p.structure.name},
                    {"source", p.structure.source},
                    {"dof", p.structure.dof()},
                    {"damping", DampingName(p.structure.damping_model)}};
  j["stations"] = r.stations;
  j["stations_placed_by"] = r.placed ? json(CriterionName(p.criterion)) : json(nullptr);
  j["frequencies"] = Vector(r.basis.omega_rad_s);
  j["rate_gain"] = Matrix(r.gains.rate);
  j["displacement_gain"] = Matrix(r.gains.displacement);
  j["rate_diag"] = Vector(r.gains.rate_diag);
  j["displacement_diag"] = Vector(r.gains.displacement_diag);
  // One entry per structural mode in the loop model (as many as `frequencies` when every
  // computed mode is in it); every eigenvalue, with the mode it belongs to, in *_poles.
  j["closed_loop"] = Poles(r.closed_loop.modes);
  j["closed_loop_poles"] = Poles(r.closed_loop.poles);
  j["closed_loop_model"] = r.closed_loop.model;
  j["closed_loop_max_real_part"] = r.closed_loop.max_real_part;
  j["open_loop"] = Poles(r.open_loop.modes);
  j["open_loop_poles"] = Poles(r.open_loop.poles);
  j["controllability"] = Vector(r.controllability);
  j["location_index"] = r.location_index;
  j["stable"] = r.certificate.stable;
  json conds = json::array();
  for (const auto& c : r.certificate.conditions) {
    conds.push_back({{"name", c.name},
                     {"holds", c.holds},
                     {"value", std::isfinite(c.value) ? json(c.value) : json(nullptr)},
                     {"threshold", c.threshold},
                     {"decided_by", c.decided_by}});
  }
  j["certificate"] = {{"theorem_2_1", r.certificate.theorem_2_1},
                      {"stable", r.certificate.stable},
                      {"basis", r.certificate.basis},
                      {"conditions", conds}};
  j["theta"] = {{"sigma_min", r.gains.theta.sigma_min},
                {"sigma_max", r.gains.theta.sigma_max},
                {"condition", r.gains.theta.condition()}};
  j["modal"] = {{"method", r.basis.method},
                {"complete", r.basis.complete},
                {"modes", r.basis.count()},
                {"rigid_modes", r.basis.rigid_modes},
                {"restarts", r.basis.restarts}};
  json placements = json::array();
  for (const auto& s : r.placements) {
    placements.push_back({{"criterion", CriterionName(s.criterion)},
                          {"stations", s.stations},
                          {"location_index", s.location_index},
                          {"sigma_min", s.sigma_min},
                          {"condition", s.condition}});
  }
  j["placements"] = placements;
  j["communication"] = CommunicationJson(r);
  j["timing_s"] = {{"validate", r.elapsed_validate_s},       {"modal", r.elapsed_modal_s},
                   {"placement", r.elapsed_placement_s},     {"gains", r.elapsed_gains_s},
                   {"closed_loop", r.elapsed_closed_loop_s}, {"open_loop", r.elapsed_open_loop_s},
                   {"certificate", r.elapsed_certificate_s}, {"total", r.elapsed_total_s}};
  // What the numbers are in (SI; modal coordinates refer to mass-normalised shapes).
  j["units"] = {{"frequencies", "rad/s"},
                {"frequency", "rad/s"},
                {"pole_frequency", "rad/s"},
                {"real_part", "1/s"},
                {"imag_part", "1/s"},
                {"damping_ratio", "1"},
                {"rate_gain", "N s/m"},
                {"displacement_gain", "N/m"},
                {"rate_diag", "1/s"},
                {"displacement_diag", "1/s^2"},
                {"controllability", "1/sqrt(kg)"},
                {"location_index", "1/sqrt(kg)"},
                {"rate_hz", "Hz"},
                {"delay_s", "s"},
                {"delay_steps", "periods of 1/rate_hz"},
                {"timing_s", "s"},
                {"mode_shapes",
                 "mass-normalised, Phi^T M Phi = I (1/sqrt(kg)); each shape's "
                 "largest |entry| positive"}};
  return j;
}

}  // namespace

json DesignToJson(const DesignProblem& p, const DesignResult& r,
                  const SampledCertificate* sampled) {
  json j = DesignJson(p, r);
  const bool stable = r.certificate.stable && (sampled == nullptr || sampled->stable);
  j["stable"] = stable;
  j["certificate"]["stable"] = stable;
  j["certificate"]["continuous_stable"] = r.certificate.stable;
  j["certificate"]["sampled"] = SampledToJson(sampled);
  return j;
}

std::string DesignToText(const DesignProblem& p, const DesignResult& r,
                         const SampledCertificate* sampled) {
  std::string out;
  auto line = [&out](const std::string& s) {
    out += s;
    out += '\n';
  };
  const auto n = static_cast<Eigen::Index>(r.stations.size());
  line(fmt::format("DOFC design: {} ({} DOF, damping: {})", p.structure.name, p.structure.dof(),
                   DampingName(p.structure.damping_model)));
  line(fmt::format("  modes:     {}", r.basis.method));
  line(fmt::format("  stations:  {}{}", fmt::join(r.stations, ", "),
                   r.placed ? fmt::format("  (placed by the {} criterion)", CriterionName(p.criterion))
                            : ""));
  line(fmt::format("  Theta_I:   sigma_min {:.4g}, condition {:.4g}", r.gains.theta.sigma_min,
                   r.gains.theta.condition()));
  line(fmt::format("  Lambda*:   [{:.6g}]", fmt::join(r.gains.rate_diag, ", ")));
  if (r.gains.displacement_diag.size() > 0) {
    line(fmt::format("  Omega-bar: [{:.6g}]", fmt::join(r.gains.displacement_diag, ", ")));
  }
  auto matrix = [&](const char* title, const Eigen::MatrixXd& a) {
    line(fmt::format("\n{} ({}x{}):", title, n, n));
    for (Eigen::Index i = 0; i < a.rows(); ++i) {
      std::string row = "  ";
      for (Eigen::Index j = 0; j < a.cols(); ++j) row += fmt::format("{:>12.6g}", a(i, j));
      line(row);
    }
  };
  matrix("Rate gain C1", r.gains.rate);
  matrix("Displacement gain C2", r.gains.displacement);

  const bool stable = r.certificate.stable && (sampled == nullptr || sampled->stable);
  line(fmt::format("\nStability certificate: {}", stable ? "STABLE" : "NOT CERTIFIED"));
  line(fmt::format("  continuous loop: {}", r.certificate.basis));
  for (const auto& c : r.certificate.conditions) {
    line(fmt::format("  [{}] {:<48} {}  ({})", c.holds ? "PASS" : "FAIL", c.name, c.Comparison(),
                     c.decided_by));
  }
  if (sampled == nullptr) {
    line("  sampled loop: not checked (no loop rate: give --rate HZ)");
  } else {
    const auto& cl = p.closed_loop;
    std::string model = "exact ZOH";
    if (cl.pair_mass_kg > 0.0) model += fmt::format(", pair masses {:g} kg", cl.pair_mass_kg);
    if (cl.sensor_lag_beta_per_s > 0.0) {
      model += fmt::format(", sensor lag beta {:g} 1/s", cl.sensor_lag_beta_per_s);
    }
    if (cl.actuator.beta2_per_s2 > 0.0 && !cl.actuator.compensated) {
      model += fmt::format(", actuators beta1 {:g} beta2 {:g}", cl.actuator.beta1_per_s,
                           cl.actuator.beta2_per_s2);
    }
    model += sampled->delay_steps > 0
                 ? fmt::format(", delays up to {} periods", sampled->delay_steps)
                 : ", no delay";
    line(fmt::format("  sampled loop at {:g} Hz: {}, {} states", sampled->rate_hz, model,
                     sampled->dim));
    line(fmt::format("  [{}] {:<48} {:.6g} {} 1", sampled->stable ? "PASS" : "FAIL",
                     "spectral radius of the sampled loop < 1", sampled->spectral_radius,
                     sampled->stable ? "<" : ">="));
    if (!sampled->stable) line(fmt::format("         {}", SampledFailureText(*sampled)));
  }

  line(fmt::format("\nModes ({}):", r.closed_loop.model));
  line("  mode   open-loop omega   zeta      closed-loop omega   zeta       c_j (controllability)");
  // One row per structural mode (a rigid mode's double pole at 0 is one row).
  const size_t modes = std::max(r.open_loop.modes.size(), r.closed_loop.modes.size());
  const size_t rows = std::min(modes, static_cast<size_t>(40));
  auto cell = [](const std::vector<ClosedLoopPole>& v, size_t i, int width) {
    if (i >= v.size()) return fmt::format("{:>{}}", "-", width);
    const auto& c = v[i];
    return fmt::format("{:>14.6g}   {:>9.5f}{}", c.frequency_rad_s, c.damping_ratio,
                       c.real ? " (real)" : "       ");
  };
  for (size_t i = 0; i < rows; ++i) {
    const double cj = i < static_cast<size_t>(r.controllability.size())
                          ? r.controllability(static_cast<Eigen::Index>(i))
                          : 0.0;
    line(fmt::format("  {:>4} {}   {}   {:.4g}", i + 1, cell(r.open_loop.modes, i, 33),
                     cell(r.closed_loop.modes, i, 33), cj));
  }
  if (modes > rows) line(fmt::format("  ... {} more modes (see --json)", modes - rows));
  const size_t other = r.closed_loop.poles.size() - r.closed_loop.modes.size();
  if (other > 0) {
    line(
        fmt::format("  + {} closed-loop poles of no mode of their own (sensor-lag or actuator "
                    "states, the second real pole of an overdamped mode): --json "
                    "closed_loop_poles",
                    other));
  }
  line(fmt::format("  max Re(lambda) closed loop: {:.6g}", r.closed_loop.max_real_part));

  if (!r.communication.full()) {
    line(fmt::format("\nCommunication: {} ({} edges, {} measurement messages per step instead of "
                     "{}); gains: the best PSD ones on the graph (Theorem 2.1 holds)",
                     r.communication.spec, r.communication.edges.size(),
                     r.communication.messages_per_step(),
                     static_cast<int>(n) * (static_cast<int>(n) - 1)));
    if (r.rate_sparse) {
      line(fmt::format("  C1 fit ||W(Theta^T C1 Theta - Lambda*)W||_F = {:.4g} (projected full law "
                       "{:.4g}; {} ADMM iterations{})",
                       r.rate_sparse->objective, r.rate_sparse->objective_projected,
                       r.rate_sparse->iterations, r.rate_sparse->converged ? "" : ", NOT converged"));
    }
    line("  mode   omega [rad/s]   zeta this graph   zeta full law   zeta decentralized");
    for (const auto& m : CommunicationModes(r)) {
      line(fmt::format("  {:>4}{}  {:>12.5g}   {:>15.5f}   {:>13.5f}   {:>18.5f}",
                       m["mode"].get<int>(), m["targeted"].get<bool>() ? " " : "*",
                       m["frequency"].get<double>(), m["damping_ratio"].get<double>(),
                       m["full_law_damping_ratio"].get<double>(),
                       m["decentralized_damping_ratio"].get<double>()));
    }
    line("  (* residual modes: the spillover)");
  }
  line("\nLocation (thesis Ch. 3):");
  line(fmt::format("  J of the chosen stations: {:.4g}", r.location_index));
  for (const auto& s : r.placements) {
    line(fmt::format("  {:<13} criterion would choose {{{}}}: J = {:.4g}, sigma_min(Theta_I) = "
                     "{:.4g}, condition = {:.4g}",
                     CriterionName(s.criterion), fmt::join(s.stations, ","), s.location_index,
                     s.sigma_min, s.condition));
  }
  line(fmt::format("\nTime: modal {:.3f} s, total {:.3f} s", r.elapsed_modal_s, r.elapsed_total_s));
  return out;
}

DelayMargin DelayMarginOf(const DesignProblem& p, const DesignResult& r, double rate_hz,
                          int max_delay_steps) {
  const sim::DiscretePlant plant = SampledPlantOf(p, r, rate_hz);
  std::vector<sim::Pole> reference;
  for (const auto& pole : r.closed_loop.modes) {
    if (reference.size() == r.stations.size()) break;
    reference.push_back({pole.lambda, pole.damping_ratio, pole.frequency_rad_s});
  }
  return ComputeDelayMargin(plant, r.gains, reference, max_delay_steps, r.basis.omega_rad_s);
}

namespace {

json WorstModeJson(const DelayPoint& pt, double rate_hz) {
  if (pt.spectral_radius < 1.0) return nullptr;
  return {{"mode", pt.worst.mode > 0 ? json(pt.worst.mode) : json(nullptr)},
          {"frequency", pt.worst.frequency_rad_s},
          {"share", pt.worst.share},
          {"pole_frequency", pt.worst_pole_frequency_rad_s},
          {"delay_steps", pt.delay_steps},
          {"delay_s", pt.delay_steps / rate_hz},
          {"spectral_radius",
           std::isfinite(pt.spectral_radius) ? json(pt.spectral_radius) : json(nullptr)}};
}

std::string ModeName(const DominantMode& m) {
  return m.mode > 0 ? fmt::format("mode {} ({:.4g} rad/s)", m.mode, m.frequency_rad_s)
                    : std::string("no single mode");
}

}  // namespace

json DelayMarginToJson(const DelayMargin& m) {
  json curve = json::array();
  for (const auto& pt : m.curve) {
    json modes = json::array();
    for (size_t i = 0; i < pt.controlled.size(); ++i) {
      modes.push_back({{"mode", i + 1},
                       {"damping_ratio", pt.controlled[i].damping_ratio},
                       {"frequency", pt.controlled[i].frequency_rad_s}});
    }
    curve.push_back({{"delay_steps", pt.delay_steps},
                     {"delay_s", pt.delay_steps / m.rate_hz},
                     {"spectral_radius",
                      std::isfinite(pt.spectral_radius) ? json(pt.spectral_radius) : json(nullptr)},
                     {"stable", pt.spectral_radius < 1.0},
                     {"modes", modes},
                     {"unstable_mode", WorstModeJson(pt, m.rate_hz)}});
  }
  const DelayPoint* first = m.first_unstable();
  return {{"rate_hz", m.rate_hz},
          {"max_stable_delay_steps", m.max_stable_delay_steps},
          {"max_stable_delay_s",
           m.max_stable_delay_steps >= 0 ? json(m.max_stable_delay_s()) : json(nullptr)},
          {"beyond_search", m.beyond_search},
          {"searched_delay_steps", m.curve.empty() ? 0 : m.curve.back().delay_steps},
          // The mode that leaves the unit circle first (controlled or not), its frequency and
          // the delay at which it does; null when every delay searched is stable.
          {"first_unstable", first != nullptr ? WorstModeJson(*first, m.rate_hz) : json(nullptr)},
          {"curve", curve}};
}

std::string DelayMarginToText(const DelayMargin& m) {
  std::string out = fmt::format("\nDelay margin at {:g} Hz (sampled loop, ZOH, constant delay):\n",
                                m.rate_hz);
  const DelayPoint* first = m.first_unstable();
  if (m.max_stable_delay_steps < 0) {
    out += "  unstable even without delay";
  } else {
    out += fmt::format(
        "  stable up to {} periods = {:.6g} s{}", m.max_stable_delay_steps, m.max_stable_delay_s(),
        m.beyond_search ? fmt::format(" (every delay searched, 0..{})",
                                      m.curve.empty() ? 0 : m.curve.back().delay_steps)
                        : "");
  }
  if (first != nullptr) {
    out += fmt::format(
        "; at {} periods = {:.6g} s {} leaves the unit circle first (|z| = {:.6g}, "
        "pole at {:.4g} rad/s)",
        first->delay_steps, first->delay_steps / m.rate_hz, ModeName(first->worst),
        first->spectral_radius, first->worst_pole_frequency_rad_s);
  }
  out += "\n";
  std::string head;
  if (!m.curve.empty()) {
    for (size_t i = 0; i < m.curve.front().controlled.size(); ++i) {
      head += fmt::format(" {:>9}", fmt::format("mode {}", i + 1));
    }
  }
  out += fmt::format(
      "  delay [steps]   [s]        max|z|     zeta of the controlled modes{}   "
      "unstable: mode of the largest |z|\n",
      head.empty() ? "" : ":");
  out += fmt::format("  {:>8}   {:>10}   {:>8}  {}\n", "", "", "", head);
  for (const auto& pt : m.curve) {
    std::string z;
    for (const auto& c : pt.controlled) z += fmt::format(" {:>9.5f}", c.damping_ratio);
    const std::string worst = pt.spectral_radius >= 1.0 ? "   " + ModeName(pt.worst) : "";
    out += fmt::format("  {:>8}   {:>10.5g}   {:>8.5f}  {}{}\n", pt.delay_steps,
                       pt.delay_steps / m.rate_hz, pt.spectral_radius, z, worst);
  }
  return out;
}

}  // namespace dofc::design
