#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include "model/structure.hpp"

namespace dofc::sim {

/// Physical extras of a NewmarkPlant (thesis Theorems 2.2 and 2.5) and its Newton settings.
struct NewmarkOptions {
  /// Lumped sensor/actuator mass added to M at each station [kg] (Thm 2.5). >= 0.
  double pair_mass_kg = 0.0;
  /// Cubic hardening springs (Thm 2.2): every linear spring k_s of the structure gets a cubic
  /// companion k3_s = cubic_ratio * k_s [N/m^3], H(y) = sum_s k3_s / 4 * e_s^4. 0 = linear. >= 0.
  double cubic_ratio = 0.0;
  /// |command| limit [N] applied before the hold; 0 = none. >= 0.
  double saturation_n = 0.0;
  /// How the cubic force enters the average-acceleration step (linear terms are unaffected):
  enum class CubicForce {
    /// Per spring, the discrete gradient (H(e1) - H(e0)) / (e1 - e0) (Gonzalez 1996): the step
    /// conserves E = T + V + H exactly when undamped and unforced, and dissipates exactly the
    /// work of D and of the applied force otherwise.
    kDiscreteGradient,
    /// Classical Newmark: equilibrium at the step's end, i.e. the average (h(y_k) + h(y_k+1)) / 2;
    /// second order, but E drifts by O(h^3) per step.
    kTrapezoidal,
  };
  CubicForce cubic_force = CubicForce::kDiscreteGradient;
  /// Newton stops when |R| <= newton_tolerance * max(|b|, |A w|, |2 G|), R = A w + 2 G - b (see
  /// NewmarkPlant). > 0.
  double newton_tolerance = 1e-12;
  /// Newton gives up (status.converged = false) after this many corrections. >= 1.
  int newton_max_iterations = 20;
  /// How a step's equation is solved.
  enum class Solver {
    /// The direct path below for every structure, unless A = K + 2/h D + 4/h^2 M is tridiagonal
    /// (a chain in its natural order, M diagonal), N >= kJacobiMinDof, and strongly diagonally
    /// dominant: rho = max_i (|A_i,i-1| + |A_i,i+1|) / A_ii <= kJacobiMaxRho (the period resolves
    /// the structure's highest mode, omega_max h << 2). Then a step is a few Jacobi sweeps
    /// w <- w - R(w) / A_ii, fused with the right-hand side and the update into one cache-blocked
    /// pass: linear, ceil(log(2^-52) / log(rho)) sweeps from w = 0 (the error is below
    /// rho^sweeps |w|, i.e. rounding); cubic, sweeps on the full residual from the predictor
    /// 2 w_k-1 - w_k-2 (the increments of the last two steps; w_k-1 or 0 after a Reset) until
    /// the Newton criterion holds, checked after every pass (a pass's sweep count drops by one
    /// when the iterate before its last already met the criterion, and grows by one when a
    /// pass fails, which the next pass then continues), with Newton (below) from the last
    /// sweep when kMaxCubicSweeps (16) do not converge.
    kAuto,
    /// Always the direct path: CHOLMOD's factor of A (linear), Newton with CHOLMOD (cubic).
    kDirect,
  };
  Solver solver = Solver::kAuto;
  /// Threads of the Jacobi path's passes (Prepare's, and a Step's whole passes): the caller's
  /// and threads - 1 helper threads (PassWorker), started with the plant and woken per pass,
  /// which take the pass's chunks of rows as they come, after the first 4 (always the
  /// caller's); the caller waits only for the chunks a helper is doing, so a helper that wakes
  /// late costs nothing but its own wake-up. The
  /// results are the same to the bit for every count.
  /// Elsewhere (the direct path, the few rows a prepared Step redoes) only the caller's. 1..16.
  int threads = 1;
};

/// Largest NewmarkOptions::threads.
inline constexpr int kMaxThreads = 16;
/// Smallest N for the Jacobi path (smaller chains are as fast with the direct solve).
inline constexpr long kJacobiMinDof = 1024;
/// Largest diagonal-dominance ratio rho for the Jacobi path (at most 6 sweeps when linear).
inline constexpr double kJacobiMaxRho = 1e-3;

/// Outcome of one NewmarkPlant::Step.
struct StepStatus {
  bool converged = true;  ///< The step's equation is solved to the tolerance.
  int iterations = 0;     ///< Newton corrections (factorisations); 1 for the linear path.
  double residual = 0.0;  ///< Final relative residual (nonlinear path); 0 on the linear path.
  int clipped = 0;        ///< Command entries clipped by saturation_n.
};

/// Time integration of a sparse structure in physical coordinates,
///   M y'' + D y' + K y + h(y) = S^T u,   u held constant over each period (zero-order hold),
/// by the Newmark average-acceleration rule (gamma = 1/2, beta = 1/4), written as the
/// trapezoidal rule with the acceleration at the start of each step taken with the force held
/// during it. Unconditionally stable, second order, and energy conserving for undamped linear
/// structures (with kDiscreteGradient also with the cubic springs). The exact ZOH
/// DiscretePlant is the reference for small linear plants; this class is for large sparse or
/// nonlinear ones.
///
/// M = structure mass + pair_mass_kg S^T S; D = the explicit matrix, alpha M_s + beta K (Rayleigh,
/// on the structure mass M_s without the pair masses, as BuildPlant does) or 0; S selects the
/// stations. A step from (y_k, v_k) solves for the correction w to constant velocity,
///   A w + 2 G(h v_k + w) = b,   A = K + 2/h D + 4/h^2 M,
///   b = 2 S^T u - K (2 y_k + h v_k) - 2 D v_k,
/// G the step's cubic force; then y_k+1 = y_k + h v_k + w, v_k+1 = v_k + 2/h w (the trapezoidal
/// rule, algebraically the textbook effective-stiffness form, but without its 4/h M v_k
/// cancellation, so the energy drift stays at rounding). Linear: A is factorised once
/// (CHOLMOD, LL^T) and a step is one forward/back solve. Cubic: Newton from w = 0 on the tangent
/// A + 2 dG/dw (= K + dh/dy + 2/h D + 4/h^2 M for the trapezoidal form), analysed once and
/// refactorised numerically each iteration. Large strongly diagonally dominant chains take the
/// Jacobi path instead (NewmarkOptions::Solver::kAuto): the same equation, solved to rounding
/// (linear) or to the same Newton criterion (cubic) without a triangular solve, whose serial
/// recurrence bounds the direct path at about 3 ns per DOF and pass.
///
/// Cubic spring topology from the linear K (meant for spring networks such as model::MakeChain):
/// each K_ab < 0 (a > b) is a spring k = -K_ab of elongation y_a - y_b, and each row with
/// K_aa + sum_b K_ab > 1e-12 K_aa a ground spring of that row sum and elongation y_a. Positive
/// off-diagonal entries (finite-element stiffness) get no cubic companion.
///
/// Not copyable (owns a CHOLMOD factor); movable. Not thread-safe (its helper threads, if any,
/// work only inside the call that uses them).
class NewmarkPlant {
 public:
  /// @param structure M, K (N x N, symmetric, both triangles stored, M + K SPD on the
  ///   constrained DOFs) and the damping model; kNone, kRayleigh and kExplicit are supported.
  /// @param stations 1-based DOF indices of the n sensor/actuator pairs (1..N; repeats allowed).
  /// @param options non-negative pair mass, cubic ratio and saturation; Newton settings.
  /// @param period_s step h > 0 [s].
  /// @throws std::invalid_argument for modal damping (not representable as a sparse physical D;
  ///   use Rayleigh), an explicit damping model without a matrix, mismatched matrix sizes, a
  ///   station outside 1..N, a negative or non-finite option, threads outside 1..kMaxThreads,
  ///   a non-positive period, or an effective matrix A that CHOLMOD finds not positive
  ///   definite; std::system_error when a helper thread cannot be started.
  NewmarkPlant(const model::Structure& structure, std::vector<int> stations,
               const NewmarkOptions& options, double period_s);
  ~NewmarkPlant();
  NewmarkPlant(NewmarkPlant&&) noexcept;
  NewmarkPlant& operator=(NewmarkPlant&&) noexcept;
  NewmarkPlant(const NewmarkPlant&) = delete;
  NewmarkPlant& operator=(const NewmarkPlant&) = delete;

  Eigen::Index dof() const { return y_.size(); }
  Eigen::Index pairs() const { return static_cast<Eigen::Index>(stations_.size()); }
  double period_s() const { return period_s_; }
  int64_t step() const { return step_; }
  /// True when the structure has cubic springs (the Newton path).
  bool nonlinear() const { return !springs_.empty(); }
  /// Springs (internal and ground) read from the pattern of K, with or without a cubic part.
  Eigen::Index spring_count() const { return spring_count_; }
  /// Nonzeros of the Cholesky factor of A (after the fill-reducing ordering).
  double factor_nonzeros() const;
  /// True when CHOLMOD chose a supernodal factor (else simplicial).
  bool factor_supernodal() const;
  /// True when steps take the tridiagonal Jacobi path (NewmarkOptions::Solver::kAuto).
  bool jacobi() const { return tri_ != nullptr; }
  /// Diagonal-dominance ratio rho of A when it is tridiagonal (else 0).
  double dominance() const { return dominance_; }
  /// True when the cubic Jacobi pass computes A's sub-diagonal from K's instead of reading it
  /// (it is that function of K to the bit: Rayleigh or no damping, a diagonal M). Same results.
  bool jacobi_a_from_stiffness() const;
  /// Chunks of 512 rows of the Jacobi passes that the helper threads took so far
  /// (NewmarkOptions::threads > 1; else 0): how much of the work they did, for benchmarks and
  /// tests. Not to be called during a Prepare or Step.
  int64_t helper_chunks() const;
  /// Chunks of all Jacobi passes so far, whichever thread took them (0 off the Jacobi path).
  int64_t pass_chunks() const { return pass_chunks_; }
  /// NewmarkOptions::threads.
  int threads() const { return options_.threads; }

  /// Sets displacement y0 [m] and velocity v0 [m/s] (N entries each) and the step counter;
  /// a() becomes 0. @throws std::invalid_argument on a size mismatch.
  void Reset(const Eigen::VectorXd& y0, const Eigen::VectorXd& v0, int64_t step = 0);

  /// Station rate S v [m/s] and displacement S y [m] (resized to n; no allocation when sized).
  void Outputs(Eigen::VectorXd& rate, Eigen::VectorXd& displacement) const;

  /// True when Prepare does the bulk of a step ahead of its command: the Jacobi path (jacobi()),
  /// linear or cubic. Elsewhere Prepare does nothing.
  bool prepares() const;
  /// Does the part of the next Step that does not depend on its command, so that Step, once the
  /// command is known, only redoes the rows the command reaches: linear, those within `sweeps`
  /// of each station (n (2 sweeps + 1) rows instead of N); cubic, the chunks of 512 rows around
  /// each station of the step's first pass (later passes, when the first does not converge,
  /// are whole ones as without Prepare). The state, a() and step() are unchanged until Step;
  /// Step's result is the same to the bit with or without Prepare. Idempotent until the next
  /// Step or Reset; a no-op unless prepares(). Never throws, does not allocate.
  void Prepare();

  /// Registers M_s phi_r (N x r, from MassTimes; must outlive the plant or the next call, and
  /// not change: the plant projects with its own copy whenever it is passed) as the
  /// projection ModalStateInto will be asked for: Prepare then also computes the current
  /// state's modal state, over the same rows of its pass while they are in cache, and
  /// ModalStateInto(*mass_phi, out) returns it until the state changes (the same arithmetic as
  /// computing it there, so the same bits). Null: none. Keeps a copy of mass_phi laid out
  /// block by block (N r doubles) and 2 r doubles, allocated here only.
  /// @throws std::invalid_argument when mass_phi does not have N rows.
  void SetProjection(const Eigen::MatrixXd* mass_phi);

  /// Advances one period holding `command` (n entries [N], saturated first). Never throws;
  /// a failed Newton solve (or factorisation) is reported in the status and the state is
  /// advanced with the last iterate. The linear path does not allocate (checked for CHOLMOD
  /// 3.0's simplicial and supernodal solves); the Newton path allocates inside CHOLMOD's
  /// numeric factorisation. Precondition: command.size() == pairs().
  StepStatus Step(const Eigen::VectorXd& command);

  const Eigen::VectorXd& y() const { return y_; }  ///< Displacement [m], N.
  const Eigen::VectorXd& v() const { return v_; }  ///< Velocity [m/s], N.
  /// Mean acceleration over the last step, (v_k+1 - v_k) / h [m/s^2], N: the constant
  /// acceleration the average-acceleration rule assumes over the step; 0 after Reset. The cubic
  /// Jacobi path keeps the step's increment w and computes 2/h^2 w here on the first call after
  /// a step (not in the step: nothing in a cycle reads it), with the same bits.
  const Eigen::VectorXd& a() const;

  /// Total energy 1/2 v^T M v + 1/2 y^T K y + H(y) [J], M with the pair masses: the Lyapunov
  /// function of Thms 2.1/2.2 without the feedback terms. Does not allocate.
  double Energy() const;
  /// H(y) = sum_s k3_s / 4 * e_s^4 [J] (0 for a linear plant).
  double CubicEnergy() const;

  /// Modal state [q; q'] (2 r entries, the layout of PlantStateSpace without lag or actuator),
  /// q = phi_r^T M_s y, q' = phi_r^T M_s v, for modes phi_r (N x r) normalised to the structure
  /// mass M_s (modal::ModalBasis::phi; the pair masses are not part of M_s, as in BuildPlant).
  /// @throws std::invalid_argument when phi_r does not have N rows.
  Eigen::VectorXd ModalCoordinates(const Eigen::MatrixXd& phi_r) const;

  /// M_s x for x with N rows (M_s: the structure's mass, without the pair masses), e.g. M_s phi_r
  /// once, so that a loop's modal coordinates are (M_s phi_r)^T y without a sparse product and
  /// a temporary per step. @throws std::invalid_argument when x does not have N rows.
  Eigen::MatrixXd MassTimes(const Eigen::MatrixXd& x) const;

  /// The modal state [q; q'] = [(M_s phi_r)^T y; (M_s phi_r)^T v] from `mass_phi` = M_s phi_r
  /// (N x r, from MassTimes), into `out` (2 r; resized only when it is not): one pass over
  /// mass_phi, no allocation. Equal to ModalCoordinates(phi_r) up to rounding.
  /// Precondition: mass_phi has N rows.
  void ModalStateInto(const Eigen::MatrixXd& mass_phi, Eigen::VectorXd& out) const;

 private:
  struct Cholmod;      // CHOLMOD state; keeps cholmod.h out of this header.
  struct Tridiagonal;  // The Jacobi path's coefficient arrays and chunk buffers.
  struct Spring {
    int a = 0;        // 0-based DOF.
    int b = -1;       // 0-based DOF, or -1 for a ground spring (elongation y_a).
    double k3 = 0.0;  // [N/m^3].
    int pos_aa = 0, pos_bb = -1, pos_ab = -1;  // Value indices in the lower-triangular tangent.
  };

  double Elongation(const Spring& s, const Eigen::VectorXd& y) const {
    return s.b < 0 ? y(s.a) : y(s.a) - y(s.b);
  }
  // cubic_force_ = 2 G over the step y_ -> y_ + dy; returns |2 G|.
  double CubicForceOf(const Eigen::VectorXd& dy);
  // Tangent values A + 2 dG/dw at dy into the lower-triangular tangent matrix.
  void AssembleTangent(const Eigen::VectorXd& dy);
  // Newton on A w + 2 G(h v + w) = rhs_ into increment_, from w = 0 or from increment_.
  StepStatus SolveNonlinear(bool from_increment = false);
  // Sets up tri_ when the Jacobi path applies (see NewmarkOptions::Solver::kAuto); beta_s is
  // Rayleigh's stiffness factor of D (0 for other damping models).
  void SetUpJacobi(bool damping, double beta_s);
  // One step on the Jacobi path (tri_); the command is in held_.
  StepStatus StepJacobi();
  // One cache-blocked pass over the chain: right-hand side, `sweeps` sweeps (cubic: from the
  // predictor 2 p1 - p2, p1 or 0; the final iterate into `out` and the criterion's sums into
  // sums[0..4], see Tridiagonal::CubicSweeps) and the update into y_next_, v_next_, a_; its
  // chunks on options_.threads threads.
  void JacobiPass(int sweeps, const double* p1, const double* p2, double* out, double sums[5],
                  bool commands = true, const Eigen::MatrixXd* project = nullptr);
  // Takes batches of the pass JacobiPass opened on t for thread `thread` (0: the caller),
  // until none is left; returns the chunks it did.
  static int PassChunks(Tridiagonal& t, int thread);
  // PassWorker task: PassChunks of a helper thread (context: a Tridiagonal::Helper).
  static void HelperTask(void* context);
  // Chunk c of the open pass (rows, criterion sums, projection terms) in thread's buffers.
  void PassChunk(int c, int thread);
  // Rows of a modal projection block: the Jacobi path's chunks.
  static constexpr int kProjectionRows = 512;
  // q += (M_s phi)[b, e)^T y[b, e), qd the same with v (ModalStateInto's blocks).
  void ProjectRows(const Eigen::MatrixXd& mass_phi, int b, int e, double* q, double* qd) const;
  // JacobiPass's work for rows [b, e) (e - b <= kChunk), with the commands in the right-hand
  // side or not, in the chunk buffers of thread `thread` (0: the caller's).
  void JacobiRows(int b, int e, int sweeps, bool commands, const double* p1, const double* p2,
                  double* out, double sums[5], int thread = 0);
  // y += h v + w, a = 2/h^2 w, v += 2/h w.
  void Advance(const Eigen::Ref<const Eigen::VectorXd>& w);

  std::vector<int> stations_;  // 0-based.
  NewmarkOptions options_;
  double period_s_ = 0.0;
  model::SparseMatrix mass_;            // M_s + pair masses (full).
  model::SparseMatrix structure_mass_;  // M_s (full), for ModalCoordinates.
  model::SparseMatrix stiffness_;       // K (full).
  model::SparseMatrix rhs_stiffness_;   // -K (full).
  model::SparseMatrix rhs_damping_;     // 2 alpha M_s (Rayleigh) or 2 D (explicit), or empty.
  double rhs_velocity_factor_ = 0.0;    // b = -K (2 y + factor v) - rhs_damping_ v + 2 S^T u.
  model::SparseMatrix effective_;       // A (full), for the Newton residual.
  model::SparseMatrix tangent_lower_;   // Lower triangle of A (+ cubic tangent), CHOLMOD input.
  std::vector<double> effective_lower_values_;  // Values of the lower triangle of A.
  std::vector<Spring> springs_;                 // Only those with k3 > 0.
  Eigen::Index spring_count_ = 0;
  std::unique_ptr<Cholmod> cholmod_;
  std::unique_ptr<Tridiagonal> tri_;
  double dominance_ = 0.0;

  Eigen::VectorXd y_, v_;
  mutable Eigen::VectorXd a_;
  mutable bool a_from_increment_ = false;  // a() is 2/h^2 of the cubic Jacobi step's increment
  Eigen::VectorXd rhs_, increment_, delta_, residual_, work_, cubic_force_;
  Eigen::VectorXd e0_;  // Spring elongations at the start of the step.
  Eigen::VectorXd held_;
  // The Jacobi path writes the new state here, then swaps.
  Eigen::VectorXd y_next_, v_next_, a_next_;
  bool prepared_ = false;  // Prepare ran for the coming Step.
  int64_t pass_chunks_ = 0;                      // chunks of all JacobiPass calls
  const Eigen::MatrixXd* projection_ = nullptr;  // SetProjection's M_s phi_r
  std::vector<double> blocked_;     // its copy: per block of kProjectionRows rows, r columns
  std::vector<double> block_modal_;  // per block, its [q; q'] terms (2 r), added in block order
  Eigen::VectorXd prepared_modal_;  // its projection of the state, by Prepare
  bool modal_ready_ = false;        // prepared_modal_ is of the current state
  int64_t step_ = 0;
};

}  // namespace dofc::sim
