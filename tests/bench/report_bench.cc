// The testbed's report step on a long run (issue 13): a 30-DOF cantilever, 3 pairs, 200 Hz,
// 1 s of command delay (200 periods), 100,000 steps simulated offline with the testbed's own
// law and written as trajectory.csv; then the report's phases timed one by one: reading the
// CSV, the prediction (the sampled loop with the delays: an eigenproblem of order
// 2r + 2n d), the measurement (the identified loop: same order). The prediction is the
// baseline of the same run: the measurement should cost about as much, not (d x state)^3.
//   dofc_report_bench [--steps 100000] [--delay-ms 1000] [--json out.json]
#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>

#include "sim/delayed_loop.hpp"
#include "testbed/run_analysis.hpp"
#include "testbed/run_model.hpp"

namespace {

double Since(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"report step timing (issue 13)"};
  int64_t steps = 100000;
  double delay_ms = 1000;
  std::string json_out;
  app.add_option("--steps", steps, "Recorded steps (default 100000)");
  app.add_option("--delay-ms", delay_ms, "Command delay [ms] (default 1000)");
  app.add_option("--json", json_out, "Write the timings here");
  CLI11_PARSE(app, argc, argv);
  namespace fs = std::filesystem;
  const fs::path dir = fs::temp_directory_path() / fmt::format("dofc-report-bench-{}", getpid());
  fs::create_directories(dir);
  const double rate_hz = 200.0;
  std::ofstream(dir / "s.pbtxt") << fmt::format(
      "name: \"bench\"\n"
      "structure {{ chain {{ dof: 30 masses: [1] springs: [100] boundary: FIXED_FREE }}\n"
      "  modal_damping: 0.005 }}\n"
      "pairs {{ place: 3 }}\n"
      "design {{ added_damping: [0.05, 0.04, 0.03] }}\n"
      "initial {{ thesis_step: true }}\n"
      "run {{ rate_hz: {} duration_s: {} }}\n"
      "network {{ rule {{ to: \"plant\" delay_ms: {} }} max_data_age_ms: {} }}\n",
      rate_hz, static_cast<double>(steps) / rate_hz, delay_ms, delay_ms + 1000);
  const dofc::nodes::RunModel m =
      dofc::nodes::LoadRunModel((dir / "s.pbtxt").string(), "lockstep", 0.0, 0.0);
  const Eigen::MatrixXi delays = dofc::nodes::LoopDelays(m.network.plan, m.design.stations);
  // Offline run with the testbed's law, as `dofc simulate` does.
  auto t0 = std::chrono::steady_clock::now();
  std::unique_ptr<dofc::nodes::LivePlant> plant = m.MakeLivePlant();
  const auto n = static_cast<Eigen::Index>(m.design.stations.size());
  dofc::sim::DelayedDofcLaw law(m.design.gains.rate, m.design.gains.displacement, delays,
                                m.max_age_steps());
  dofc::nodes::Trajectory t;
  t.modes = plant->modes();
  t.pairs = n;
  Eigen::VectorXd rate(n), disp(n), u(n);
  for (int64_t k = 0; k < steps; ++k) {
    plant->Outputs(rate, disp);
    law.Command(rate, disp, u);
    t.Append(k, static_cast<double>(k) / rate_hz, m.design.basis.omega_rad_s, plant->ModalState(),
             u);
    plant->Step(u);
  }
  t.Append(steps, static_cast<double>(steps) / rate_hz, m.design.basis.omega_rad_s,
           plant->ModalState(), Eigen::VectorXd::Zero(n));
  t.WriteCsv((dir / "trajectory.csv").string());
  const double simulate_s = Since(t0);

  t0 = std::chrono::steady_clock::now();
  const dofc::nodes::Trajectory back =
      dofc::nodes::Trajectory::ReadCsv((dir / "trajectory.csv").string());
  const double read_s = Since(t0);
  t0 = std::chrono::steady_clock::now();
  const dofc::sim::DiscretePlant dp = m.MakePlant();
  const dofc::design::SampledPrediction predicted =
      dofc::design::PredictSampledLoop(dp, m.design.gains, delays, m.max_age_steps());
  const double predict_s = Since(t0);
  t0 = std::chrono::steady_clock::now();
  Eigen::MatrixXd states = back.ModalStates();
  Eigen::MatrixXd forces(n, static_cast<Eigen::Index>(back.count()) - 1);
  for (Eigen::Index k = 0; k < forces.cols(); ++k) {
    for (Eigen::Index i = 0; i < n; ++i) {
      forces(i, k) = back.rows[static_cast<size_t>(k) * back.width() + 3 +
                               2 * static_cast<size_t>(back.modes) + static_cast<size_t>(i)];
    }
  }
  const dofc::nodes::ModesReport measured =
      dofc::nodes::MeasureModes(m, dp, predicted, delays, states, forces, false);
  const double measure_s = Since(t0);
  const double csv_mb = static_cast<double>(fs::file_size(dir / "trajectory.csv")) / 1e6;
  fs::remove_all(dir);

  nlohmann::json j = {{"steps", steps},
                      {"delay_ms", delay_ms},
                      {"delay_steps", delays.maxCoeff()},
                      {"modes", t.modes},
                      {"pairs", n},
                      {"loop_states", predicted.dim},
                      {"csv_mb", csv_mb},
                      {"simulate_s", simulate_s},
                      {"read_csv_s", read_s},
                      {"predict_s", predict_s},
                      {"measure_s", measure_s},
                      {"report_step_s", read_s + predict_s + measure_s},
                      {"measure_over_predict", measure_s / predict_s},
                      {"method", measured.method},
                      {"identification", measured.identification}};
  nlohmann::json modes = nlohmann::json::array();
  for (const auto& mm : measured.modes) modes.push_back(dofc::nodes::ModeToJson(mm));
  j["modes_measured"] = modes;
  std::cout << j.dump(2) << '\n';
  if (!json_out.empty()) std::ofstream(json_out) << j.dump(2) << '\n';
  return 0;
}
