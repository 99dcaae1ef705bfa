#include "testbed/run_model.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "model/input_checks.hpp"
#include "model/input_error.hpp"
#include "sim/newmark_plant.hpp"
#include "testbed/trajectory_reader.hpp"
#include "testbed/trajectory_stream.hpp"

namespace dofc::nodes {

bool RunModel::Records(const std::string& topic) const {
  return recorded_topics.empty() ||
         std::find(recorded_topics.begin(), recorded_topics.end(), topic) != recorded_topics.end();
}

int64_t RunModel::steps() const { return static_cast<int64_t>(std::llround(duration_s * rate_hz)); }

std::vector<int> RunModel::ListenTo(int station) const {
  const auto& st = design.stations;
  const auto me = static_cast<int>(std::find(st.begin(), st.end(), station) - st.begin());
  std::vector<int> peers;
  for (int j = 0; j < static_cast<int>(st.size()); ++j) {
    if (j != me && design.communication.Allowed(me, j)) peers.push_back(st[static_cast<size_t>(j)]);
  }
  return peers;
}

int RunModel::max_age_steps() const {
  return static_cast<int>(std::min(1e6, std::floor(network.max_data_age_s * rate_hz + 1e-9)));
}

sim::DiscretePlant RunModel::MakePlant() const {
  sim::DiscretePlant plant(
      sim::BuildPlant(problem.structure, design.basis, design.stations, plant_options),
      1.0 / rate_hz, saturation_n);
  plant.Reset(initial_state);
  return plant;
}

std::unique_ptr<LivePlant> RunModel::MakeLivePlant() const {
  if (!newmark) return MakeExactPlant(MakePlant());
  if (kept_plant) return std::move(kept_plant);  // built by LoadRunModel (kKeep), handed over once
  sim::NewmarkOptions o;
  o.pair_mass_kg = plant_options.pair_mass_kg;
  o.cubic_ratio = cubic_ratio;
  o.saturation_n = saturation_n;
  o.threads = plant_threads;
  auto p = std::make_unique<sim::NewmarkPlant>(problem.structure, design.stations, o,
                                               1.0 / rate_hz);
  return MakeNewmarkPlant(std::move(p), design.basis.phi, initial_state);
}

RunModel LoadRunModel(const std::string& path, const std::string& mode, double rate_hz,
                      double duration_s, PlantCheck plant_check) {
  const scenario::LoadedScenario s =
      path.empty() ? scenario::ParseScenario(scenario::DefaultScenarioText(), "<embedded ex21>", ".")
                   : scenario::LoadScenario(path);
  RunModel m;
  m.problem = scenario::ToDesignProblem(s);
  const auto& run = s.proto().run();
  m.mode = run.mode() == scenario::Run::REALTIME ? ClockMode::kRealtime : ClockMode::kLockstep;
  // 0 is "not given" (proto3); any other value, NaN and negatives included, is checked.
  if (run.rate_hz() != 0.0) {
    m.rate_hz = model::CheckRateHz(run.rate_hz(), {s.Where("run.rate_hz"), "run.rate_hz"});
  }
  if (run.duration_s() != 0.0) {
    m.duration_s =
        model::CheckDurationS(run.duration_s(), {s.Where("run.duration_s"), "run.duration_s"});
  }
  if (mode == "realtime") m.mode = ClockMode::kRealtime;
  if (mode == "lockstep") m.mode = ClockMode::kLockstep;
  // The overrides come from flags (0: not given); the nodes' CLIs refuse an explicit 0.
  if (rate_hz != 0.0) m.rate_hz = model::CheckRateHz(rate_hz, {"Command line", "--rate"});
  if (duration_s != 0.0) {
    m.duration_s = model::CheckDurationS(duration_s, {"Command line", "--duration"});
  }
  // With a flag the step count may come from a flag and the scenario together: name both.
  const char* flags = rate_hz != 0.0 && duration_s != 0.0 ? "--rate and --duration"
                      : rate_hz != 0.0                    ? "--rate"
                      : duration_s != 0.0                 ? "--duration"
                                                          : nullptr;
  model::CheckRunSteps(
      m.rate_hz, m.duration_s,
      flags == nullptr ? model::Origin{s.Where("run"), "run"}
                       : model::Origin{"Command line",
                                       fmt::format("{} with run {{ }} at {}", flags, s.Where("run"))});
  try {
    m.design = design::RunDesign(m.problem);
  } catch (const model::InputError& e) {
    throw model::NamingOrigin(e, m.problem.structure.source);
  }
  m.network = scenario::LoadNetwork(s, m.design.stations, m.mode == ClockMode::kRealtime,
                                    m.rate_hz, m.duration_s);
  m.plant_options.pair_mass_kg = m.problem.closed_loop.pair_mass_kg;
  m.plant_options.sensor_lag_beta_per_s = m.problem.closed_loop.sensor_lag_beta_per_s;
  if (!m.problem.closed_loop.actuator.compensated) {
    m.plant_options.actuator_beta1_per_s = m.problem.closed_loop.actuator.beta1_per_s;
    m.plant_options.actuator_beta2_per_s2 = m.problem.closed_loop.actuator.beta2_per_s2;
  }
  m.saturation_n = s.proto().design().actuator().saturation();
  m.recorded_topics.assign(s.proto().recording().topics().begin(),
                           s.proto().recording().topics().end());
  const auto& safety = s.proto().safety();
  if (safety.has_max_energy_ratio()) {
    m.safety.max_energy_ratio = safety.max_energy_ratio();
    if (!(std::isfinite(m.safety.max_energy_ratio) && m.safety.max_energy_ratio > 1.0)) {
      throw model::InputError(fmt::format(
          "{}: safety.max_energy_ratio = {}: expected a finite ratio > 1 (the energy may not "
          "exceed this multiple of E(0); default 100)",
          s.Where("safety.max_energy_ratio"), m.safety.max_energy_ratio));
    }
  }
  m.safety.max_force_n = safety.max_force();
  if (!(std::isfinite(m.safety.max_force_n) && m.safety.max_force_n >= 0.0)) {
    throw model::InputError(fmt::format(
        "{}: safety.max_force = {}: expected a finite force >= 0 [N] (0: no limit)",
        s.Where("safety.max_force"), m.safety.max_force_n));
  }
  m.trajectory_max_bytes = static_cast<uint64_t>(
      model::CheckNonNegative(s.proto().trajectory().max_size_mb(),
                              {s.Where("trajectory.max_size_mb"), "trajectory.max_size_mb"}, "MiB",
                              1e9) *
      1024.0 * 1024.0);
  m.cubic_ratio = model::CheckNonNegative(
      s.proto().structure().cubic_ratio(),
      {s.Where("structure.cubic_ratio"), "structure.cubic_ratio"}, "", 1e12);
  const auto integrator = run.integrator();
  m.newmark = integrator == scenario::Run::NEWMARK ||
              (integrator == scenario::Run::INTEGRATOR_UNSPECIFIED && m.cubic_ratio > 0.0);
  if (m.cubic_ratio < 0.0 || (m.cubic_ratio > 0.0 && !m.newmark)) {
    throw model::InputError(fmt::format(
        "{}: structure.cubic_ratio = {}: expected >= 0, and cubic springs need run {{ integrator: "
        "NEWMARK }} (the exact integrator is linear)",
        s.Where("structure.cubic_ratio"), m.cubic_ratio));
  }
  if (run.plant_threads() != 0) {
    if (run.plant_threads() < 1 || run.plant_threads() > sim::kMaxThreads || !m.newmark) {
      throw model::InputError(fmt::format(
          "{}: run.plant_threads = {}: expected 1..{} with run {{ integrator: NEWMARK }} (the "
          "threads of the Newmark plant's passes; 0 or absent: 1)",
          s.Where("run.plant_threads"), run.plant_threads(), sim::kMaxThreads));
    }
    m.plant_threads = run.plant_threads();
  }
  if (m.newmark && (m.plant_options.has_lag() || m.plant_options.has_actuator())) {
    throw model::InputError(fmt::format(
        "{}: the NEWMARK integrator does not model sensor lag or actuator dynamics yet; remove "
        "design.sensor_lag_beta / design.actuator or use the EXACT integrator",
        s.Where("run.integrator")));
  }
  const auto& init = s.proto().initial();
  const sim::PlantStateSpace plant =
      sim::BuildPlant(m.problem.structure, m.design.basis, m.design.stations, m.plant_options);
  // Physical initial conditions at DOFs: checked here, where the structure's size is known.
  const Eigen::Index big_n = m.problem.structure.dof();
  auto dof_values = [&](const auto& entries, const char* field, const char* unit, auto value) {
    std::vector<sim::DofValue> out;
    const std::string dotted = std::string("initial.") + field;
    for (int i = 0; i < entries.size(); ++i) {
      const auto& e = entries.Get(i);
      const double v = value(e);
      if (e.dof() < 1 || e.dof() > big_n) {
        throw model::InputError(
            fmt::format("{}: {}[{}].dof = {} is out of range 1..{} (DOFs are 1-based, as stations)",
                        s.Where(dotted, i), dotted, i + 1, e.dof(), big_n));
      }
      if (!std::isfinite(v) || std::abs(v) > 1e100) {
        throw model::InputError(fmt::format("{}: {}[{}] = {}: expected a finite value [{}]",
                                            s.Where(dotted, i), dotted, i + 1, v, unit));
      }
      for (const auto& seen : out) {
        if (seen.dof == static_cast<int>(e.dof())) {
          throw model::InputError(
              fmt::format("{}: {}[{}].dof = {} is given twice; give each DOF once",
                          s.Where(dotted, i), dotted, i + 1, e.dof()));
        }
      }
      out.push_back({static_cast<int>(e.dof()), v});
    }
    return out;
  };
  auto value = [](const auto& e) { return e.value(); };
  sim::PhysicalInitial physical;
  physical.displacement = dof_values(init.displacement(), "displacement", "m", value);
  physical.velocity = dof_values(init.velocity(), "velocity", "m/s", value);
  physical.static_load =
      dof_values(init.static_load(), "static_load", "N", [](const auto& e) { return e.force(); });
  const bool modal_given = init.modal_displacement_size() > 0 || init.modal_velocity_size() > 0;
  try {
    m.initial_state = sim::InitialPlantState(
        plant, m.problem.structure, m.design.basis, m.design.stations, m.plant_options.pair_mass_kg,
        std::vector<double>(init.modal_displacement().begin(), init.modal_displacement().end()),
        std::vector<double>(init.modal_velocity().begin(), init.modal_velocity().end()),
        init.thesis_step() || (!modal_given && physical.empty()), physical);
  } catch (const model::InputError& e) {
    throw model::InputError(
        fmt::format("{}: initial.static_load: {}", s.Where("initial.static_load"), e.what()));
  }
  if (m.newmark && plant_check != PlantCheck::kSkip) {
    // Build it once here so a model it cannot integrate is refused before anything starts.
    try {
      std::unique_ptr<LivePlant> built = m.MakeLivePlant();
      if (plant_check == PlantCheck::kKeep) m.kept_plant = std::move(built);
    } catch (const std::invalid_argument& e) {
      throw model::InputError(fmt::format("{}: run.integrator NEWMARK: {}", s.Where("run"),
                                          e.what()));
    }
  }
  return m;
}

void Trajectory::Append(int64_t step, double time_s, const Eigen::VectorXd& omega,
                        const Eigen::VectorXd& state, const Eigen::VectorXd& force) {
  rows.push_back(static_cast<double>(step));
  rows.push_back(time_s);
  rows.push_back(sim::ModalEnergy(omega.head(modes), state));
  for (Eigen::Index i = 0; i < 2 * modes; ++i) rows.push_back(state(i));
  for (Eigen::Index i = 0; i < pairs; ++i) rows.push_back(i < force.size() ? force(i) : 0.0);
}

Eigen::MatrixXd Trajectory::ModalStates() const {
  Eigen::MatrixXd x(2 * modes, static_cast<Eigen::Index>(count()));
  for (size_t k = 0; k < count(); ++k) {
    for (Eigen::Index i = 0; i < 2 * modes; ++i) {
      x(i, static_cast<Eigen::Index>(k)) = rows[k * width() + 3 + static_cast<size_t>(i)];
    }
  }
  return x;
}

void Trajectory::WriteCsv(const std::string& path) const {
  TrajectoryStream out({.path = path, .modes = modes, .pairs = pairs});
  Eigen::VectorXd state(2 * modes), force(pairs);
  for (size_t k = 0; k < count(); ++k) {
    const double* row = &rows[k * width()];
    for (Eigen::Index i = 0; i < 2 * modes; ++i) state(i) = row[3 + i];
    for (Eigen::Index i = 0; i < pairs; ++i) force(i) = row[3 + 2 * modes + i];
    out.Append(static_cast<int64_t>(row[0]), row[1], row[2], state, force);
  }
  if (out.Finish() != TrajectoryStream::Status::kOk) {
    throw std::runtime_error(fmt::format("Trajectory: {}", out.error()));
  }
}

Trajectory Trajectory::ReadCsv(const std::string& path) {
  TrajectoryReader in(path);
  Trajectory t;
  t.modes = in.modes();
  t.pairs = in.pairs();
  in.ForEachRow([&](int64_t, std::span<const double> row) {
    t.rows.insert(t.rows.end(), row.begin(), row.end());
  });
  return t;
}

}  // namespace dofc::nodes
