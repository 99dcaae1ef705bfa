#include "design/designer.hpp"

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <chrono>
#include <cmath>
#include <set>

#include "model/input_error.hpp"

namespace dofc::design {
namespace {

using model::InputError;

Eigen::Index PairCount(const DesignProblem& p) {
  return p.stations.empty() ? p.place : static_cast<Eigen::Index>(p.stations.size());
}

void CheckTargets(const std::vector<double>& v, Eigen::Index n, const char* what, bool strict) {
  if (static_cast<Eigen::Index>(v.size()) != n) {
    throw InputError(
        fmt::format("Design: got {} {} entries, expected {} (one per pair)", v.size(), what, n));
  }
  for (size_t i = 0; i < v.size(); ++i) {
    if (!std::isfinite(v[i]) || (strict ? v[i] <= 0.0 : v[i] < 0.0)) {
      throw InputError(fmt::format("Design: {}[{}] = {} must be finite and {} 0", what, i + 1, v[i],
                                   strict ? ">" : ">="));
    }
  }
}

double Seconds(std::chrono::steady_clock::time_point since) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - since).count();
}

}  // namespace

void ValidateProblem(const DesignProblem& p) {
  const Eigen::Index big_n = p.structure.dof();
  const Eigen::Index n = PairCount(p);
  if (!p.stations.empty() && p.place > 0) {
    throw InputError("Design: give either stations or a number of pairs to place, not both");
  }
  if (n < 1) {
    throw InputError("Design: no S/A pairs: give stations (e.g. --stations 2,9) or --place N");
  }
  if (n > big_n) {
    throw InputError(fmt::format("Design: {} pairs but the structure has only {} DOF", n, big_n));
  }
  std::set<int> seen;
  for (size_t i = 0; i < p.stations.size(); ++i) {
    const int s = p.stations[i];
    if (s < 1 || s > big_n) {
      throw InputError(
          fmt::format("Design: {}[{}] = {} is out of range 1..{} (stations are 1-based "
                      "DOF indices)",
                      p.stations_origin, i + 1, s, big_n));
    }
    if (!seen.insert(s).second) {
      throw InputError(
          fmt::format("Design: {}[{}] = {} is repeated; each station carries one "
                      "S/A pair",
                      p.stations_origin, i + 1, s));
    }
  }
  if (p.added_damping.empty() == p.rate_diag.empty()) {
    throw InputError(
        "Design: give exactly one of the added damping ratios (--added-damping) or the Lambda* "
        "diagonal (--rate-diag)");
  }
  if (!p.added_damping.empty()) CheckTargets(p.added_damping, n, "added damping", true);
  if (!p.rate_diag.empty()) CheckTargets(p.rate_diag, n, "rate diagonal (Lambda*)", true);
  if (!p.displacement_diag.empty()) {
    // Zero entries are allowed: no displacement feedback on that mode (C2 stays PSD).
    CheckTargets(p.displacement_diag, n, "displacement diagonal (Omega-bar)", false);
  }
  const auto& cl = p.closed_loop;
  if (!(cl.pair_mass_kg >= 0.0) || !(cl.sensor_lag_beta_per_s >= 0.0) ||
      !(cl.actuator.beta1_per_s >= 0.0) || !(cl.actuator.beta2_per_s2 >= 0.0)) {
    throw InputError(fmt::format(
        "Design: pair mass {}, sensor lag beta {}, actuator beta1 {} and beta2 {} must be >= 0",
        cl.pair_mass_kg, cl.sensor_lag_beta_per_s, cl.actuator.beta1_per_s,
        cl.actuator.beta2_per_s2));
  }
  if (p.residual_modes < -1) {
    throw InputError(fmt::format("Design: residual modes = {}, expected >= 0", p.residual_modes));
  }
}

DesignResult RunDesign(const DesignProblem& p) {
  const auto start = std::chrono::steady_clock::now();
  model::ValidateStructure(p.structure, p.validation);
  ValidateProblem(p);
  const double validate_s = Seconds(start);
  const Eigen::Index big_n = p.structure.dof();
  const Eigen::Index n = PairCount(p);
  const Eigen::Index residual =
      p.residual_modes >= 0 ? p.residual_modes : std::max<Eigen::Index>(n, 10);
  const Eigen::Index count = std::min(big_n - 1, n + residual);

  DesignResult r;
  r.elapsed_validate_s = validate_s;
  const auto modal_start = std::chrono::steady_clock::now();
  r.basis = modal::ComputeModes(p.structure, std::max<Eigen::Index>(count, n), p.modal);
  r.elapsed_modal_s = Seconds(modal_start);
  if (r.basis.count() < n) {
    throw InputError(fmt::format("Design: {} pairs need {} modes but only {} were computed", n, n,
                                 r.basis.count()));
  }
  auto phase = std::chrono::steady_clock::now();
  r.row_minima = RowMinima(r.basis);
  for (Criterion c : {Criterion::kThesis, Criterion::kConditioning}) {
    r.placements.push_back(ScorePlacement(r.basis, r.row_minima, c, PlaceStations(r.basis, n, c)));
  }
  r.placed = p.stations.empty();
  r.stations =
      r.placed ? r.placements[p.criterion == Criterion::kThesis ? 0 : 1].stations : p.stations;
  r.elapsed_placement_s = Seconds(phase);
  phase = std::chrono::steady_clock::now();

  Eigen::VectorXd rate_diag(n);
  if (!p.rate_diag.empty()) {
    rate_diag = Eigen::Map<const Eigen::VectorXd>(p.rate_diag.data(), n);
  } else {
    for (Eigen::Index i = 0; i < n; ++i) {
      rate_diag(i) = 2.0 * p.added_damping[static_cast<size_t>(i)] * r.basis.omega_rad_s(i);
      if (rate_diag(i) <= 0.0) {
        throw InputError(fmt::format(
            "Design: added damping for mode {} gives Lambda* = 0 because omega_{} = 0 (rigid-body "
            "mode); prescribe Lambda* directly (design {{ rate_diag: [...] }} or --rate-diag)",
            i + 1, i + 1));
      }
    }
  }
  const Eigen::VectorXd disp_diag =
      p.displacement_diag.empty()
          ? Eigen::VectorXd()
          : Eigen::VectorXd(Eigen::Map<const Eigen::VectorXd>(p.displacement_diag.data(), n));
  r.gains = SynthesizeGains(r.basis, r.stations, rate_diag, disp_diag, p.max_condition);
  r.communication =
      MakeCommunicationGraph(p.communication, p.structure, r.stations, p.communication_origin);
  const Gains full_gains = r.gains;
  if (!r.communication.full()) {
    const Eigen::MatrixXd theta_i = StationRows(r.basis, r.stations).leftCols(n);
    r.rate_sparse = SynthesizeSparseGain(theta_i, rate_diag, r.communication);
    r.gains.rate = r.rate_sparse->c;
    if (disp_diag.size() == n) {
      r.displacement_sparse = SynthesizeSparseGain(theta_i, disp_diag, r.communication);
      r.gains.displacement = r.displacement_sparse->c;
    }
  }

  r.elapsed_gains_s = Seconds(phase);
  phase = std::chrono::steady_clock::now();
  r.closed_loop = AnalyseClosedLoop(p.structure, r.basis, r.stations, r.gains, p.closed_loop);
  if (!r.communication.full()) {
    r.full_law = AnalyseClosedLoop(p.structure, r.basis, r.stations, full_gains, p.closed_loop);
    Gains diagonal = full_gains;
    const CommunicationGraph none =
        MakeCommunicationGraph("decentralized", p.structure, r.stations, p.communication_origin);
    const Eigen::MatrixXd theta_i = StationRows(r.basis, r.stations).leftCols(n);
    diagonal.rate = SynthesizeSparseGain(theta_i, rate_diag, none).c;
    if (disp_diag.size() == n) {
      diagonal.displacement = SynthesizeSparseGain(theta_i, disp_diag, none).c;
    }
    r.decentralized_law =
        AnalyseClosedLoop(p.structure, r.basis, r.stations, diagonal, p.closed_loop);
  }
  r.elapsed_closed_loop_s = Seconds(phase);
  phase = std::chrono::steady_clock::now();
  Gains zero = r.gains;
  zero.rate.setZero();
  zero.displacement.setZero();
  ClosedLoopOptions plain;
  plain.full_limit = p.closed_loop.full_limit;
  plain.reference_solver = p.closed_loop.reference_solver;
  r.open_loop = AnalyseClosedLoop(p.structure, r.basis, r.stations, zero, plain);
  r.elapsed_open_loop_s = Seconds(phase);
  phase = std::chrono::steady_clock::now();

  // The ideal loop decides the certificate's eigenvalue fallback (Theorem 2.1 is about it).
  double full_max_re = std::numeric_limits<double>::quiet_NaN();
  const bool ideal_is_closed_loop =
      !(p.closed_loop.sensor_lag_beta_per_s > 0.0) && !p.closed_loop.actuator.enabled();
  if (!r.closed_loop.reduced && ideal_is_closed_loop) {
    full_max_re = r.closed_loop.max_real_part;  // the same state matrix, solved once
  } else if (!r.closed_loop.reduced) {
    ClosedLoopOptions ideal;
    ideal.full_limit = p.closed_loop.full_limit;
    ideal.reference_solver = p.closed_loop.reference_solver;
    ideal.pair_mass_kg = p.closed_loop.pair_mass_kg;
    full_max_re = AnalyseClosedLoop(p.structure, r.basis, r.stations, r.gains, ideal).max_real_part;
  }
  r.certificate = CheckCertificate(p.structure, r.basis, r.stations, r.gains, full_max_re);
  r.controllability = Controllability(r.basis, r.stations);
  r.location_index = LocationIndex(r.row_minima, r.stations);
  r.elapsed_certificate_s = Seconds(phase);
  r.elapsed_total_s = Seconds(start);
  return r;
}

}  // namespace dofc::design
