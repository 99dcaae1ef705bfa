#include "testbed/run_analysis.hpp"

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <algorithm>
#include <cmath>
#include <set>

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
  sim::LoopStructure st;
  std::string why;
  // The loop ran one fixed law on a fully recorded plant: a mode's own one-step fit holds.
  bool invariant = false;
  if (time_varying) {
    why = "the loop is time-varying (loss, jitter, outages, crashes or time windows): no fixed map "
          "to identify";
  } else if (!full_state) {
    why = "the plant has sensor-lag or actuator states that the record does not hold";
  } else {
    sim::LoopRecord rec{states, forces, period_s};
    st.c_rate = cont.c_rate;
    st.c_disp = cont.c_disp;
    st.delays = delays;
    st.max_age_steps = m.max_age_steps();
    for (const auto& p : matched) st.seeds.push_back(std::exp(p.s * period_s));
    ident = sim::IdentifyLoop(rec, st);
    invariant = true;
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
        invariant = false;
        why = fmt::format("the applied law does not fit one fixed law (relative residual {:.3g} "
                          "> 0.05: held or late commands, epoch changes)",
                          ident.law_residual);
      }
    } else {
      why = "identification failed: " + ident.note;
    }
  }
  const bool identified = ident.ok && why.empty();
  out.why = identified ? "a time-invariant loop with every plant state recorded" : why;
  // The record's first and last 60 %, identified the same way: a pole that the record
  // determines comes out the same from each part as from the whole.
  std::vector<sim::LoopIdentification> parts;
  if (identified) {
    const Eigen::Index steps = std::min(forces.cols(), states.cols() - 1);
    const Eigen::Index len = steps * 6 / 10;
    for (const Eigen::Index k0 : {Eigen::Index{0}, steps - len}) {
      const sim::LoopRecord part{states.middleCols(k0, len + 1), forces.middleCols(k0, len),
                                 period_s};
      parts.push_back(sim::IdentifyLoop(part, st));
    }
  }
  auto pole_of = [&](const sim::LoopIdentification& id, size_t i) -> std::optional<sim::Pole> {
    if (!id.ok) return std::nullopt;
    if (i < id.followed.size() && id.followed[i]) return *id.followed[i];
    if (id.poles.empty()) return std::nullopt;
    return sim::NearestPole(id.poles, matched[i]);
  };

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
    if (const auto got = pole_of(ident, i)) {
      mm.identified_damping_ratio = got->damping_ratio;
      mm.measured_frequency_rad_s = got->frequency_rad_s;
    }
    // Whether the record determines the identified pole: its parts agree.
    std::optional<double> spread;
    std::string undetermined;
    if (identified && mm.identified_damping_ratio) {
      const double whole = *mm.identified_damping_ratio;
      double worst = 0.0;
      std::vector<std::string> got;
      for (const auto& part : parts) {
        const auto p = pole_of(part, i);
        if (!p) {
          undetermined = part.ok ? "a part of the record has no pole near the predicted one"
                                 : "a part of the record (60 %) does not identify: " + part.note;
          break;
        }
        worst = std::max(worst, std::abs(p->damping_ratio - whole));
        got.push_back(fmt::format("{:.4g}", p->damping_ratio));
      }
      if (undetermined.empty()) {
        if (worst <= kSplitTolerance * std::abs(whole) + kSplitFloor) {
          spread = worst;
        } else {
          undetermined = fmt::format(
              "the record does not determine the identified loop: its first and last 60 % give "
              "damping {} against {:.4g} from the whole",
              fmt::join(got, " and "), whole);
        }
      }
    }
    const double omega = m.design.basis.omega_rad_s(ii);
    // The mode's own fit, on the whole record and on its two parts (as above).
    const sim::ModalFit fit =
        ii < r ? sim::FitModePole(states, ii, omega, period_s) : sim::ModalFit{};
    std::optional<double> fit_spread;
    if (fit.ok) {
      mm.modal_fit_damping_ratio = fit.pole.damping_ratio;
      const Eigen::Index len = (states.cols() - 1) * 6 / 10 + 1;
      double worst = 0.0;
      bool all = true;
      for (const Eigen::Index k0 : {Eigen::Index{0}, states.cols() - len}) {
        const sim::ModalFit p = sim::FitModePole(states.middleCols(k0, len), ii, omega, period_s);
        all = all && p.ok;
        if (p.ok) worst = std::max(worst, std::abs(p.pole.damping_ratio - fit.pole.damping_ratio));
      }
      if (all) fit_spread = worst;
    }
    // An envelope needs the record to span half a period of the mode (and 20 samples): the
    // modal energy is smooth, but a few steps say nothing about its slope.
    const double span_s = static_cast<double>(states.cols() - 1) * period_s;
    const double need_s = omega > 0.0 ? M_PI / omega : INFINITY;
    const bool envelope_ok = states.cols() >= 20 && span_s >= need_s;
    if (envelope_ok) {
      const double env = sim::EnvelopeDampingRatio(states, ii, omega, period_s);
      if (std::isfinite(env)) mm.envelope_damping_ratio = env;
    }
    // The fit must follow this mode's pole: with strong spillover a mode's coordinates can move
    // with a neighbour's pole (32 pairs on 64 modes: mode 32's at 4.447 rad/s, damping 0.0065,
    // while its own is at 4.476 rad/s, 0.0513). Then the fit says nothing about this mode.
    std::optional<sim::Pole> closer;
    if (fit.ok) {
      const double own = std::abs(fit.pole.s - matched[i].s);
      for (const auto& p : predicted.poles) {
        if (std::abs(p.s - matched[i].s) <= 1e-6 * std::abs(matched[i].s)) continue;  // its own
        if (std::abs(fit.pole.s - p.s) < own &&
            (!closer || std::abs(fit.pole.s - p.s) < std::abs(fit.pole.s - closer->s))) {
          closer = p;
        }
      }
    }
    const bool fit_ok =
        fit_spread && !closer &&
        *fit_spread <= kModalFitMaxRelativeUncertainty * std::abs(fit.pole.damping_ratio);
    if (spread) {
      mm.measured_by = "identified";
      mm.measured_damping_ratio = mm.identified_damping_ratio;
      mm.measured_uncertainty = *spread;
    } else if (invariant && fit_ok) {
      mm.measured_by = "modal_fit";
      mm.measured_damping_ratio = mm.modal_fit_damping_ratio;
      mm.measured_uncertainty = *fit_spread;
      mm.measured_frequency_rad_s = fit.pole.frequency_rad_s;
    } else if (!invariant && mm.envelope_damping_ratio) {
      mm.measured_by = "envelope";
      mm.measured_damping_ratio = mm.envelope_damping_ratio;
    }
    if (!mm.measured_damping_ratio) {
      if (invariant) {
        // Neither estimate holds: say what each found.
        const std::string own =
            !fit.ok ? "own-mode fit: " + fit.note
            : closer
                ? fmt::format(
                      "own-mode fit {:.4g} at {:.4g} rad/s, nearer another predicted "
                      "pole ({:.4g} rad/s, damping {:.4g}) than this mode's ({:.4g} "
                      "rad/s): its coordinates move with a neighbour's pole",
                      fit.pole.damping_ratio, fit.pole.frequency_rad_s, closer->frequency_rad_s,
                      closer->damping_ratio, matched[i].frequency_rad_s)
            : !fit_spread ? fmt::format("own-mode fit {:.4g}, but not on both parts of the record",
                                        fit.pole.damping_ratio)
                          : fmt::format(
                                "own-mode fit {:.4g}, but its parts differ by {:.2g} (> "
                                "{:.0f} %: coupled to other modes; residual {:.2g})",
                                fit.pole.damping_ratio, *fit_spread,
                                100 * kModalFitMaxRelativeUncertainty, fit.residual);
        mm.note = fmt::format("not determined: {}; {}",
                              !undetermined.empty() ? undetermined
                              : identified          ? "no identified pole"
                                                    : "identification: " + why,
                              own);
        mm.measured_frequency_rad_s.reset();
      } else {
        mm.note = !envelope_ok ? fmt::format(
                                     "the record ({} steps, {:.3g} s) is shorter than half a "
                                     "period of mode {} ({:.3g} s): too short for an envelope{}",
                                     states.cols(), span_s, i + 1, need_s,
                                     why.empty() ? "" : "; identification: " + why)
                               : "too few samples above rounding for an envelope";
      }
    }
    out.modes.push_back(mm);
  }
  std::set<std::string> used;
  for (const auto& x : out.modes) {
    if (!x.measured_by.empty()) used.insert(x.measured_by);
  }
  out.method = used.empty() ? "none" : used.size() == 1 ? *used.begin() : "mixed";
  if (out.method == "mixed" || out.method == "modal_fit") {
    out.why +=
        "; per mode (measured_by): the identified loop where the record determines it "
        "(its two parts agree), else the mode's own one-step fit";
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
          {"modal_fit_damping_ratio", Opt(m.modal_fit_damping_ratio)},
          {"measured_by", m.measured_by.empty() ? json(nullptr) : json(m.measured_by)},
          {"measured_uncertainty", Opt(m.measured_uncertainty)},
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

Verdict JudgeRun(bool predicted_stable, const EnergyProfile& energy,
                 const InterlockSummary* interlock, bool interrupted,
                 const std::string& stop_reason) {
  Verdict v;
  v.predicted_stable = predicted_stable;
  if (interlock && interlock->tripped) {
    const std::string& kind = interlock->kind;
    v.observed = kind == "force_limit" || kind == "non_finite_force" ? "interlocked" : "diverged";
    v.reason = fmt::format("the plant interlock tripped: {}", interlock->reason.value_or("?"));
    v.step = interlock->step;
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
