#include "design/design_command.hpp"

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <numeric>
#include <optional>
#include <string>
#include <system_error>
#include <vector>

#include "design/design_report.hpp"
#include "model/chain.hpp"
#include "model/huge_page_heap.hpp"
#include "model/input_checks.hpp"
#include "model/input_error.hpp"
#include "model/matrix_market.hpp"
#include "report/svg_plot.hpp"
#include "scenario/loop_delays.hpp"
#include "scenario/network_loader.hpp"
#include "scenario/scenario_loader.hpp"

namespace dofc::nodes {
namespace {

using model::InputError;

// Flags shared by `design` and `place`: where the structure and the pairs come from.
struct StructureFlags {
  std::string scenario;
  std::string mass, stiffness, damping;
  std::vector<double> modal_damping;
  std::vector<double> rayleigh;
  Eigen::Index chain_dof = 0;
  std::vector<double> chain_masses{1.0}, chain_springs{1.0};
  std::string boundary;
  std::vector<int> stations;
  Eigen::Index place = 0;
  std::string criterion = "conditioning";
  bool sparse = false;
  Eigen::Index residual_modes = -1;
  bool json = false;
};

struct DesignFlags {
  std::vector<double> added_damping, rate_diag, displacement_diag;
  double pair_mass = 0.0;
  double sensor_lag = 0.0;
  std::vector<double> actuator;
  bool compensated = false;
  double max_condition = 0.0;
  bool delay_margin = false;
  double rate_hz = 0.0;
  int max_delay_steps = 50;
  std::string svg_dir;
  std::string communication;
  bool communication_sweep = false;
  /// Whether each value flag was given (a given value is checked like the scenario's field).
  const CLI::Option* pair_mass_flag = nullptr;
  const CLI::Option* sensor_lag_flag = nullptr;
  const CLI::Option* max_condition_flag = nullptr;
  const CLI::Option* rate_flag = nullptr;
  static bool Given(const CLI::Option* flag) { return flag != nullptr && flag->count() > 0; }
};

// location.svg (the thesis' Step 1-2 ranking: each station's row minimum over the controlled
// modes, the chosen ones highlighted) and poles.svg (damping ratio against frequency, open and
// closed loop) into `dir`.
void WriteDesignSvgs(const design::DesignResult& r, const std::string& dir) {
  std::filesystem::create_directories(dir);
  std::vector<std::string> cats;
  report::Series chosen = report::Line("chosen", {}, {}, "#d62728");
  report::Series other = report::Line("other stations", {}, {}, "#9ecae1");
  for (Eigen::Index j = 0; j < r.row_minima.size(); ++j) {
    const int station = static_cast<int>(j) + 1;
    const bool in = std::find(r.stations.begin(), r.stations.end(), station) != r.stations.end();
    cats.push_back(std::to_string(station));
    chosen.y.push_back(in ? r.row_minima(j) : 0.0);
    other.y.push_back(in ? 0.0 : r.row_minima(j));
  }
  report::PlotOptions lo = report::Plot(
      "fig-location", fmt::format("Location: row minimum min_j |Phi_ij| per station (J = {:.4g})",
                                  r.location_index),
      "station", "row minimum", 320);
  std::ofstream(dir + "/location.svg") << report::BarChart(lo, cats, {chosen, other});
  auto poles = [](const design::ClosedLoop& loop, const std::string& name,
                  const std::string& color) {
    report::Series s = report::Line(name, {}, {}, color);
    for (const auto& p : loop.poles) {
      if (p.real) continue;
      s.x.push_back(p.frequency_rad_s);
      s.y.push_back(p.damping_ratio);
    }
    s.markers = true;
    s.line = false;
    return s;
  };
  std::ofstream(dir + "/poles.svg") << report::LinePlot(
      report::Plot("fig-poles", "Poles: damping ratio against frequency", "frequency [rad/s]",
                   "damping ratio", 320),
      {poles(r.open_loop, "open loop", "#7f7f7f"), poles(r.closed_loop, "closed loop", "#d62728")});
}

void AddStructureOptions(CLI::App* c, StructureFlags& f) {
  c->add_option("scenario", f.scenario, "Scenario file (protobuf text, idl/scenario.proto); flags "
                                        "below override its entries")
      ->check(CLI::ExistingFile);
  auto* g = c->add_option_group("structure", "Structure on the command line (without a scenario)");
  g->add_option("--mass", f.mass, "Mass matrix M, Matrix Market file");
  g->add_option("--stiffness", f.stiffness, "Stiffness matrix K, Matrix Market file");
  g->add_option("--damping", f.damping, "Explicit damping matrix D, Matrix Market file");
  g->add_option("--chain", f.chain_dof, "Lumped-mass chain of this many masses instead of files");
  g->add_option("--chain-masses", f.chain_masses, "Chain masses [kg]: one for all or one each")
      ->delimiter(',');
  g->add_option("--chain-springs", f.chain_springs,
                "Chain springs [N/m]: one for all or one each (N+1, N or N-1 by boundary)")
      ->delimiter(',');
  g->add_option("--boundary", f.boundary, "Chain boundary")
      ->check(CLI::IsMember({"FIXED_FIXED", "FIXED_FREE", "FREE_FREE"}));
  c->add_option("--modal-damping", f.modal_damping,
                "Modal damping ratio for every mode, or per mode 1..k (last repeats), e.g. 0.005")
      ->delimiter(',');
  c->add_option("--rayleigh", f.rayleigh, "Rayleigh damping ALPHA,BETA: D = alpha M + beta K")
      ->delimiter(',')
      ->expected(2);
  c->add_option("--stations", f.stations, "1-based DOF indices of the S/A pairs, e.g. 5,10")
      ->delimiter(',');
  c->add_option("--place", f.place, "Let the location criterion place this many pairs");
  c->add_option("--criterion", f.criterion,
                "Location criterion: conditioning (default: max sigma_min(S Phi_I), small gains) "
                "or thesis (Ch. 3 row minima)")
      ->check(CLI::IsMember({"thesis", "conditioning"}));
  c->add_option("--residual-modes", f.residual_modes,
                "Modes computed beyond the n controlled ones (sparse; default max(n, 10))");
  c->add_flag("--sparse", f.sparse, "Use the sparse Lanczos solver even for small N");
  c->add_flag("--json", f.json, "Print one JSON object instead of the readable report");
}

void AddDesignOptions(CLI::App* c, DesignFlags& f) {
  c->add_option("--added-damping", f.added_damping,
                "Added damping ratio per controlled mode, e.g. 0.05,0.025 (Lambda* = 2 xi omega)")
      ->delimiter(',');
  c->add_option("--rate-diag", f.rate_diag, "Lambda* diagonal directly, e.g. 0.1,0.1 [1/s]")
      ->delimiter(',');
  c->add_option("--displacement-diag", f.displacement_diag,
                "Omega-bar diagonal, e.g. 0.25,0.25 [1/s^2]; omitted: C2 = 0")
      ->delimiter(',');
  f.pair_mass_flag =
      c->add_option("--pair-mass", f.pair_mass, "Lumped mass of each S/A pair [kg] (Thm 2.5)");
  f.sensor_lag_flag = c->add_option("--sensor-lag", f.sensor_lag,
                                    "Rate-sensor lag beta [1/s] (Thm 2.3); 0 = none");
  c->add_option("--actuator", f.actuator,
                "Actuator BETA1,BETA2: u'' + beta1 u' + beta2 u = beta2 u_cmd (Thm 2.4)")
      ->delimiter(',')
      ->expected(2);
  c->add_flag("--compensated", f.compensated, "Drive the actuator with eq. 2.28's compensation");
  f.max_condition_flag =
      c->add_option("--max-condition", f.max_condition,
                    "Refuse stations whose Theta_I condition number exceeds this (default 1e6)");
  c->add_option("--communication", f.communication,
                "Which pairs exchange measurements: full (default), decentralized, neighbors:K "
                "(K nearest by graph distance in K's sparsity), edges:I-J,... (stations); not full: "
                "the best positive semidefinite gains on that graph");
  c->add_flag("--communication-sweep", f.communication_sweep,
              "Compare decentralized, neighbors:1, 2, 3 ... and full: targeted-mode damping "
              "against measurement messages per step (table; --svg DIR adds communication.svg)");
  c->add_option("--svg", f.svg_dir,
                "Also write location.svg (station ranking) and poles.svg (pole map) here");
  c->add_flag("--delay-margin", f.delay_margin,
              "Also predict the largest constant loop delay (whole periods at --rate) for which the "
              "sampled loop stays stable, and the controlled modes' damping versus delay");
  f.rate_flag = c->add_option(
      "--rate", f.rate_hz,
      "Loop rate [Hz]: the certificate adds the sampled loop at this rate (default: a "
      "scenario's run.rate_hz, 100 Hz if unset; none for a structure on the command line); also "
      "the rate of --delay-margin");
  c->add_option("--max-delay-steps", f.max_delay_steps,
                "Longest delay searched by --delay-margin [periods] (default 50)");
}

model::ChainSpec::Boundary ParseBoundary(const std::string& b) {
  if (b == "FIXED_FREE") return model::ChainSpec::Boundary::kFixedFree;
  if (b == "FREE_FREE") return model::ChainSpec::Boundary::kFreeFree;
  return model::ChainSpec::Boundary::kFixedFixed;
}

// The chain the --chain flags describe; errors name the flags.
model::Structure ChainFromFlags(const StructureFlags& f) {
  model::ChainSpec spec;
  spec.dof = f.chain_dof;
  spec.masses = f.chain_masses;
  spec.springs = f.chain_springs;
  spec.boundary = ParseBoundary(f.boundary);
  try {
    return model::MakeChain(spec);
  } catch (const InputError& e) {
    throw InputError(fmt::format("Command line (--chain {} --boundary {}, --chain-masses, "
                                 "--chain-springs): {}",
                                 f.chain_dof, f.boundary, e.what()));
  }
}

// Pairs and design targets may come from the scenario or from flags; when they disagree in
// count, say where each came from (ValidateProblem only knows the numbers).
void CheckTargetCounts(const design::DesignProblem& p, const StructureFlags& f,
                       const DesignFlags& d) {
  const auto n = static_cast<size_t>(p.stations.empty() ? p.place : p.stations.size());
  if (n == 0) return;  // ValidateProblem explains.
  const std::string pairs_from =
      !f.stations.empty() ? fmt::format("--stations {}", fmt::join(f.stations, ","))
      : f.place > 0       ? fmt::format("--place {}", f.place)
                          : fmt::format("pairs in {}", f.scenario);
  const bool targets_from_flags = !d.added_damping.empty() || !d.rate_diag.empty();
  auto check = [&](const std::vector<double>& v, const char* flag, const char* field,
                   bool from_flags) {
    if (v.empty() || v.size() == n) return;
    const std::string from =
        from_flags ? std::string(flag) : fmt::format("design.{} in {}", field, f.scenario);
    throw InputError(fmt::format(
        "Command line: {} has {} values but there are {} S/A pairs ({}); give one value per pair",
        from, v.size(), n, pairs_from));
  };
  check(p.added_damping, "--added-damping", "added_damping", targets_from_flags);
  check(p.rate_diag, "--rate-diag", "rate_diag", targets_from_flags);
  check(p.displacement_diag, "--displacement-diag", "displacement_diag",
        !d.displacement_diag.empty());
}

// One line naming the Theorem 2.1 hypotheses that fail and, for each, what fixes it, for stderr.
std::string NotCertifiedReason(const design::DesignResult& r) {
  std::vector<std::string> failed;
  std::vector<std::string> fixes;
  auto fix = [&fixes](const std::string& s) {
    if (std::find(fixes.begin(), fixes.end(), s) == fixes.end()) fixes.push_back(s);
  };
  for (const auto& cond : r.certificate.conditions) {
    if (cond.holds) continue;
    failed.push_back(
        std::isfinite(cond.value)
            ? fmt::format("{} fails: {} (value {:.6g})", cond.name, cond.decided_by, cond.value)
            : fmt::format("{} fails: {}", cond.name, cond.decided_by));
    if (cond.name.rfind("K + B2", 0) == 0) {
      // Stiffness, not damping, is missing: rigid-body modes need displacement feedback.
      fix(r.basis.rigid_modes == 1
              ? std::string("add displacement gain: --displacement-diag (scenario: design { "
                            "displacement_diag }) with an entry > 0 for the rigid-body mode "
                            "(mode 1), or support the structure (a fixed boundary)")
          : r.basis.rigid_modes > 1
              ? fmt::format("add displacement gain: --displacement-diag (scenario: design {{ "
                            "displacement_diag }}) with an entry > 0 for each of the {} "
                            "rigid-body modes (modes 1..{}), or support the structure (a fixed "
                            "boundary)",
                            r.basis.rigid_modes, r.basis.rigid_modes)
              : std::string("add displacement gain (--displacement-diag, scenario: design { "
                            "displacement_diag }) or stiffness so that K + B2 is positive "
                            "definite"));
    } else if (cond.name.rfind("D + B1", 0) == 0) {
      fix(r.basis.complete
              ? "add structural damping (--modal-damping, --rayleigh) or move or add S/A pairs so "
                "that every mode is damped"
              : "add structural damping (--modal-damping, --rayleigh), or drop --sparse (N <= "
                "2000) so that all modes are computed and the closed-loop eigenvalues decide");
    } else {
      fix("give gains that are symmetric positive semidefinite (targets >= 0; a communication "
          "graph whose best gains are PSD)");
    }
  }
  const std::string what = failed.empty() ? r.certificate.basis
                                          : fmt::format("{}", fmt::join(failed, "; "));
  std::string reason = fmt::format(
      "dofc: not certified: the stability certificate does not hold: {}{}; {}", what,
      r.basis.complete ? fmt::format("; the full closed loop has max Re(lambda) = {:.3g}",
                                     r.closed_loop.max_real_part)
                       : "",
      fixes.empty() ? "see the design text" : fmt::format("{}", fmt::join(fixes, "; ")));
  std::replace(reason.begin(), reason.end(), '\n', ' ');
  return reason;
}

// The design problem from a scenario and/or flags (flags win).
design::DesignProblem BuildProblem(const StructureFlags& f, const DesignFlags* d) {
  design::DesignProblem p;
  const bool has_files = !f.mass.empty() || !f.stiffness.empty();
  const bool has_chain = f.chain_dof > 0;
  if (!f.scenario.empty()) {
    if (has_files || has_chain) {
      throw InputError(
          "Command line: give a scenario or --mass/--stiffness/--chain, not both; the scenario "
          "already describes the structure");
    }
    const scenario::LoadedScenario s = scenario::LoadScenario(f.scenario);
    p = scenario::ToDesignProblem(s, /*require_targets=*/d != nullptr);
  } else {
    if (has_files == has_chain) {
      throw InputError(
          "Command line: no structure, or more than one: give a scenario file, --mass M.mtx "
          "--stiffness K.mtx, or --chain N --boundary FIXED_FIXED");
    }
    if (has_files) {
      if (f.mass.empty() || f.stiffness.empty()) {
        throw InputError(fmt::format(
            "Command line: --mass and --stiffness go together, got only {}; give both Matrix "
            "Market files",
            f.mass.empty() ? "--stiffness" : "--mass"));
      }
      p.structure.mass = model::ReadMatrixMarket(f.mass);
      p.structure.stiffness = model::ReadMatrixMarket(f.stiffness);
      if (!f.damping.empty()) {
        p.structure.damping = model::ReadMatrixMarket(f.damping);
        p.structure.damping_model.kind = model::DampingModel::Kind::kExplicit;
      }
      p.structure.name = std::filesystem::path(f.stiffness).stem().string();
      p.structure.source = fmt::format("--mass {} --stiffness {}{}", f.mass, f.stiffness,
                                       f.damping.empty() ? "" : " --damping " + f.damping);
    } else {
      if (f.boundary.empty()) {
        throw InputError(
            "Command line: --chain needs --boundary FIXED_FIXED, FIXED_FREE or FREE_FREE");
      }
      p.structure = ChainFromFlags(f);
    }
  }
  auto& dm = p.structure.damping_model;
  if (!f.modal_damping.empty() || !f.rayleigh.empty()) {
    if (!f.modal_damping.empty() && !f.rayleigh.empty()) {
      throw InputError("Command line: --modal-damping and --rayleigh exclude each other; keep one");
    }
    if (p.structure.damping) {
      throw InputError(
          "Command line: an explicit damping matrix (--damping D.mtx or one in the scenario) "
          "excludes --modal-damping and --rayleigh; keep one damping model");
    }
    if (!f.modal_damping.empty()) {
      dm = model::DampingModel{};
      dm.kind = model::DampingModel::Kind::kModal;
      dm.ratios = f.modal_damping;
    } else {
      dm = model::DampingModel{};
      dm.kind = model::DampingModel::Kind::kRayleigh;
      dm.alpha_per_s = f.rayleigh[0];
      dm.beta_s = f.rayleigh[1];
    }
  }
  if (!f.stations.empty() || f.place > 0) {
    p.stations = f.stations;
    p.place = f.place;
    p.stations_origin = "--stations";
  }
  if (f.place > p.structure.dof()) {
    throw InputError(fmt::format(
        "Command line: --place {} asks for more S/A pairs than the {} DOF of '{}'; place at most "
        "{}",
        f.place, p.structure.dof(), p.structure.source, p.structure.dof()));
  }
  if (f.criterion == "conditioning") p.criterion = design::Criterion::kConditioning;
  if (f.criterion == "thesis") p.criterion = design::Criterion::kThesis;
  if (f.residual_modes >= 0) p.residual_modes = f.residual_modes;
  p.modal.force_sparse = f.sparse;
  if (d != nullptr) {
    // The flags get the checks of the scenario's fields (model/input_checks.hpp).
    auto flag = [](const std::string& name) { return model::Origin{"Command line", name}; };
    auto entries = [&flag](const std::vector<double>& v, const char* name, bool strict) {
      for (size_t i = 0; i < v.size(); ++i) {
        model::CheckNonNegative(v[i], flag(fmt::format("{}[{}]", name, i + 1)), "",
                                model::kMaxBandwidthPerS, strict);
      }
    };
    entries(d->added_damping, "--added-damping", true);
    entries(d->rate_diag, "--rate-diag", true);
    // A zero Omega-bar entry is meaningful: no displacement feedback on that mode (C2 stays PSD).
    entries(d->displacement_diag, "--displacement-diag", false);
    if (!d->added_damping.empty() || !d->rate_diag.empty()) {
      p.added_damping = d->added_damping;
      p.rate_diag = d->rate_diag;
    }
    if (!d->displacement_diag.empty()) p.displacement_diag = d->displacement_diag;
    if (DesignFlags::Given(d->pair_mass_flag)) {
      p.closed_loop.pair_mass_kg = model::CheckPairMassKg(
          d->pair_mass, p.structure.mass.diagonal().sum(), flag("--pair-mass"));
    }
    if (DesignFlags::Given(d->sensor_lag_flag)) {
      p.closed_loop.sensor_lag_beta_per_s = model::CheckNonNegative(
          d->sensor_lag, flag("--sensor-lag"), "1/s", model::kMaxBandwidthPerS);
    }
    if (d->actuator.size() == 2) {
      p.closed_loop.actuator.beta1_per_s = model::CheckNonNegative(
          d->actuator[0], flag("--actuator[1] (beta1)"), "1/s", model::kMaxBandwidthPerS);
      p.closed_loop.actuator.beta2_per_s2 =
          model::CheckNonNegative(d->actuator[1], flag("--actuator[2] (beta2)"), "1/s^2",
                                  model::kMaxBandwidthPerS * model::kMaxBandwidthPerS);
    }
    if (d->compensated) p.closed_loop.actuator.compensated = true;
    if (DesignFlags::Given(d->max_condition_flag)) {
      p.max_condition = model::CheckNonNegative(d->max_condition, flag("--max-condition"), "",
                                                1e300, /*strict=*/true);
    }
    if (!d->communication.empty()) {
      p.communication = d->communication;
      p.communication_origin = "Command line: --communication";
    }
    CheckTargetCounts(p, f, *d);
  }
  return p;
}

// The loop that flies: the rate (--rate, else a scenario's run.rate_hz or the testbed's default
// 100 Hz), the scenario's constant per-term delays and its data-age limit. No rate: nullopt.
std::optional<design::SampledLoopSpec> SampledSpecOf(const StructureFlags& f, const DesignFlags& d,
                                                     const design::DesignResult& r) {
  const bool given = DesignFlags::Given(d.rate_flag);
  const double flag_rate = given ? model::CheckRateHz(d.rate_hz, {"Command line", "--rate"}) : 0.0;
  if (f.scenario.empty()) {
    if (!given) return std::nullopt;
    design::SampledLoopSpec spec;
    spec.rate_hz = flag_rate;
    return spec;
  }
  const scenario::LoadedScenario s = scenario::LoadScenario(f.scenario);
  const auto& run = s.proto().run();
  design::SampledLoopSpec spec;
  spec.rate_hz = given ? flag_rate
                 : run.rate_hz() != 0.0
                     ? model::CheckRateHz(run.rate_hz(), {s.Where("run.rate_hz"), "run.rate_hz"})
                     : 100.0;
  const double duration_s = run.duration_s() > 0.0 ? run.duration_s() : 10.0;
  const scenario::NetworkScenario net = scenario::LoadNetwork(
      s, r.stations, run.mode() == scenario::Run::REALTIME, spec.rate_hz, duration_s);
  spec.max_data_age_s = net.max_data_age_s;
  const std::vector<int> stations = r.stations;
  spec.delays = [plan = net.plan, stations](double rate_hz) {
    transport::FaultPlan at = plan;
    at.period_s = 1.0 / rate_hz;
    return scenario::LoopDelays(at, stations, /*ignore_random=*/true);
  };
  return spec;
}

// The communication trade-off: one design per graph, from decentralized to full.
int RunCommunicationSweep(const StructureFlags& f, const DesignFlags& d,
                          const design::DesignProblem& base) {
  const design::DesignResult first = design::RunDesign(base);
  const auto n = static_cast<int>(first.stations.size());
  std::vector<std::string> specs{"decentralized"};
  for (int k = 1; k < n - 1; k = k < 3 ? k + 1 : 2 * k) {
    specs.push_back(fmt::format("neighbors:{}", k));
  }
  specs.push_back("full");
  nlohmann::json rows = nlohmann::json::array();
  report::Series lo = report::Line("least damped targeted mode", {}, {}, "#d62728");
  report::Series mean = report::Line("mean over the targeted modes", {}, {}, "#1f77b4");
  if (!f.json) {
    std::cout << fmt::format("Communication sweep: {} pairs at {{{}}}\n", n,
                             fmt::join(first.stations, ","));
    std::cout << "  graph            edges  messages/step   zeta min   zeta mean   "
                 "fit ||W(T'CT-L)W||   stable\n";
  }
  for (const auto& spec : specs) {
    design::DesignProblem p = base;
    p.stations = first.stations;
    p.place = 0;
    p.communication = spec;
    const design::DesignResult r = design::RunDesign(p);
    std::optional<design::SampledCertificate> sampled;
    if (const auto sspec = SampledSpecOf(f, d, r)) sampled = design::CertifySampledLoop(p, r, *sspec, false);
    const nlohmann::json c = design::DesignToJson(p, r, sampled ? &*sampled : nullptr);
    double zmin = 1e300, zsum = 0.0;
    int count = 0;
    for (const auto& m : c["communication"]["modes"]) {
      if (!m["targeted"].get<bool>()) continue;
      zmin = std::min(zmin, m["damping_ratio"].get<double>());
      zsum += m["damping_ratio"].get<double>();
      ++count;
    }
    const double fit = r.rate_sparse ? r.rate_sparse->objective : 0.0;
    const int messages = r.communication.messages_per_step();
    rows.push_back({{"spec", spec},
                    {"edges", r.communication.edges.size()},
                    {"messages_per_step", messages},
                    {"min_targeted_damping_ratio", zmin},
                    {"mean_targeted_damping_ratio", count > 0 ? zsum / count : 0.0},
                    {"rate_gain_fit", fit},
                    {"stable", c["stable"]},
                    {"communication", c["communication"]}});
    lo.x.push_back(messages);
    lo.y.push_back(zmin);
    mean.x.push_back(messages);
    mean.y.push_back(count > 0 ? zsum / count : 0.0);
    if (!f.json) {
      std::cout << fmt::format("  {:<15}  {:>5}  {:>13}   {:>8.5f}   {:>9.5f}   {:>18.4g}   {}\n",
                               spec, r.communication.edges.size(), messages, zmin,
                               count > 0 ? zsum / count : 0.0, fit,
                               c["stable"].get<bool>() ? "yes" : "NO");
    }
  }
  if (!d.svg_dir.empty()) {
    std::filesystem::create_directories(d.svg_dir);
    lo.markers = mean.markers = true;
    std::ofstream(d.svg_dir + "/communication.svg") << report::LinePlot(
        report::Plot("fig-communication",
                     "Targeted-mode damping against measurement messages per step",
                     "measurement messages per step", "damping ratio", 320),
        {lo, mean});
  }
  if (f.json) std::cout << nlohmann::json{{"communication_sweep", rows}}.dump(2) << '\n';
  return kExitOk;
}

int RunDesignCommand(const StructureFlags& f, const DesignFlags& d) {
  const model::HugePageHeap heap = model::UseHugePageHeap();
  // The input's reading and parsing (Matrix Market files, scenario, or the chain built from
  // flags), reported as timing_s.read: the part of the run that SciPy's mmread compares with.
  const auto read_start = std::chrono::steady_clock::now();
  const design::DesignProblem p = BuildProblem(f, &d);
  const double read_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - read_start).count();
  if (d.communication_sweep) return RunCommunicationSweep(f, d, p);
  design::DesignResult r;
  try {
    r = design::RunDesign(p);
  } catch (const InputError& e) {
    // Errors of the design itself (modes, gains) name where the structure came from: the
    // scenario entry and its files, or the flags.
    throw model::NamingOrigin(e, p.structure.source);
  }
  std::optional<design::SampledCertificate> sampled;
  if (const auto spec = SampledSpecOf(f, d, r)) {
    sampled = design::CertifySampledLoop(p, r, *spec);
  }
  const design::SampledCertificate* sp = sampled ? &*sampled : nullptr;
  std::optional<design::DelayMargin> margin;
  if (d.delay_margin) {
    const double rate = sampled ? sampled->rate_hz : 0.0;
    if (!(rate > 0.0)) {
      throw InputError("design: --delay-margin needs the loop rate: give --rate HZ (or run { "
                       "rate_hz } in the scenario)");
    }
    if (d.max_delay_steps < 0 || d.max_delay_steps > 10000) {
      throw InputError(fmt::format("design: --max-delay-steps {} out of range 0..10000",
                                   d.max_delay_steps));
    }
    margin = design::DelayMarginOf(p, r, rate, d.max_delay_steps);
  }
  if (!d.svg_dir.empty()) WriteDesignSvgs(r, d.svg_dir);
  if (f.json) {
    nlohmann::json j = design::DesignToJson(p, r, sp);
    j["timing_s"]["read"] = read_s;
    j["heap"] = {{"huge_pages", heap.applied},
                 {"why_not", heap.applied ? nlohmann::json(nullptr) : nlohmann::json(heap.why)}};
    if (margin) {
      j["delay_margin"] = design::DelayMarginToJson(*margin);
      // The contract keys: the largest d with every delay 0..d stable (null if even d = 0 is
      // unstable), in periods and seconds at the rate.
      const bool any = margin->max_stable_delay_steps >= 0;
      j["delay_margin_steps"] = any ? nlohmann::json(margin->max_stable_delay_steps) : nullptr;
      j["delay_margin_s"] = any ? nlohmann::json(margin->max_stable_delay_s()) : nullptr;
      j["delay_margin_beyond_search"] = margin->beyond_search;
    }
    std::cout << j.dump(2) << '\n';
  } else {
    std::cout << design::DesignToText(p, r, sp);
    if (margin) std::cout << design::DelayMarginToText(*margin);
  }
  if (!r.certificate.stable) {
    std::cerr << NotCertifiedReason(r) << '\n';
    return kExitNotCertified;
  }
  if (sampled && !sampled->stable) {
    std::cerr << "dofc: not certified: " << design::SampledFailureText(*sampled) << '\n';
    return kExitNotCertified;
  }
  return kExitOk;
}

int RunPlaceCommand(const StructureFlags& f, Eigen::Index top) {
  // Placement needs no design targets; unit Lambda* entries make the gain sizes comparable.
  design::DesignProblem p = BuildProblem(f, nullptr);
  if (p.place == 0 && p.stations.empty()) {
    throw InputError(
        "place: how many S/A pairs? give --place N (or --stations to score a given set)");
  }
  const Eigen::Index pairs = p.place > 0 ? p.place : static_cast<Eigen::Index>(p.stations.size());
  p.rate_diag.assign(static_cast<size_t>(pairs), 1.0);
  p.added_damping.clear();
  if (p.place == 0) {
    p.place = pairs;
    p.stations.clear();
  }
  const Eigen::Index big_n = p.structure.dof();
  const Eigen::Index residual =
      p.residual_modes >= 0 ? p.residual_modes : std::max<Eigen::Index>(pairs, 10);
  modal::ModalBasis basis;
  try {
    design::ValidateProblem(p);
    model::ValidateStructure(p.structure, p.validation);
    basis = modal::ComputeModes(p.structure, std::min(big_n - 1, pairs + residual), p.modal);
  } catch (const InputError& e) {
    // Errors of the design itself (modes, gains) name where the structure came from: the
    // scenario entry and its files, or the flags.
    throw model::NamingOrigin(e, p.structure.source);
  }
  const Eigen::VectorXd rm = design::RowMinima(basis);
  // The same ranking the thesis criterion chooses from (its first `pairs` stations).
  const std::vector<design::RankedStation> ranking = design::ThesisRanking(rm);
  auto tied = [&ranking](size_t i) {
    const int g = ranking[i].tie_group;
    return (i > 0 && ranking[i - 1].tie_group == g) ||
           (i + 1 < ranking.size() && ranking[i + 1].tie_group == g);
  };
  const std::string tie_rule = fmt::format(
      "row minima within {:g} x the largest are tied and ranked by station number, lower first; "
      "the thesis criterion takes the first {} of this ranking",
      design::kThesisTieTolerance, pairs);
  std::vector<design::PlacementScore> scores;
  for (auto c : {design::Criterion::kThesis, design::Criterion::kConditioning}) {
    scores.push_back(design::ScorePlacement(basis, rm, c, design::PlaceStations(basis, pairs, c)));
  }
  const Eigen::Index shown = std::min(top, big_n);
  if (f.json) {
    nlohmann::json j;
    j["modes_used"] = basis.count();
    j["complete"] = basis.complete;
    nlohmann::json rows = nlohmann::json::array();
    for (Eigen::Index i = 0; i < shown; ++i) {
      const auto& s = ranking[static_cast<size_t>(i)];
      rows.push_back({{"rank", i + 1},
                      {"station", s.station},
                      {"row_min", s.row_min},
                      {"tie_group", s.tie_group},
                      {"tied", tied(static_cast<size_t>(i))}});
    }
    j["thesis_ranking"] = rows;
    j["thesis_tie_rule"] = tie_rule;
    nlohmann::json sets = nlohmann::json::array();
    for (const auto& s : scores) {
      sets.push_back({{"criterion", design::CriterionName(s.criterion)},
                      {"stations", s.stations},
                      {"location_index", s.location_index},
                      {"sigma_min", s.sigma_min},
                      {"condition", s.condition},
                      {"gain_per_unit_lambda", 1.0 / (s.sigma_min * s.sigma_min)}});
    }
    j["placements"] = sets;
    std::cout << j.dump(2) << '\n';
    return kExitOk;
  }
  std::cout << fmt::format("Location ranking for {} pairs on {} ({} DOF; row minima over {} {} "
                           "modes)\n\n",
                           pairs, p.structure.name, big_n, basis.count(),
                           basis.complete ? "(all)" : "computed");
  std::cout << "Thesis criterion (Ch. 3, Steps 1-2): stations by row minimum min_j |Phi_ij|\n";
  std::cout << "  rank  station   row min\n";
  bool any_tie = false;
  for (Eigen::Index i = 0; i < shown; ++i) {
    const auto& s = ranking[static_cast<size_t>(i)];
    const bool t = tied(static_cast<size_t>(i));
    any_tie = any_tie || t;
    std::cout << fmt::format("  {:>4}  {:>7}   {:.4g}{}\n", i + 1, s.station, s.row_min,
                             t ? fmt::format("   (tied, group {})", s.tie_group + 1) : "");
  }
  if (any_tie) std::cout << fmt::format("  Ties: {}.\n", tie_rule);
  std::cout << "\nChosen sets (||C1|| <= max Lambda* / sigma_min^2):\n";
  std::cout << "  criterion      stations                J        sigma_min   condition   "
               "1/sigma_min^2\n";
  for (const auto& s : scores) {
    std::cout << fmt::format("  {:<13}  {:<22}  {:<8.4g} {:<11.4g} {:<11.4g} {:.4g}\n",
                             design::CriterionName(s.criterion),
                             fmt::format("{{{}}}", fmt::join(s.stations, ",")), s.location_index,
                             s.sigma_min, s.condition, 1.0 / (s.sigma_min * s.sigma_min));
  }
  return kExitOk;
}

int RunModelChain(const StructureFlags& f, const std::string& out_dir) {
  if (f.boundary.empty() || f.chain_dof <= 0) {
    throw InputError("model chain: give --chain N (>= 1) and --boundary");
  }
  const model::Structure s = ChainFromFlags(f);
  const auto dir = std::filesystem::path(out_dir);
  std::error_code error;
  std::filesystem::create_directories(dir, error);
  if (error || !std::filesystem::is_directory(dir)) {
    throw InputError(fmt::format(
        "model chain: --out '{}' is not a directory and cannot be created ({}); give a "
        "directory (created if missing)",
        out_dir, error ? error.message() : "a file of that name exists"));
  }
  model::WriteMatrixMarket((dir / "M.mtx").string(), s.mass, true);
  model::WriteMatrixMarket((dir / "K.mtx").string(), s.stiffness, true);
  std::cout << fmt::format("wrote {} and {} ({} DOF, {})\n", (dir / "M.mtx").string(),
                           (dir / "K.mtx").string(), s.dof(), f.boundary);
  return kExitOk;
}

}  // namespace

void AddDesignCommands(CLI::App& app, std::function<int()>& run) {
  auto sf = std::make_shared<StructureFlags>();
  auto df = std::make_shared<DesignFlags>();
  CLI::App* design = app.add_subcommand(
      "design", "DOFC gains C1, C2, closed-loop modes and the Theorem 2.1 certificate");
  AddStructureOptions(design, *sf);
  AddDesignOptions(design, *df);
  design->footer(
      "Exit status: 0 certified stable (continuous, and sampled when a rate is known), 1 other "
      "error, 2 bad input, 3 not certified (continuous or sampled loop).\n"
      "Mode shapes: mass-normalised (Phi^T M Phi = I), ascending omega, each one's largest "
      "|entry| positive.\n"
      "Example: dofc design deploy/scenarios/ex21.pbtxt\n"
      "         dofc design --mass M.mtx --stiffness K.mtx --modal-damping 0.005 --place 8 "
      "--added-damping 0.05,... --json");
  design->callback([&run, sf, df] { run = [sf, df] { return RunDesignCommand(*sf, *df); }; });

  auto pf = std::make_shared<StructureFlags>();
  auto top = std::make_shared<Eigen::Index>(20);
  CLI::App* place = app.add_subcommand(
      "place", "Rank S/A stations by the thesis criterion and compare with the conditioning one");
  AddStructureOptions(place, *pf);
  place->add_option("--top", *top, "How many stations of the ranking to list (default 20)");
  place->callback([&run, pf, top] { run = [pf, top] { return RunPlaceCommand(*pf, *top); }; });

  auto mf = std::make_shared<StructureFlags>();
  auto out = std::make_shared<std::string>(".");
  CLI::App* model = app.add_subcommand("model", "Write structures as Matrix Market files");
  CLI::App* chain = model->add_subcommand("chain", "A lumped-mass chain: writes M.mtx and K.mtx");
  chain->add_option("--chain", mf->chain_dof, "Number of masses")->required();
  chain->add_option("--chain-masses", mf->chain_masses, "Masses [kg]")->delimiter(',');
  chain->add_option("--chain-springs", mf->chain_springs, "Springs [N/m]")->delimiter(',');
  chain->add_option("--boundary", mf->boundary, "FIXED_FIXED, FIXED_FREE or FREE_FREE")
      ->required()
      ->check(CLI::IsMember({"FIXED_FIXED", "FIXED_FREE", "FREE_FREE"}));
  chain->add_option("--out", *out, "Output directory (default .)");
  chain->callback([&run, mf, out] { run = [mf, out] { return RunModelChain(*mf, *out); }; });
  model->require_subcommand(1);
}

}  // namespace dofc::nodes
