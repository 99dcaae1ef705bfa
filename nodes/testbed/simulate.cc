#include <fmt/format.h>

#include <iostream>

#include "design/design_command.hpp"
#include "sim/delayed_loop.hpp"
#include "sim/interlock.hpp"
#include "testbed/launcher.hpp"
#include "testbed/run_model.hpp"
#include "testbed/trajectory_stream.hpp"

namespace dofc::nodes {

int RunSimulate(const std::string& scenario, const std::string& out, double rate_hz,
                double duration_s) {
  const RunModel m = LoadRunModel(scenario, "lockstep", rate_hz, duration_s, PlantCheck::kKeep);
  std::unique_ptr<LivePlant> plant = m.MakeLivePlant();
  const auto n = static_cast<Eigen::Index>(m.design.stations.size());
  // The scenario's constant network delays, term by term, as the lockstep testbed runs them.
  const Eigen::MatrixXi delays = LoopDelays(m.network.plan, m.design.stations);
  sim::DelayedDofcLaw law(m.design.gains.rate, m.design.gains.displacement, delays,
                          m.max_age_steps());
  // Streamed like the testbed's (trajectory_stream.hpp): the same bytes, constant memory.
  const Eigen::Index modes = plant->modes();
  TrajectoryStream t({.path = out, .modes = modes, .pairs = n});
  const Eigen::VectorXd omega = m.design.basis.omega_rad_s.head(modes);
  auto append = [&](int64_t k, const Eigen::VectorXd& x, const Eigen::VectorXd& f) {
    t.Append(k, static_cast<double>(k) / m.rate_hz, sim::ModalEnergy(omega, x), x, f);
  };
  Eigen::VectorXd rate(n), disp(n), u(n);
  // The plant's interlock, as in the testbed (a lockstep run that trips equals this too).
  // x: the modal state of step k, computed once per step (next becomes it).
  Eigen::VectorXd x = plant->ModalState(), next(x.size());
  sim::Interlock interlock(m.safety, sim::ModalEnergy(omega, x));
  int64_t k = 0;
  bool last_row = false;
  for (; k < m.steps(); ++k) {
    plant->Outputs(rate, disp);
    law.Command(rate, disp, u);
    if (!interlock.CheckCommand(k, u)) {
      append(k, x, Eigen::VectorXd::Zero(n));
      last_row = true;
      break;
    }
    append(k, x, u);
    plant->Step(u);
    plant->ModalStateInto(next);
    x.swap(next);
    if (!interlock.CheckState(k + 1, x, sim::ModalEnergy(omega, x))) {
      if (interlock.trip().kind == sim::TripKind::kEnergy) {
        ++k;
      } else {
        last_row = true;
      }
      break;
    }
  }
  if (!last_row) {
    append(k, x, Eigen::VectorXd::Zero(n));  // the plant's state at step k
  }
  if (t.Finish() != TrajectoryStream::Status::kOk) {
    throw std::runtime_error(fmt::format("dofc simulate: {}", t.error()));
  }
  std::cout << fmt::format("dofc simulate: {} steps at {} Hz ({}, loop delay up to {} steps) "
                           "written to {}\n",
                           k, m.rate_hz, plant->integrator(), n > 0 ? delays.maxCoeff() : 0,
                           out);
  if (interlock.tripped()) {
    std::cerr << "dofc simulate: interlock tripped: " << interlock.trip().Reason()
              << "; the trajectory ends there\n";
    return kExitInterlocked;
  }
  return kExitOk;
}

}  // namespace dofc::nodes
