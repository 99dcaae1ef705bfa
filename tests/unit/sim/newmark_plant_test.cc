#include "sim/newmark_plant.hpp"

#include <fmt/format.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cmath>
#include <cstddef>
#include <numbers>
#include <random>
#include <string>

#include "modal/modal_analysis.hpp"
#include "model/chain.hpp"
#include "sim/discrete_plant.hpp"

// ---------------------------------------------------------------------------------------------
// Heap-allocation counter: malloc and friends are interposed for the whole test executable and
// forwarded to glibc; calls are counted only while `g_counting` is set. This catches Eigen
// (which allocates with malloc), operator new (libstdc++ calls malloc) and CHOLMOD (whose
// SuiteSparse_config allocator is malloc). Off under sanitizers, which interpose malloc
// themselves.
// ---------------------------------------------------------------------------------------------
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__) || defined(__SANITIZE_MEMORY__)
#define DOFC_COUNT_MALLOC 0
#else
#define DOFC_COUNT_MALLOC 1
#endif

namespace {
std::atomic<bool> g_counting{false};
std::atomic<long> g_allocations{0};
void NoteAllocation() {
  if (g_counting.load(std::memory_order_relaxed)) {
    g_allocations.fetch_add(1, std::memory_order_relaxed);
  }
}
}  // namespace

#if DOFC_COUNT_MALLOC
extern "C" {
void* __libc_malloc(size_t size);
void* __libc_calloc(size_t count, size_t size);
void* __libc_realloc(void* pointer, size_t size);
void* __libc_memalign(size_t alignment, size_t size);

void* malloc(size_t size) noexcept {
  NoteAllocation();
  return __libc_malloc(size);
}
void* calloc(size_t count, size_t size) noexcept {
  NoteAllocation();
  return __libc_calloc(count, size);
}
void* realloc(void* pointer, size_t size) noexcept {
  NoteAllocation();
  return __libc_realloc(pointer, size);
}
void* memalign(size_t alignment, size_t size) noexcept {
  NoteAllocation();
  return __libc_memalign(alignment, size);
}
void* aligned_alloc(size_t alignment, size_t size) noexcept {
  NoteAllocation();
  return __libc_memalign(alignment, size);
}
int posix_memalign(void** out, size_t alignment, size_t size) noexcept {
  NoteAllocation();
  *out = __libc_memalign(alignment, size);
  return *out != nullptr ? 0 : ENOMEM;
}
}  // extern "C"
#endif

namespace dofc::sim {
namespace {

using model::ChainSpec;

constexpr double kMass = 1.0;
constexpr double kSpring = 10.0;

model::Structure Ex21Chain(Eigen::Index dof = 10) {
  return model::MakeChain({dof, {kMass}, {kSpring}, ChainSpec::Boundary::kFixedFixed});
}

// Thesis eq. 2.64: the rate gains designed for Ex. 2.1 at stations 2 and 9.
Eigen::Matrix2d ThesisC1() {
  Eigen::Matrix2d c1;
  c1 << 0.571464, 0.275364, 0.275364, 0.571464;
  return c1;
}

// A deterministic, non-modal initial condition.
Eigen::VectorXd Pattern(Eigen::Index n, double a, double b) {
  Eigen::VectorXd x(n);
  for (Eigen::Index i = 0; i < n; ++i) {
    const double t = static_cast<double>(i);
    x(i) = std::sin(a * t + 0.3) + 0.4 * std::cos(b * t);
  }
  return x;
}

// Mode-1 shape of the uniform fixed-fixed chain, sin(pi i / (N + 1)), scaled to `amplitude`.
Eigen::VectorXd SineShape(Eigen::Index n, double amplitude) {
  Eigen::VectorXd x(n);
  for (Eigen::Index i = 0; i < n; ++i) {
    x(i) = amplitude *
           std::sin(std::numbers::pi * static_cast<double>(i + 1) / static_cast<double>(n + 1));
  }
  return x;
}

// Independent reference for the uniform fixed-fixed chain with cubic springs: the spring
// s = 0..N joins mass s - 1 and mass s (a missing index is the ground), elongation
// e_s = y_s - y_{s-1}, tension k e + k3 e^3; the force on mass i is T_{i+1} - T_i.
Eigen::VectorXd ChainAcceleration(const Eigen::VectorXd& y, double k3) {
  const Eigen::Index n = y.size();
  Eigen::VectorXd tension(n + 1);
  for (Eigen::Index s = 0; s <= n; ++s) {
    const double right = s < n ? y(s) : 0.0;
    const double left = s > 0 ? y(s - 1) : 0.0;
    const double e = right - left;
    tension(s) = kSpring * e + k3 * e * e * e;
  }
  return (tension.tail(n) - tension.head(n)) / kMass;
}

// Classical RK4 on y'' = ChainAcceleration(y) from (y0, 0) to time t with `steps` steps.
Eigen::VectorXd Rk4ChainDisplacement(const Eigen::VectorXd& y0, double k3, double t, int steps) {
  const double h = t / steps;
  Eigen::VectorXd y = y0, v = Eigen::VectorXd::Zero(y0.size());
  for (int i = 0; i < steps; ++i) {
    const Eigen::VectorXd k1y = v, k1v = ChainAcceleration(y, k3);
    const Eigen::VectorXd k2y = v + 0.5 * h * k1v, k2v = ChainAcceleration(y + 0.5 * h * k1y, k3);
    const Eigen::VectorXd k3y = v + 0.5 * h * k2v, k3v = ChainAcceleration(y + 0.5 * h * k2y, k3);
    const Eigen::VectorXd k4y = v + h * k3v, k4v = ChainAcceleration(y + h * k3y, k3);
    y += h / 6.0 * (k1y + 2.0 * k2y + 2.0 * k3y + k4y);
    v += h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
  }
  return y;
}

// 1. Undamped linear chain: energy is conserved, and each mode's numerical frequency obeys the
// average-acceleration dispersion relation tan(w_num h / 2) = w h / 2.
TEST(NewmarkPlant, UndampedChainConservesEnergy) {
  const model::Structure s = Ex21Chain();
  NewmarkPlant p(s, {2, 9}, {}, 0.1);
  EXPECT_FALSE(p.nonlinear());
  EXPECT_EQ(p.spring_count(), 11);
  p.Reset(Pattern(10, 0.7, 2.1), Pattern(10, 1.3, 0.4));
  const double e0 = p.Energy();
  const Eigen::VectorXd zero = Eigen::VectorXd::Zero(2);
  double worst = 0.0;
  for (int k = 0; k < 10000; ++k) {
    const StepStatus st = p.Step(zero);
    ASSERT_TRUE(st.converged);
    worst = std::max(worst, std::abs(p.Energy() - e0) / e0);
  }
  EXPECT_LT(worst, 1e-12);  // Measured 4e-14.
}

TEST(NewmarkPlant, ModalFrequenciesFollowTheAverageAccelerationDispersion) {
  const model::Structure s = Ex21Chain();
  const modal::ModalBasis basis = modal::ComputeModes(s, 10);
  // Closed-form frequencies: independent of both the plant and the modal solver.
  const Eigen::VectorXd w =
      model::UniformChainFrequencies(10, kMass, kSpring, ChainSpec::Boundary::kFixedFixed, 10);
  const double h = 0.1;
  NewmarkPlant p(s, {2, 9}, {}, h);
  const Eigen::VectorXd zero = Eigen::VectorXd::Zero(2);
  for (Eigen::Index j = 0; j < 10; ++j) {
    p.Reset(basis.phi.col(j), Eigen::VectorXd::Zero(10));
    const int steps = j == 0 ? 10000 : 2000;
    std::vector<double> q;
    q.push_back(p.ModalCoordinates(basis.phi)(j));
    double leak = 0.0;  // Largest other modal coordinate: the modes stay decoupled.
    for (int k = 0; k < steps; ++k) {
      p.Step(zero);
      Eigen::VectorXd x = p.ModalCoordinates(basis.phi);
      q.push_back(x(j));
      x(j) = 0.0;
      x(10 + j) = 0.0;
      leak = std::max(leak, x.cwiseAbs().maxCoeff());
    }
    // A pure mode obeys q_{k+1} + q_{k-1} = 2 cos(theta) q_k with theta = w_num h: fit cos(theta).
    double num = 0.0, den = 0.0, amplitude = 0.0;
    for (size_t k = 1; k + 1 < q.size(); ++k) {
      num += q[k] * (q[k + 1] + q[k - 1]);
      den += 2.0 * q[k] * q[k];
      amplitude = std::max(amplitude, std::abs(q[k]));
    }
    const double w_num = std::acos(num / den) / h;
    const double expected = 2.0 / h * std::atan(w(j) * h / 2.0);
    // Measured: |w_num / expected - 1| <= 6e-13 (mode 1) and <= 3e-14 (modes 2-10).
    EXPECT_NEAR(w_num, expected, 1e-10 * expected) << "mode " << j + 1;
    // The check discriminates: the Newmark period error (w h)^2 / 12 (6.7e-4 for mode 1, 3.2 %
    // for mode 10 at h = 0.1) is far above the tolerance.
    EXPECT_GT(w(j) - w_num, 0.5 * w(j) * std::pow(w(j) * h, 2) / 12.0) << "mode " << j + 1;
    EXPECT_NEAR(amplitude, 1.0, 1e-3) << "mode " << j + 1;  // No numerical damping.
    EXPECT_LT(leak, 1e-12) << "mode " << j + 1;
  }
}

// 2. Rayleigh damping, pair masses and a constant force: converges to the exact ZOH plant at
// second order.
struct ForcedErrors {
  double displacement = 0.0, rate = 0.0;
};

ForcedErrors ForcedResponseError(double h, double t_end) {
  model::Structure s = Ex21Chain();
  s.damping_model.kind = model::DampingModel::Kind::kRayleigh;
  s.damping_model.alpha_per_s = 0.05;
  s.damping_model.beta_s = 0.01;
  const std::vector<int> stations{2, 9};
  const modal::ModalBasis basis = modal::ComputeModes(s, 10);
  PlantOptions po;
  po.pair_mass_kg = 0.5;
  DiscretePlant exact(BuildPlant(s, basis, stations, po), h);
  NewmarkOptions no;
  no.pair_mass_kg = 0.5;
  NewmarkPlant p(s, stations, no, h);
  const Eigen::Vector2d u(1.0, -0.5);
  Eigen::VectorXd r1(2), d1(2), r2(2), d2(2);
  double max_d = 0.0, max_r = 0.0, err_d = 0.0, err_r = 0.0;
  const int steps = static_cast<int>(std::lround(t_end / h));
  for (int k = 0; k < steps; ++k) {
    exact.Step(u);
    p.Step(u);
    exact.Outputs(r1, d1);
    p.Outputs(r2, d2);
    max_d = std::max(max_d, d1.cwiseAbs().maxCoeff());
    max_r = std::max(max_r, r1.cwiseAbs().maxCoeff());
    err_d = std::max(err_d, (d1 - d2).cwiseAbs().maxCoeff());
    err_r = std::max(err_r, (r1 - r2).cwiseAbs().maxCoeff());
  }
  return {err_d / max_d, err_r / max_r};
}

TEST(NewmarkPlant, RayleighForcedResponseConvergesToExactZohAtSecondOrder) {
  const ForcedErrors e1 = ForcedResponseError(1e-3, 3.0);
  const ForcedErrors e2 = ForcedResponseError(5e-4, 3.0);
  // Measured, relative to the peak response over 3 s: displacement 8.2e-7, rate 4.1e-6 at
  // h = 1e-3 (the rate weights the high modes' phase error more); both ratios 4.000.
  EXPECT_LT(e1.displacement, 1e-6);
  EXPECT_LT(e1.rate, 5e-6);
  EXPECT_NEAR(e1.displacement / e2.displacement, 4.0, 0.2);
  EXPECT_NEAR(e1.rate / e2.rate, 4.0, 0.2);
}

// 3. Cubic springs.
TEST(NewmarkPlant, CubicChainMatchesRk4AtSecondOrder) {
  const model::Structure s = Ex21Chain();
  const Eigen::VectorXd y0 = SineShape(10, 4.0);
  const double t_end = 3.0;
  const Eigen::VectorXd reference = Rk4ChainDisplacement(y0, 5.0 * kSpring, t_end, 60000);
  for (const auto form :
       {NewmarkOptions::CubicForce::kDiscreteGradient, NewmarkOptions::CubicForce::kTrapezoidal}) {
    double err[2];
    int max_it = 0;
    for (int i = 0; i < 2; ++i) {
      const double h = i == 0 ? 0.01 : 0.005;
      NewmarkOptions o;
      o.cubic_ratio = 5.0;
      o.cubic_force = form;
      NewmarkPlant p(s, {2, 9}, o, h);
      EXPECT_EQ(p.spring_count(), 11);
      p.Reset(y0, Eigen::VectorXd::Zero(10));
      const Eigen::VectorXd zero = Eigen::VectorXd::Zero(2);
      for (int k = 0; k < static_cast<int>(std::lround(t_end / h)); ++k) {
        const StepStatus st = p.Step(zero);
        ASSERT_TRUE(st.converged);
        max_it = std::max(max_it, st.iterations);
      }
      err[i] = (p.y() - reference).cwiseAbs().maxCoeff() / y0.cwiseAbs().maxCoeff();
    }
    const int f = static_cast<int>(form);
    // Measured (discrete gradient): 2.2e-3 and 5.5e-4, ratio 3.98.
    EXPECT_LT(err[0], 1e-2) << "form " << f;
    EXPECT_NEAR(err[0] / err[1], 4.0, 0.3) << "form " << f;
    EXPECT_LE(max_it, 6) << "form " << f;
  }
}

TEST(NewmarkPlant, UndampedCubicChainConservesEnergy) {
  NewmarkOptions o;
  o.cubic_ratio = 5.0;
  NewmarkPlant p(Ex21Chain(), {2, 9}, o, 0.01);
  ASSERT_TRUE(p.nonlinear());
  p.Reset(SineShape(10, 4.0), Pattern(10, 1.3, 0.4));
  const double e0 = p.Energy();
  double worst = 0.0;
  int max_it = 0;
  const Eigen::VectorXd zero = Eigen::VectorXd::Zero(2);
  for (int k = 0; k < 10000; ++k) {
    const StepStatus st = p.Step(zero);
    ASSERT_TRUE(st.converged) << "step " << k;
    max_it = std::max(max_it, st.iterations);
    worst = std::max(worst, std::abs(p.Energy() - e0) / e0);
  }
  EXPECT_LT(worst, 1e-11);  // Measured 1.4e-12 (Newton stops at a 1e-12 relative residual).
  EXPECT_LE(max_it, 6);     // Measured 3.
}

// Theorem 2.2 with the DOFC rate feedback u = -C1 S y' acting continuously: the closed loop
// M y'' + (S^T C1 S) y' + K y + h(y) = 0, integrated with the feedback as explicit damping. The
// Lyapunov energy E must fall monotonically, and by exactly the work of the feedback force over
// each step, h vbar^T S^T C1 S vbar (vbar the step's mean velocity), to rounding.
TEST(NewmarkPlant, ContinuousDofcOnCubicChainDecreasesTheLyapunovEnergy) {
  model::Structure s = Ex21Chain();
  const std::vector<int> stations{2, 9};
  const Eigen::Matrix2d c1 = ThesisC1();
  std::vector<Eigen::Triplet<double, int>> t;
  for (int i = 0; i < 2; ++i) {
    for (int j = 0; j < 2; ++j) t.emplace_back(stations[i] - 1, stations[j] - 1, c1(i, j));
  }
  model::SparseMatrix feedback(10, 10);
  feedback.setFromTriplets(t.begin(), t.end());
  s.damping = feedback;
  s.damping_model.kind = model::DampingModel::Kind::kExplicit;
  NewmarkOptions o;
  o.cubic_ratio = 5.0;
  const double h = 0.01;
  NewmarkPlant p(s, stations, o, h);
  const Eigen::VectorXd y0 = SineShape(10, 4.0);
  p.Reset(y0, Eigen::VectorXd::Zero(10));
  // The nonlinearity matters: H(y0) is more than twice the linear strain energy.
  EXPECT_GT(p.CubicEnergy(), 2.0 * 0.5 * y0.dot(s.stiffness * y0));
  const double e0 = p.Energy();
  double e = e0, worst_rise = 0.0, worst_balance = 0.0;
  int max_iterations = 0;
  const Eigen::VectorXd zero = Eigen::VectorXd::Zero(2);
  for (int k = 0; k < 3000; ++k) {
    const Eigen::VectorXd v_start = p.v();
    const StepStatus st = p.Step(zero);
    ASSERT_TRUE(st.converged) << "step " << k << " residual " << st.residual;
    max_iterations = std::max(max_iterations, st.iterations);
    const double next = p.Energy();
    const Eigen::VectorXd vbar = 0.5 * (v_start + p.v());
    const double work = h * vbar.dot(feedback * vbar);
    worst_rise = std::max(worst_rise, (next - e) / e0);
    worst_balance = std::max(worst_balance, std::abs(next - e + work) / e0);
    e = next;
  }
  EXPECT_LE(worst_rise, 1e-14);     // Monotone to rounding (measured: never rises).
  EXPECT_LT(worst_balance, 1e-13);  // Exact discrete dissipation identity (measured 8e-16).
  EXPECT_LE(max_iterations, 6);     // Measured: 2.
  EXPECT_LT(e, 0.02 * e0);          // And the feedback does dissipate (measured 0.63 %).
}

// The same feedback sampled and held as the testbed applies it, u_k = -C1 S v_k over step k.
// Now E_k+1 - E_k = h u_k^T S vbar exactly: negative except when the station rates reverse
// within a step, where the held rate briefly pumps O(h^3) energy. Theorem 2.2 is a continuous-
// time statement; sampling is the only source of the (tiny) rises, as the balance proves.
TEST(NewmarkPlant, SampledDofcOnCubicChainFollowsTheDiscreteEnergyBalance) {
  NewmarkOptions o;
  o.cubic_ratio = 5.0;
  const double h = 0.01;
  NewmarkPlant p(Ex21Chain(), {2, 9}, o, h);
  p.Reset(SineShape(10, 4.0), Eigen::VectorXd::Zero(10));
  const Eigen::Matrix2d c1 = ThesisC1();
  Eigen::VectorXd rate(2), disp(2), u(2), rate_end(2);
  const double e0 = p.Energy();
  double e = e0, worst_balance = 0.0, worst_rise = 0.0;
  int max_iterations = 0;
  for (int k = 0; k < 3000; ++k) {
    p.Outputs(rate, disp);
    u = -c1 * rate;
    const StepStatus st = p.Step(u);
    ASSERT_TRUE(st.converged) << "step " << k << " residual " << st.residual;
    max_iterations = std::max(max_iterations, st.iterations);
    p.Outputs(rate_end, disp);
    const double power = u.dot(0.5 * (rate + rate_end));
    const double next = p.Energy();
    worst_balance = std::max(worst_balance, std::abs(next - e - h * power) / e0);
    if (next > e) {
      EXPECT_GT(power, 0.0) << "step " << k;  // A rise is the held force doing work.
      worst_rise = std::max(worst_rise, (next - e) / e);
    }
    e = next;
  }
  EXPECT_LT(worst_balance, 1e-13);  // Measured 9e-16.
  EXPECT_LT(worst_rise, 1e-5);      // Measured 2.3e-6 (19 of 3000 steps; 5e-9 at h = 1e-3).
  EXPECT_LE(max_iterations, 6);     // Measured: 2.
  EXPECT_LT(e, 0.02 * e0);          // Measured 0.62 %.
}

TEST(NewmarkPlant, SaturationClipsAndCounts) {
  NewmarkOptions o;
  o.saturation_n = 0.5;
  NewmarkPlant clipped(Ex21Chain(), {2, 9}, o, 0.01);
  NewmarkPlant reference(Ex21Chain(), {2, 9}, {}, 0.01);
  EXPECT_EQ(clipped.Step(Eigen::Vector2d(2.0, -0.1)).clipped, 1);
  EXPECT_EQ(reference.Step(Eigen::Vector2d(0.5, -0.1)).clipped, 0);
  EXPECT_TRUE(clipped.y() == reference.y());
  EXPECT_GT(clipped.y()(1), 0.0);
}

// 4. Large chain: the linear step allocates nothing and is bit-for-bit repeatable.
TEST(NewmarkPlant, LargeChainStepDoesNotAllocateAndIsDeterministic) {
  const Eigen::Index n = 100000;
  const model::Structure s = Ex21Chain(n);
  const std::vector<int> stations{2, 50000, 99999};
  NewmarkPlant p(s, stations, {}, 0.01);
  NewmarkPlant q(s, stations, {}, 0.01);
  const Eigen::VectorXd y0 = Pattern(n, 0.001, 0.0003), v0 = Pattern(n, 0.002, 0.0007);
  p.Reset(y0, v0);
  q.Reset(y0, v0);
  Eigen::VectorXd rate(3), disp(3), u(3), rate_end(3);
  double work = 0.0;  // Work of the station forces, sum_k h u_k^T S vbar_k.
  auto run = [&](NewmarkPlant& plant, int steps, double gain) {
    bool ok = true;
    for (int k = 0; k < steps; ++k) {
      plant.Outputs(rate, disp);
      u = -gain * rate;
      u(0) += 0.1;
      ok = plant.Step(u).converged && ok;
      plant.Outputs(rate_end, disp);
      work += plant.period_s() * 0.5 * u.dot(rate + rate_end);
    }
    return ok;
  };
  // p: 1000 steps of a rate feedback loop, all of them counted for heap allocations (the
  // constructor's first solve has allocated CHOLMOD's buffers); q: the first 100 again.
  const double e0 = p.Energy();
  g_allocations = 0;
  g_counting = true;
  const bool ok_p100 = run(p, 100, 0.5);
  g_counting = false;
  const Eigen::VectorXd y100 = p.y(), v100 = p.v(), a100 = p.a();
  g_counting = true;
  const bool ok_p = run(p, 900, 0.5);
  g_counting = false;
  const long step_allocations = g_allocations.load();
  const double work_p = work;
  ASSERT_TRUE(ok_p100 && ok_p);
  ASSERT_TRUE(run(q, 100, 0.5));
  EXPECT_TRUE(q.y() == y100);  // Bit for bit.
  EXPECT_TRUE(q.v() == v100);
  EXPECT_TRUE(q.a() == a100);
  EXPECT_FALSE(y100 == y0);

  g_allocations = 0;
  g_counting = true;
  {
    Eigen::VectorXd probe = Eigen::VectorXd::Constant(1000, 2.0);
    volatile double sink = probe.sum();
    (void)sink;
  }
  g_counting = false;
  if (DOFC_COUNT_MALLOC) {
    EXPECT_GT(g_allocations.load(), 0);  // The counter works...
    EXPECT_EQ(step_allocations, 0);      // ...and Step + Outputs never allocate.
  }
  // Stable and exact: the energy changed by the work of the station forces alone, to rounding
  // (the undamped trapezoidal rule is energy-consistent), after 1000 steps of 100,000 DOFs.
  EXPECT_TRUE(p.y().allFinite());
  EXPECT_NEAR(p.Energy() - e0, work_p, 1e-10 * e0);  // Measured 2.4e-14 e0.
  EXPECT_LT(work_p, 0.0);
}

model::Structure Lattice(int side);

// 4b. Issue 19: the tridiagonal Jacobi path against the direct path it replaces on large chains:
// the same states after 300 steps of a forced, fed-back loop (1e-10 of the state's size), linear
// and cubic (both cubic forms), with Rayleigh or explicit (tridiagonal) damping and pair masses.
// rows x cols standard normal entries (a stand-in for mode shapes in projection tests).
Eigen::MatrixXd NormalMatrix(Eigen::Index rows, Eigen::Index cols, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> normal(0.0, 1.0);
  Eigen::MatrixXd m(rows, cols);
  for (Eigen::Index i = 0; i < m.size(); ++i) m.data()[i] = normal(rng);
  return m;
}

model::Structure RandomChain(Eigen::Index n, unsigned seed) {
  model::Structure s = Ex21Chain(n);
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0.5, 2.0);
  for (Eigen::Index i = 0; i < n; ++i) s.mass.coeffRef(i, i) = u(rng);
  return s;
}

double RelativeDifference(const Eigen::VectorXd& a, const Eigen::VectorXd& b) {
  const double scale = std::max(b.cwiseAbs().maxCoeff(), 1e-300);
  return (a - b).cwiseAbs().maxCoeff() / scale;
}

TEST(NewmarkPlant, JacobiPathMatchesTheDirectPath) {
  const Eigen::Index n = 5000;
  const std::vector<int> stations{3, 1200, 2500, 4999};
  struct Case {
    const char* name;
    double cubic;
    NewmarkOptions::CubicForce form;
    model::DampingModel::Kind damping;
    double pair_mass;
  };
  const Case cases[] = {
      {"linear Rayleigh", 0.0, NewmarkOptions::CubicForce::kDiscreteGradient,
       model::DampingModel::Kind::kRayleigh, 0.0},
      {"linear explicit D, pair masses", 0.0, NewmarkOptions::CubicForce::kDiscreteGradient,
       model::DampingModel::Kind::kExplicit, 0.3},
      {"cubic gradient Rayleigh", 2.0, NewmarkOptions::CubicForce::kDiscreteGradient,
       model::DampingModel::Kind::kRayleigh, 0.0},
      {"cubic trapezoidal undamped, pair masses", 2.0, NewmarkOptions::CubicForce::kTrapezoidal,
       model::DampingModel::Kind::kNone, 0.3},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.name);
    model::Structure s = RandomChain(n, 42);
    s.damping_model.kind = c.damping;
    s.damping_model.alpha_per_s = 0.05;
    s.damping_model.beta_s = 1e-4;
    if (c.damping == model::DampingModel::Kind::kExplicit) s.damping = 0.01 * s.stiffness;
    NewmarkOptions fast_options;
    fast_options.cubic_ratio = c.cubic;
    fast_options.cubic_force = c.form;
    fast_options.pair_mass_kg = c.pair_mass;
    NewmarkOptions direct_options = fast_options;
    direct_options.solver = NewmarkOptions::Solver::kDirect;
    NewmarkPlant fast(s, stations, fast_options, 0.001);
    NewmarkPlant direct(s, stations, direct_options, 0.001);
    EXPECT_TRUE(fast.jacobi());
    EXPECT_FALSE(direct.jacobi());
    EXPECT_LT(fast.dominance(), kJacobiMaxRho);
    // A large, non-modal start (elongations ~0.1: the cubic force is 2 % of the linear one).
    const Eigen::VectorXd y0 = 3.0 * Pattern(n, 0.03, 0.011), v0 = Pattern(n, 0.02, 0.005);
    fast.Reset(y0, v0);
    direct.Reset(y0, v0);
    Eigen::VectorXd rate(4), disp(4), u(4);
    int max_sweeps = 0;
    g_allocations = 0;
    for (int k = 0; k < 300; ++k) {
      fast.Outputs(rate, disp);
      u = -2.0 * rate;
      u(1) += std::sin(0.05 * k);
      g_counting = true;
      const StepStatus a = fast.Step(u);
      g_counting = false;
      direct.Outputs(rate, disp);
      u = -2.0 * rate;
      u(1) += std::sin(0.05 * k);
      const StepStatus b = direct.Step(u);
      ASSERT_TRUE(a.converged && b.converged) << "step " << k;
      max_sweeps = std::max(max_sweeps, a.iterations);
    }
    EXPECT_LT(RelativeDifference(fast.y(), direct.y()), 1e-10);
    EXPECT_LT(RelativeDifference(fast.v(), direct.v()), 1e-10);
    EXPECT_LT(RelativeDifference(fast.a(), direct.a()), 1e-10);
    EXPECT_NEAR(fast.Energy(), direct.Energy(), 1e-10 * direct.Energy());
    EXPECT_LE(max_sweeps, 6);
    if (DOFC_COUNT_MALLOC) {
      EXPECT_EQ(g_allocations.load(), 0);  // No Newton fallback either.
    }
  }
}

// 4b'. Prepare does the command-independent bulk of a Jacobi step ahead of the command (the
// testbed plant runs it while the pairs compute), and Step then redoes only what the command
// reaches: the states are the unprepared plant's to the bit, whatever the stations (at the
// chain's ends, across a chunk boundary, two within each other's reach, one repeated), linear
// or cubic (both forms; a command jump that makes the first pass fail and more follow), with
// damping in the right-hand side or pair masses, saturation, and no allocation.
TEST(NewmarkPlant, PreparedStepIsTheFullStepToTheBit) {
  const Eigen::Index n = 5000;
  // (1-based; chunks of 512 rows: 1536 is the last row of one whose neighbour has no station, 3074
  // the second of one whose predecessor has none.)
  const std::vector<int> stations{1, 2, 512, 513, 1200, 1203, 1536, 2500, 2500, 3074, 4999, 5000};
  const auto pairs = static_cast<Eigen::Index>(stations.size());
  struct Case {
    const char* name;
    bool explicit_damping;
    double cubic;
    NewmarkOptions::CubicForce form;
  };
  const Case cases[] = {
      {"linear, Rayleigh", false, 0.0, NewmarkOptions::CubicForce::kDiscreteGradient},
      {"linear, explicit D, pair masses, saturation", true, 0.0,
       NewmarkOptions::CubicForce::kDiscreteGradient},
      {"cubic gradient, Rayleigh", false, 2.0, NewmarkOptions::CubicForce::kDiscreteGradient},
      {"cubic trapezoidal, explicit D, pair masses, saturation", true, 2.0,
       NewmarkOptions::CubicForce::kTrapezoidal},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.name);
    model::Structure s = RandomChain(n, 7);
    s.damping_model.kind = c.explicit_damping ? model::DampingModel::Kind::kExplicit
                                              : model::DampingModel::Kind::kRayleigh;
    s.damping_model.alpha_per_s = 0.05;
    if (c.explicit_damping) s.damping = 0.01 * s.stiffness;
    NewmarkOptions options;
    options.pair_mass_kg = c.explicit_damping ? 0.3 : 0.0;
    options.saturation_n = c.explicit_damping ? 0.05 : 0.0;
    options.cubic_ratio = c.cubic;
    options.cubic_force = c.form;
    NewmarkPlant prepared(s, stations, options, 0.001);
    NewmarkPlant full(s, stations, options, 0.001);
    ASSERT_TRUE(prepared.jacobi());
    ASSERT_TRUE(prepared.prepares());
    // The prepared plant also projects its state in Prepare's pass (SetProjection); the full
    // one computes ModalStateInto directly: the same bits.
    const Eigen::MatrixXd mass_phi = prepared.MassTimes(NormalMatrix(n, 5, 5));
    prepared.SetProjection(&mass_phi);
    Eigen::VectorXd q_prepared(10), q_full(10);
    const Eigen::VectorXd y0 = Pattern(n, 0.03, 0.011), v0 = Pattern(n, 0.02, 0.005);
    prepared.Reset(y0, v0);
    full.Reset(y0, v0);
    Eigen::VectorXd rate(pairs), disp(pairs), u(pairs);
    int clipped = 0, most_sweeps = 0;
    g_allocations = 0;
    for (int k = 0; k < 300; ++k) {
      prepared.Outputs(rate, disp);
      u = -2.0 * rate;
      u(4) += std::sin(0.05 * k) + (k == 150 ? 40.0 : 0.0);  // a jump at step 150
      const Eigen::VectorXd y_before = prepared.y(), a_before = prepared.a();
      g_counting = true;
      prepared.Prepare();
      prepared.Prepare();  // idempotent
      g_counting = false;
      ASSERT_TRUE(prepared.y() == y_before && prepared.a() == a_before) << "step " << k;
      ASSERT_EQ(prepared.step(), k);
      prepared.ModalStateInto(mass_phi, q_prepared);
      full.ModalStateInto(mass_phi, q_full);
      ASSERT_TRUE(q_prepared == q_full) << "step " << k;
      g_counting = true;
      const StepStatus a = prepared.Step(u);
      g_counting = false;
      const StepStatus b = full.Step(u);
      clipped += a.clipped;
      most_sweeps = std::max(most_sweeps, a.iterations);
      ASSERT_EQ(a.clipped, b.clipped);
      ASSERT_EQ(a.iterations, b.iterations) << "step " << k;
      ASSERT_EQ(a.residual, b.residual) << "step " << k;
      ASSERT_TRUE(prepared.y() == full.y()) << "step " << k;  // Bit for bit.
      ASSERT_TRUE(prepared.v() == full.v()) << "step " << k;
      ASSERT_TRUE(prepared.a() == full.a()) << "step " << k;
    }
    EXPECT_EQ(clipped > 0, c.explicit_damping);
    if (c.cubic > 0.0) {
      EXPECT_GT(most_sweeps, 3);  // the jump took more than one pass
    }
    EXPECT_GT(prepared.y().cwiseAbs().maxCoeff(), 0.0);
    if (DOFC_COUNT_MALLOC) {
      EXPECT_EQ(g_allocations.load(), 0);
    }
    // A Reset forgets a Prepare: the next Step is a full one from the new state.
    prepared.Prepare();
    prepared.Reset(y0, v0);
    full.Reset(y0, v0);
    u.setConstant(0.01);
    prepared.Step(u);
    full.Step(u);
    EXPECT_TRUE(prepared.y() == full.y() && prepared.v() == full.v());
  }
  // Elsewhere Prepare is a no-op: the direct path.
  NewmarkOptions direct;
  direct.solver = NewmarkOptions::Solver::kDirect;
  NewmarkPlant factored(RandomChain(n, 7), {3, 2500}, direct, 0.001);
  EXPECT_FALSE(factored.prepares());
}

// 4b''. With threads > 1 the passes' chunks go to whichever thread takes them first; each chunk
// writes only its own rows, criterion sums and projection terms, so the states, the step
// statuses and the modal state are the one-thread plant's to the bit. The chain is long enough
// (196 chunks, a pass of a few hundred microseconds) that the helpers, woken per pass, take part
// of it; the test checks that they did, so that it compares concurrent passes.
TEST(NewmarkPlant, PassesOnHelperThreadsAreTheOneThreadPassesToTheBit) {
  const Eigen::Index n = 100000;
  const std::vector<int> stations{1, 20000, 51200, 51201, 99999};
  const auto pairs = static_cast<Eigen::Index>(stations.size());
  for (const double cubic : {0.0, 2.0}) {
    SCOPED_TRACE(fmt::format("cubic ratio {}", cubic));
    model::Structure s = RandomChain(n, 11);
    s.damping_model.kind = model::DampingModel::Kind::kRayleigh;
    s.damping_model.alpha_per_s = 0.05;
    NewmarkOptions options;
    options.cubic_ratio = cubic;
    NewmarkPlant one(s, stations, options, 0.001);
    options.threads = 3;
    NewmarkPlant three(s, stations, options, 0.001);
    ASSERT_TRUE(three.jacobi());
    const Eigen::MatrixXd mass_phi = one.MassTimes(NormalMatrix(n, 4, 3));
    one.SetProjection(&mass_phi);
    three.SetProjection(&mass_phi);
    const Eigen::VectorXd y0 = Pattern(n, 0.03, 0.011), v0 = Pattern(n, 0.02, 0.005);
    one.Reset(y0, v0);
    three.Reset(y0, v0);
    Eigen::VectorXd rate(pairs), disp(pairs), u(pairs), q_one(8), q_three(8);
    // Until the helpers took chunks in 60 passes, at least 50 steps (a deadline of 3000).
    int helped_steps = 0, k = 0;
    for (; k < 3000 && (k < 50 || helped_steps < 60); ++k) {
      one.Outputs(rate, disp);
      u = -2.0 * rate;
      u(1) += (k == 30 ? 40.0 : 0.0);   // a jump: a cubic step of several passes
      const bool prepare = k % 3 != 0;  // every third step a whole pass in Step
      const int64_t before = three.helper_chunks();
      if (prepare) {
        one.Prepare();
        three.Prepare();
      }
      one.ModalStateInto(mass_phi, q_one);
      three.ModalStateInto(mass_phi, q_three);
      ASSERT_TRUE(q_one == q_three) << "step " << k;
      const StepStatus a = one.Step(u);
      const StepStatus b = three.Step(u);
      if (three.helper_chunks() > before) ++helped_steps;
      ASSERT_EQ(a.iterations, b.iterations) << "step " << k;
      ASSERT_EQ(a.residual, b.residual) << "step " << k;
      ASSERT_TRUE(one.y() == three.y()) << "step " << k;  // Bit for bit.
      ASSERT_TRUE(one.v() == three.v()) << "step " << k;
      ASSERT_TRUE(one.a() == three.a()) << "step " << k;
    }
    EXPECT_GE(helped_steps, 60) << "the helper threads took no part in " << k << " steps";
    EXPECT_EQ(one.helper_chunks(), 0);
    EXPECT_EQ(three.pass_chunks(), one.pass_chunks());
    EXPECT_LT(three.helper_chunks(), three.pass_chunks());
    // Each pass's first batch (4 chunks of 512 rows) is the caller's before the helpers wake, so
    // they do at most 192 of its 196 chunks, however the threads are scheduled.
    const int64_t per_pass = (n + 511) / 512;
    EXPECT_LE(three.helper_chunks() * per_pass, three.pass_chunks() * (per_pass - 4));
    EXPECT_GT(three.y().cwiseAbs().maxCoeff(), 0.0);
  }
}

// 4c. The cubic Jacobi path starts each step from the predictor 2 w_k-1 - w_k-2 and takes as
// many sweeps as the Newton criterion needs (fewer once the last steps predict well, more after
// a jump of the command, or a Reset that makes the history another trajectory's): the states
// stay those of the direct path (Newton with CHOLMOD, an independent solver) to 1e-10, through
// a command that jumps, a Reset to a new start, and a start that stretches the end spring far.
TEST(NewmarkPlant, CubicJacobiPredictorKeepsTheDirectPathsStates) {
  const Eigen::Index n = 4096;
  const std::vector<int> stations{2, 1000, 4095};
  for (const auto form :
       {NewmarkOptions::CubicForce::kDiscreteGradient, NewmarkOptions::CubicForce::kTrapezoidal}) {
    SCOPED_TRACE(form == NewmarkOptions::CubicForce::kTrapezoidal ? "trapezoidal" : "gradient");
    model::Structure s = RandomChain(n, 7);
    s.damping_model.kind = model::DampingModel::Kind::kRayleigh;
    s.damping_model.alpha_per_s = 0.05;
    NewmarkOptions fast_options;
    fast_options.cubic_ratio = 5.0;
    fast_options.cubic_force = form;
    NewmarkOptions direct_options = fast_options;
    direct_options.solver = NewmarkOptions::Solver::kDirect;
    NewmarkPlant fast(s, stations, fast_options, 0.001);
    NewmarkPlant direct(s, stations, direct_options, 0.001);
    ASSERT_TRUE(fast.jacobi());
    const Eigen::VectorXd y0 = Pattern(n, 0.002, 0.0007), v0 = 0.1 * Pattern(n, 0.001, 0.003);
    // The second start: the last mass displaced by 0.3 m next to the fixed end (its spring far
    // into the cubic range), the rest at rest.
    Eigen::VectorXd y1 = Eigen::VectorXd::Zero(n);
    y1(n - 1) = 0.3;
    const Eigen::VectorXd v1 = Eigen::VectorXd::Zero(n);
    fast.Reset(y0, v0);
    direct.Reset(y0, v0);
    Eigen::VectorXd rate(3), disp(3), u(3);
    std::vector<int> sweeps;
    for (int k = 0; k < 400; ++k) {
      if (k == 250) {
        fast.Reset(y1, v1, k);
        direct.Reset(y1, v1, k);
      }
      auto command = [&](NewmarkPlant& p) {
        p.Outputs(rate, disp);
        u = -1.5 * rate;
        if (k >= 120) u(1) += 40.0;  // A step of the command: the predictor misses once.
        return p.Step(u);
      };
      const StepStatus a = command(fast);
      const StepStatus b = command(direct);
      ASSERT_TRUE(a.converged && b.converged) << "step " << k;
      EXPECT_LE(a.residual, fast_options.newton_tolerance) << "step " << k;
      sweeps.push_back(a.iterations);
      if (k == 119 || k == 120 || k == 249 || k == 399) {
        SCOPED_TRACE(k);
        EXPECT_LT(RelativeDifference(fast.y(), direct.y()), 1e-10);
        EXPECT_LT(RelativeDifference(fast.v(), direct.v()), 1e-10);
        EXPECT_LT(RelativeDifference(fast.a(), direct.a()), 1e-10);
      }
    }
    EXPECT_NEAR(fast.Energy(), direct.Energy(), 1e-10 * direct.Energy());
    // What the predictor buys: from w = 0 (the first step, no history) the sweeps the linear
    // path's a-priori count gives (3 at this rho) and more; once the history predicts, fewer
    // (2 here; 1 on the smoother bench chain), and more only around the jump and the new start.
    auto at_most = [&](int from, int to, int limit) {
      return std::all_of(sweeps.begin() + from, sweeps.begin() + to,
                         [limit](int x) { return x <= limit; });
    };
    std::string counts;
    for (int x : sweeps) counts += std::to_string(x) + " ";
    SCOPED_TRACE("sweeps per step: " + counts);
    EXPECT_GE(sweeps[0], 3);
    EXPECT_TRUE(at_most(60, 120, 2)) << "steady: more than two sweeps";
    EXPECT_TRUE(at_most(200, 250, 2)) << "after the jump: more than two sweeps";
    EXPECT_TRUE(at_most(320, 400, 2)) << "after the Reset: more than two sweeps";
    EXPECT_GT(*std::max_element(sweeps.begin() + 120, sweeps.begin() + 125), 2)
        << "the jump of the command did not need another sweep (is the criterion checked?)";
    EXPECT_GT(*std::max_element(sweeps.begin() + 250, sweeps.begin() + 255), 2)
        << "the Reset did not need another sweep (is the old history used?)";
  }
}

// 4e. The cubic pass computes A's sub-diagonal from K's when set-up finds it to be exactly that
// (Rayleigh damping), and reads it otherwise (the same D given explicitly, whose A is built
// another way): the two plants agree to rounding, over steps with the predictor, a command
// jump and the prepared step, and a() too.
TEST(NewmarkPlant, CubicPassWithASubDiagonalFromKIsThePassThatReadsIt) {
  const Eigen::Index n = 5000;
  const std::vector<int> stations{3, 1200, 2500, 4999};
  model::Structure rayleigh = RandomChain(n, 11);
  rayleigh.damping_model.kind = model::DampingModel::Kind::kRayleigh;
  rayleigh.damping_model.alpha_per_s = 0.05;
  rayleigh.damping_model.beta_s = 1e-4;
  model::Structure explicit_d = rayleigh;
  explicit_d.damping_model.kind = model::DampingModel::Kind::kExplicit;
  explicit_d.damping = 0.05 * rayleigh.mass + 1e-4 * rayleigh.stiffness;
  NewmarkOptions options;
  options.cubic_ratio = 2.0;
  NewmarkPlant derived(rayleigh, stations, options, 0.001);
  NewmarkPlant read(explicit_d, stations, options, 0.001);
  ASSERT_TRUE(derived.jacobi() && read.jacobi());
  EXPECT_TRUE(derived.jacobi_a_from_stiffness());
  EXPECT_FALSE(read.jacobi_a_from_stiffness());
  const Eigen::VectorXd y0 = 3.0 * Pattern(n, 0.03, 0.011), v0 = Pattern(n, 0.02, 0.005);
  derived.Reset(y0, v0);
  read.Reset(y0, v0);
  Eigen::VectorXd rate(4), disp(4), u(4);
  for (int k = 0; k < 200; ++k) {
    for (NewmarkPlant* p : {&derived, &read}) {
      p->Outputs(rate, disp);
      if (k % 2 == 0) p->Prepare();
      u = -2.0 * rate;
      if (k >= 100) u(1) += 20.0;
      ASSERT_TRUE(p->Step(u).converged) << "step " << k;
    }
  }
  EXPECT_LT(RelativeDifference(derived.y(), read.y()), 1e-12);
  EXPECT_LT(RelativeDifference(derived.v(), read.v()), 1e-12);
  EXPECT_LT(RelativeDifference(derived.a(), read.a()), 1e-12);
  EXPECT_GT(derived.y().norm(), 0.0);
}

TEST(NewmarkPlant, JacobiPathOnlyWhereItApplies) {
  // Too small, too coarse a period (rho > 1e-3), not tridiagonal: the direct path.
  EXPECT_FALSE(NewmarkPlant(Ex21Chain(500), {2}, {}, 0.001).jacobi());
  NewmarkPlant coarse(Ex21Chain(5000), {2}, {}, 0.1);
  EXPECT_FALSE(coarse.jacobi());
  EXPECT_GT(coarse.dominance(), kJacobiMaxRho);
  EXPECT_FALSE(NewmarkPlant(Lattice(12), {2}, {}, 0.001).jacobi());
  EXPECT_TRUE(NewmarkPlant(Ex21Chain(5000), {2}, {}, 0.001).jacobi());
}

// A 3-D lattice of unit masses, each joined to its 6 neighbours by springs k (ground springs
// at the faces): the factor is supernodal, unlike a chain's, and every DOF has 6 springs.
model::Structure Lattice(int side) {
  const int n = side * side * side;
  auto index = [side](int i, int j, int l) { return (i * side + j) * side + l; };
  std::vector<Eigen::Triplet<double, int>> kt, mt;
  for (int i = 0; i < side; ++i) {
    for (int j = 0; j < side; ++j) {
      for (int l = 0; l < side; ++l) {
        const int a = index(i, j, l);
        mt.emplace_back(a, a, kMass);
        kt.emplace_back(a, a, 6.0 * kSpring);  // 6 springs per mass; missing ones to ground.
        const int next[3] = {i + 1 < side ? index(i + 1, j, l) : -1,
                             j + 1 < side ? index(i, j + 1, l) : -1,
                             l + 1 < side ? index(i, j, l + 1) : -1};
        for (int b : next) {
          if (b < 0) continue;
          kt.emplace_back(a, b, -kSpring);
          kt.emplace_back(b, a, -kSpring);
        }
      }
    }
  }
  model::Structure s;
  s.name = "lattice";
  s.mass.resize(n, n);
  s.mass.setFromTriplets(mt.begin(), mt.end());
  s.stiffness.resize(n, n);
  s.stiffness.setFromTriplets(kt.begin(), kt.end());
  return s;
}

TEST(NewmarkPlant, SupernodalLatticeStepDoesNotAllocateAndConservesEnergy) {
  const int side = 10;
  const model::Structure s = Lattice(side);
  const Eigen::Index n = s.dof();
  NewmarkPlant p(s, {1, static_cast<int>(n)}, {}, 0.05);
  EXPECT_TRUE(p.factor_supernodal());
  // 3 side^2 (side - 1) internal springs, and one ground spring (the row sum) at every mass on
  // the surface.
  EXPECT_EQ(p.spring_count(),
            3 * side * side * (side - 1) + (n - (side - 2) * (side - 2) * (side - 2)));
  p.Reset(Pattern(n, 0.37, 0.011), Pattern(n, 0.05, 0.7));
  const double e0 = p.Energy();
  const Eigen::VectorXd zero = Eigen::VectorXd::Zero(2);
  g_allocations = 0;
  g_counting = true;
  for (int k = 0; k < 200; ++k) p.Step(zero);
  g_counting = false;
  if (DOFC_COUNT_MALLOC) {
    EXPECT_EQ(g_allocations.load(), 0);
  }
  EXPECT_NEAR(p.Energy(), e0, 1e-12 * e0);

  // The cubic lattice: Newton with supernodal refactorisations, energy still conserved.
  NewmarkOptions o;
  o.cubic_ratio = 5.0;
  NewmarkPlant c(s, {1, static_cast<int>(n)}, o, 0.05);
  c.Reset(Pattern(n, 0.37, 0.011), Pattern(n, 0.05, 0.7));
  EXPECT_GT(c.CubicEnergy(), 0.1 * c.Energy());
  const double c0 = c.Energy();
  int max_it = 0;
  for (int k = 0; k < 20; ++k) {
    const StepStatus st = c.Step(zero);
    ASSERT_TRUE(st.converged) << "step " << k;
    max_it = std::max(max_it, st.iterations);
  }
  // The Newton path does allocate: CHOLMOD's supernodal numeric factorisation opens an OpenMP
  // parallel region per supernode, and libgomp allocates for each.
  EXPECT_LE(max_it, 6);                     // Measured 5.
  EXPECT_NEAR(c.Energy(), c0, 1e-11 * c0);  // Measured 4e-15.
}

// 5. Invalid construction.
std::string ConstructionError(const model::Structure& s, std::vector<int> stations,
                              double period_s = 0.01, NewmarkOptions o = {}) {
  try {
    NewmarkPlant p(s, std::move(stations), o, period_s);
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "(no std::invalid_argument)";
}

TEST(NewmarkPlant, InvalidConstructionThrowsWithTheProblemNamed) {
  using ::testing::HasSubstr;
  model::Structure s = Ex21Chain();
  EXPECT_THAT(ConstructionError(s, {0}), HasSubstr("station 0 is outside 1..10"));
  EXPECT_THAT(ConstructionError(s, {2, 11}), HasSubstr("station 11 is outside 1..10"));
  EXPECT_THAT(ConstructionError(s, {2}, 0.0), HasSubstr("period_s = 0"));
  NewmarkOptions negative;
  negative.pair_mass_kg = -1.0;
  EXPECT_THAT(ConstructionError(s, {2}, 0.01, negative), HasSubstr("pair_mass_kg"));
  for (const int threads : {0, kMaxThreads + 1}) {
    NewmarkOptions o;
    o.threads = threads;
    EXPECT_THAT(ConstructionError(s, {2}, 0.01, o),
                HasSubstr(fmt::format("option threads = {} must be in [1, 16]", threads)));
  }
  s.damping_model.kind = model::DampingModel::Kind::kModal;
  s.damping_model.ratios = {0.005};
  const std::string modal = ConstructionError(s, {2, 9});
  EXPECT_THAT(modal, HasSubstr("modal damping"));
  EXPECT_THAT(modal, HasSubstr("Rayleigh"));
  s.damping_model.kind = model::DampingModel::Kind::kExplicit;
  EXPECT_THAT(ConstructionError(s, {2, 9}), HasSubstr("explicit damping needs"));

  NewmarkPlant p(Ex21Chain(), {2, 9}, {}, 0.01);
  EXPECT_THROW(p.Reset(Eigen::VectorXd::Zero(9), Eigen::VectorXd::Zero(10)), std::invalid_argument);
  EXPECT_THROW(p.ModalCoordinates(Eigen::MatrixXd::Zero(9, 2)), std::invalid_argument);
}

}  // namespace
}  // namespace dofc::sim
