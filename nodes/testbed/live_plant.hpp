#pragma once

#include <memory>
#include <optional>

#include "sim/discrete_plant.hpp"
#include "sim/newmark_plant.hpp"

namespace dofc::nodes {

/// The plant the testbed integrates, whichever integrator runs it: the exact ZOH discretisation
/// in modal coordinates (linear) or Newmark average acceleration on the sparse physical model
/// (large or nonlinear). Outputs at the stations and the modal state for the record.
class LivePlant {
 public:
  virtual ~LivePlant() = default;
  /// Measurements at the current step (n each).
  virtual void Outputs(Eigen::VectorXd& rate, Eigen::VectorXd& displacement) const = 0;
  /// Does what of the next Step does not depend on its command, ahead of it (the plant node
  /// calls it while the pairs compute), and may compute the current modal state on the way
  /// (ModalStateInto then returns it): results are the same with or without it. A no-op for
  /// the plants that cannot (the default). Never throws, does not allocate.
  virtual void Prepare() {}
  /// Advances one period holding `command`; returns the clipped count, or -1 if the step's
  /// nonlinear solve did not converge (the state is the best iterate).
  virtual int Step(const Eigen::VectorXd& command) = 0;
  /// [q; q'] in the r recorded modes.
  virtual Eigen::VectorXd ModalState() const = 0;
  /// The same into `out` (resized only if its size is not 2r: no allocation in the loop for
  /// the exact plant).
  virtual void ModalStateInto(Eigen::VectorXd& out) const { out = ModalState(); }
  virtual Eigen::Index modes() const = 0;
  virtual const char* integrator() const = 0;
  /// Threads of the plant's passes (NewmarkOptions::threads; 1 for the exact plant).
  virtual int threads() const { return 1; }
  /// The share of the passes' chunks the helper threads took so far [0, 1]; nullopt with one
  /// thread or before any pass. Not during Prepare or Step.
  virtual std::optional<double> helper_share() const { return std::nullopt; }
};

/// The exact ZOH plant.
std::unique_ptr<LivePlant> MakeExactPlant(sim::DiscretePlant plant);

/// The Newmark plant started from the modal state x0 = [q; q'] in the modes `phi` (N x r).
std::unique_ptr<LivePlant> MakeNewmarkPlant(std::unique_ptr<sim::NewmarkPlant> plant,
                                            const Eigen::MatrixXd& phi, const Eigen::VectorXd& x0);

}  // namespace dofc::nodes
