#include "testbed/live_plant.hpp"

namespace dofc::nodes {
namespace {

class ExactPlant final : public LivePlant {
 public:
  explicit ExactPlant(sim::DiscretePlant p) : p_(std::move(p)) {}
  void Outputs(Eigen::VectorXd& rate, Eigen::VectorXd& disp) const override {
    p_.Outputs(rate, disp);
  }
  int Step(const Eigen::VectorXd& command) override { return p_.Step(command); }
  Eigen::VectorXd ModalState() const override { return p_.state().head(2 * modes()); }
  void ModalStateInto(Eigen::VectorXd& out) const override {
    out.resize(2 * modes());
    out = p_.state().head(2 * modes());
  }
  Eigen::Index modes() const override { return p_.continuous().modes; }
  const char* integrator() const override { return "exact ZOH (modal)"; }

 private:
  sim::DiscretePlant p_;
};

class NewmarkLive final : public LivePlant {
 public:
  NewmarkLive(std::unique_ptr<sim::NewmarkPlant> p, const Eigen::MatrixXd& phi,
              const Eigen::VectorXd& x0)
      : p_(std::move(p)), phi_(phi) {
    const Eigen::Index r = phi.cols();
    p_->Reset(phi * x0.head(r), phi * x0.segment(r, r));
  }
  void Outputs(Eigen::VectorXd& rate, Eigen::VectorXd& disp) const override {
    p_->Outputs(rate, disp);
  }
  int Step(const Eigen::VectorXd& command) override {
    const sim::StepStatus s = p_->Step(command);
    return s.converged ? s.clipped : -1;
  }
  Eigen::VectorXd ModalState() const override { return p_->ModalCoordinates(phi_); }
  Eigen::Index modes() const override { return phi_.cols(); }
  const char* integrator() const override {
    return p_->nonlinear() ? "Newmark average acceleration, cubic springs (Newton)"
                           : "Newmark average acceleration";
  }

 private:
  std::unique_ptr<sim::NewmarkPlant> p_;
  Eigen::MatrixXd phi_;
};

}  // namespace

std::unique_ptr<LivePlant> MakeExactPlant(sim::DiscretePlant plant) {
  return std::make_unique<ExactPlant>(std::move(plant));
}

std::unique_ptr<LivePlant> MakeNewmarkPlant(std::unique_ptr<sim::NewmarkPlant> plant,
                                            const Eigen::MatrixXd& phi, const Eigen::VectorXd& x0) {
  return std::make_unique<NewmarkLive>(std::move(plant), phi, x0);
}

}  // namespace dofc::nodes
