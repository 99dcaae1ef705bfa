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
      : p_(std::move(p)), mass_phi_(p_->MassTimes(phi)) {
    const Eigen::Index r = phi.cols();
    p_->Reset(phi * x0.head(r), phi * x0.segment(r, r));
    p_->SetProjection(&mass_phi_);  // Prepare projects the state in its own pass
  }
  void Outputs(Eigen::VectorXd& rate, Eigen::VectorXd& disp) const override {
    p_->Outputs(rate, disp);
  }
  // The Jacobi path (a large chain): all but the stations' neighbourhoods, and the modal
  // state of the current state in the same pass.
  void Prepare() override { p_->Prepare(); }
  int Step(const Eigen::VectorXd& command) override {
    const sim::StepStatus s = p_->Step(command);
    return s.converged ? s.clipped : -1;
  }
  Eigen::VectorXd ModalState() const override {
    Eigen::VectorXd x;
    ModalStateInto(x);
    return x;
  }
  // q = (M_s phi)^T y, q' = (M_s phi)^T v in one pass over M_s phi (N x r, 11 MB for 14 modes
  // of a 100,000-DOF chain), kept from the start: the per-step sparse products M_s y, M_s v and
  // their N-sized temporaries (allocated and page-faulted every step) had held the loop of a
  // 100,000-DOF plant to under 200 Hz.
  void ModalStateInto(Eigen::VectorXd& out) const override { p_->ModalStateInto(mass_phi_, out); }
  Eigen::Index modes() const override { return mass_phi_.cols(); }
  const char* integrator() const override {
    return p_->nonlinear() ? "Newmark average acceleration, cubic springs (Newton)"
                           : "Newmark average acceleration";
  }
  int threads() const override { return p_->threads(); }
  std::optional<double> helper_share() const override {
    if (p_->threads() < 2 || p_->pass_chunks() == 0) return std::nullopt;
    return static_cast<double>(p_->helper_chunks()) / static_cast<double>(p_->pass_chunks());
  }

 private:
  std::unique_ptr<sim::NewmarkPlant> p_;
  Eigen::MatrixXd mass_phi_;  // M_s phi, N x r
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
