#include "testbed/run_analysis.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

#include "sim/loop_identification.hpp"

namespace dofc::nodes {
namespace {

using nlohmann::json;

json Opt(const std::optional<double>& v) {
  return v && std::isfinite(*v) ? json(*v) : json(nullptr);
}

}  // namespace

ModesReport MeasureModes(const RunModel& m, const sim::DiscretePlant& plant,
                         const design::SampledPrediction& predicted, const Eigen::MatrixXi& delays,
                         const Eigen::MatrixXd& states, const Eigen::MatrixXd& forces,
                         bool time_varying) {
  ModesReport out;
  const auto n = m.design.stations.size();
  const double period_s = 1.0 / m.rate_hz;
  std::vector<sim::Pole> reference;
  for (const auto& p : m.design.closed_loop.poles) {
    if (!p.real) reference.push_back({p.lambda, p.damping_ratio, p.frequency_rad_s});
  }
  auto matched = design::MatchPoles(reference, predicted.poles, n);
  // The predicted poles refined on the plant-order characteristic matrix (the loop matrix's
  // delay line makes its eigenvalues sensitive); the measured ones are found the same way.
  for (auto& p : matched) {
    const auto z = sim::RefineLoopPole(plant.ad(), plant.bd(), plant.continuous().c_rate,
                                       plant.continuous().c_disp, m.design.gains.rate,
                                       m.design.gains.displacement, delays, m.max_age_steps(),
                                       std::exp(p.s * period_s));
    if (z) {
      const std::complex<double> s = std::log(*z) / period_s;
      p = {s, std::abs(s) > 0.0 ? -s.real() / std::abs(s) : 0.0, std::abs(s)};
    }
  }
  const Eigen::Index r = states.rows() / 2;
  const auto& cont = plant.continuous();
  const bool full_state = cont.dim() == 2 * cont.modes && cont.modes == r;

  // The identified loop, when it can stand for the run.
  sim::LoopIdentification ident;
  std::string why;
  if (time_varying) {
    why = "the loop is time-varying (loss, jitter, outages, crashes or time windows): no fixed map "
          "to identify";
  } else if (!full_state) {
    why = "the plant has sensor-lag or actuator states that the record does not hold";
  } else {
    sim::LoopRecord rec{states, forces, period_s};
    sim::LoopStructure st;
    st.c_rate = cont.c_rate;
    st.c_disp = cont.c_disp;
    st.delays = delays;
    st.max_age_steps = m.max_age_steps();
    for (const auto& p : matched) st.seeds.push_back(std::exp(p.s * period_s));
    ident = sim::IdentifyLoop(rec, st);
    out.identification = {{"ok", ident.ok},
                          {"note", ident.note},
                          {"samples", ident.samples},
                          {"states", ident.states},
                          {"plant_residual", ident.plant_residual},
                          {"law_residual", ident.law_residual}};
    if (ident.ok) {
      const double gain_scale = std::max(m.design.gains.rate.norm(), 1e-300);
      out.identification["rate_gain_relative_error"] =
          (ident.c1 - m.design.gains.rate).norm() / gain_scale;
      if (ident.law_residual > 0.05) {
        why = fmt::format("the applied law does not fit one fixed law (relative residual {:.3g} "
                          "> 0.05: held or late commands, epoch changes)",
                          ident.law_residual);
      }
    } else {
      why = "identification failed: " + ident.note;
    }
  }
  const bool identified = ident.ok && why.empty();
  out.method = identified ? "identified" : "envelope";
  out.why = identified ? "a time-invariant loop with every plant state recorded" : why;

  // Per mode, excitation from the record itself (as IdentifyLoop judges it).
  Eigen::VectorXd peak = Eigen::VectorXd::Zero(r);
  for (Eigen::Index k = 0; k < states.cols(); ++k) {
    for (Eigen::Index i = 0; i < r; ++i) {
      const double e = states(i, k) * states(i, k) + states(r + i, k) * states(r + i, k);
      if (std::isfinite(e)) peak(i) = std::max(peak(i), e);
    }
  }
  const double peak_all = r > 0 ? peak.maxCoeff() : 0.0;
  for (size_t i = 0; i < matched.size(); ++i) {
    ModeMeasurement mm;
    mm.mode = static_cast<int>(i) + 1;
    mm.frequency_rad_s = matched[i].frequency_rad_s;
    mm.predicted_damping_ratio = matched[i].damping_ratio;
    mm.continuous_damping_ratio = reference[i].damping_ratio;
    const auto ii = static_cast<Eigen::Index>(i);
    const bool excited = ii < r && peak_all > 0.0 && peak(ii) > 1e-18 * peak_all;
    if (!excited) {
      mm.note = peak_all > 0.0 ? fmt::format("mode {} is not excited in the record", i + 1)
                               : "the trajectory is identically zero (no initial energy)";
      out.modes.push_back(mm);
      continue;
    }
    if (ident.ok) {
      const sim::Pole got = i < ident.followed.size() && ident.followed[i]
                                ? *ident.followed[i]
                                : sim::NearestPole(ident.poles, matched[i]);
      mm.identified_damping_ratio = got.damping_ratio;
      mm.measured_frequency_rad_s = got.frequency_rad_s;
    }
    // An envelope needs the record to span half a period of the mode (and 20 samples): the
    // modal energy is smooth, but a few steps say nothing about its slope.
    const double omega = m.design.basis.omega_rad_s(ii);
    const double span_s = static_cast<double>(states.cols() - 1) * period_s;
    const double need_s = omega > 0.0 ? M_PI / omega : INFINITY;
    const bool envelope_ok = states.cols() >= 20 && span_s >= need_s;
    if (envelope_ok) {
      const double env = sim::EnvelopeDampingRatio(states, ii, omega, period_s);
      if (std::isfinite(env)) mm.envelope_damping_ratio = env;
    }
    mm.measured_damping_ratio = identified ? mm.identified_damping_ratio : mm.envelope_damping_ratio;
    if (!mm.measured_damping_ratio) {
      mm.note = identified ? "no identified pole"
                : !envelope_ok
                    ? fmt::format("the record ({} steps, {:.3g} s) is shorter than half a period "
                                  "of mode {} ({:.3g} s): too short for an envelope{}",
                                  states.cols(), span_s, i + 1, need_s,
                                  why.empty() ? "" : "; identification: " + why)
                    : "too few samples above rounding for an envelope";
    }
    out.modes.push_back(mm);
  }
  if (out.modes.empty() || std::none_of(out.modes.begin(), out.modes.end(), [](const auto& x) {
        return x.measured_damping_ratio.has_value();
      })) {
    out.method = "none";
  }
  return out;
}

json ModeToJson(const ModeMeasurement& m) {
  return {{"mode", m.mode},
          {"frequency", m.frequency_rad_s},
          {"predicted_damping_ratio", m.predicted_damping_ratio},
          {"measured_damping_ratio", Opt(m.measured_damping_ratio)},
          {"measured_note", m.note.empty() ? json(nullptr) : json(m.note)},
          {"identified_damping_ratio", Opt(m.identified_damping_ratio)},
          {"envelope_damping_ratio", Opt(m.envelope_damping_ratio)},
          {"measured_frequency", Opt(m.measured_frequency_rad_s)},
          {"continuous_damping_ratio", m.continuous_damping_ratio}};
}

json Verdict::ToJson() const {
  return {{"predicted_stable", predicted_stable},
          {"observed", observed},
          {"agrees", agrees ? json(*agrees) : json(nullptr)},
          {"reason", reason},
          {"step", step ? json(*step) : json(nullptr)}};
}

Verdict JudgeRun(bool predicted_stable, const EnergyProfile& energy, const json& interlock,
                 bool interrupted, const std::string& stop_reason) {
  Verdict v;
  v.predicted_stable = predicted_stable;
  const bool tripped = interlock.is_object() && interlock.value("tripped", false);
  if (tripped) {
    const std::string kind = interlock.value("kind", "");
    v.observed = kind == "force_limit" || kind == "non_finite_force" ? "interlocked" : "diverged";
    v.reason = fmt::format("the plant interlock tripped: {}",
                           interlock.value("reason", std::string("?")));
    if (interlock["step"].is_number()) v.step = interlock["step"].get<int64_t>();
    v.agrees = v.observed == "diverged" ? std::optional<bool>(!predicted_stable) : std::nullopt;
    return v;
  }
  if (!stop_reason.empty()) {
    v.observed = "interrupted";
    v.reason = stop_reason;
    return v;
  }
  if (interrupted) {
    v.observed = "interrupted";
    v.reason = fmt::format("the run was interrupted after {} steps", energy.rows);
    return v;
  }
  if (energy.rows < 2) {
    v.observed = "not_started";
    v.reason = "the plant recorded no step";
    return v;
  }
  const double first = energy.first_tenth_peak_j;
  const double last = energy.last_tenth_peak_j;
  if (!(first > 0.0) && !(last > 0.0)) {
    v.observed = "at_rest";
    v.reason = "no energy at any step: the structure started and stayed at rest (give an initial "
               "condition)";
    return v;
  }
  if (last > 1.01 * first) {
    v.observed = "diverged";
    if (energy.first_above_row >= 0) v.step = energy.first_above_row;
    v.reason = fmt::format("the energy grew: peak {:.4g} over the last tenth of the run against "
                           "{:.4g} over the first",
                           last, first);
  } else if (last < first) {
    v.observed = "decaying";
    v.reason = fmt::format("the energy decayed: peak {:.4g} over the last tenth of the run against "
                           "{:.4g} over the first",
                           last, first);
  } else {
    v.observed = "not_decaying";
    v.reason = fmt::format("the energy neither decayed nor grew beyond 1 %: peak {:.4g} over the "
                           "last tenth against {:.4g} over the first",
                           last, first);
  }
  v.agrees = predicted_stable == (v.observed == "decaying");
  return v;
}

}  // namespace dofc::nodes
