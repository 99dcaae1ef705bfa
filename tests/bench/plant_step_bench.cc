// Plant step cost vs N (issue 8, line 3). Not a test. Times one step of the two plant
// integrators the testbed flies, on uniform FIXED_FIXED chains (unit masses, 10 N/m springs)
// with n pairs spread along the chain, and measures the machine's memory bandwidth in the same
// process with a STREAM-like triad, so each step can be compared with the memory traffic it needs:
//   dofc_plant_step_bench [--sizes 1000,10000,100000,1000000] [--modal-sizes 1000]
//                         [--reduced-sizes 10000,100000,1000000] [--reduced-modes 18]
//                         [--pairs 4] [--rate 1000] [--steps 500] [--triad-mb 64]
//                         [--cubic-sizes 100000] [--cubic-ratio 1e4] [--direct-sizes 100000]
// Prints one JSON object on stdout:
// - triad: a = b + s c over three arrays of --triad-mb MiB each, best of 5 passes; GB/s counted
//   as STREAM does (24 bytes per element: two reads, one write); measured before and after the
//   cases, and the better of the two is the bandwidth the bounds use.
// - newmark: NewmarkPlant (average acceleration, CHOLMOD factor of M + h/2 D + h^2/4 K, Rayleigh
//   damping alpha = 0.01/s) per N: step time p50/p99/min [us] over --steps steps (1e6: a fifth
//   of them), real-time factor = period / p50, nnz(L), and the bytes a step must move at least
//   (estimate below) with the time that takes at the triad's bandwidth.
//   The solver is NewmarkOptions::Solver::kAuto (the tridiagonal Jacobi path where it applies:
//   "jacobi", "dominance", "sweeps"); --direct-sizes repeats those sizes with kDirect (CHOLMOD's
//   factor, the path before issue 19) in the same process, interleaved in blocks of 50 steps
//   with the kAuto plant; --cubic-sizes adds cubic springs (cubic_ratio --cubic-ratio: with the
//   start below the cubic force is about 2 % of the linear one), kAuto and kDirect (Newton with
//   CHOLMOD) interleaved the same way.
// - newmark_loop (--loop-sizes, linear and cubic): the same chain stepped as the testbed's plant
//   node does it, with the modal state of --loop-modes analytic modes each step (the record and
//   the interlock, projected in Prepare's pass) and Prepare before Step; the parts' p50s
//   ("prepare_us" includes the projection), "after_command_us" the Step after Prepare (what is
//   left once the commands are in), the real-time factor of the whole.
// - modal: DiscretePlant (exact ZOH, dense Ad of dim 2r) on the chain's analytic modes
//   (phi_ij = sqrt(2/(N+1)) sin(i j pi/(N+1)), omega_j = 2 sqrt(10) sin(j pi/(2(N+1))), modal
//   damping 0.005): all N modes for --modal-sizes (the testbed's default for N <= 2000), the
//   lowest --reduced-modes for --reduced-sizes (its default above, n + max(n, 10) modes). The
//   step is one product with Ad: 8 dim^2 bytes of traffic when dense, 12 B per nonzero when
//   DiscretePlant keeps it compressed (uncoupled modes: 2 x 2 per mode; "sparse_ad").
#include <fmt/core.h>
#include <time.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <numbers>
#include <optional>
#include <string>
#include <vector>

#include "model/chain.hpp"
#include "sim/discrete_plant.hpp"
#include "sim/newmark_plant.hpp"
#include "sim/plant_state_space.hpp"

namespace {

using Clock = std::chrono::steady_clock;

double Seconds(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double>(b - a).count();
}

struct Args {
  std::vector<long> sizes{1000, 10000, 100000, 1000000};
  std::vector<long> modal_sizes{1000};
  std::vector<long> reduced_sizes{10000, 100000, 1000000};
  long reduced_modes = 18;
  std::vector<long> cubic_sizes{100000};
  double cubic_ratio = 1e4;
  std::vector<long> direct_sizes{100000};
  std::vector<long> loop_sizes{100000};
  long loop_modes = 12;
  std::vector<int> loop_threads{1, 2};
  int pairs = 4;
  double rate_hz = 1000.0;
  int steps = 500;
  double triad_mb = 64.0;
};

void AddOptions(CLI::App& app, Args& a) {
  app.add_option("--sizes", a.sizes, "Newmark chain sizes N")->delimiter(',');
  app.add_option("--modal-sizes", a.modal_sizes, "modal propagator with all N modes")
      ->delimiter(',');
  app.add_option("--reduced-sizes", a.reduced_sizes, "modal propagator, lowest modes only")
      ->delimiter(',');
  app.add_option("--reduced-modes", a.reduced_modes, "modes of the reduced cases");
  app.add_option("--cubic-sizes", a.cubic_sizes, "Newmark chain sizes with cubic springs")
      ->delimiter(',');
  app.add_option("--cubic-ratio", a.cubic_ratio, "k3 / k of the cubic springs");
  app.add_option("--direct-sizes", a.direct_sizes,
                 "sizes also run with the direct solver (kDirect), interleaved")
      ->delimiter(',');
  app.add_option("--loop-sizes", a.loop_sizes,
                 "Newmark chain sizes also timed as the testbed's plant steps them (outputs, "
                 "modal state, Prepare, Step), linear and with the cubic springs")
      ->delimiter(',');
  app.add_option("--loop-modes", a.loop_modes,
                 "modes of the loop cases' modal state (the testbed's for 4 pairs: 12)");
  app.add_option("--loop-threads", a.loop_threads,
                 "NewmarkOptions::threads of the loop cases, each count a case")
      ->delimiter(',')
      ->check(CLI::Range(1, dofc::sim::kMaxThreads));
  app.add_option("--pairs", a.pairs, "S/A pairs spread along the chain");
  app.add_option("--rate", a.rate_hz, "step rate [Hz] for the real-time factor");
  app.add_option("--steps", a.steps, "timed steps per case");
  app.add_option("--triad-mb", a.triad_mb, "size of each triad array [MiB]");
}

/// Best-of-5 triad bandwidth [GB/s] over three arrays of `mb` MiB each.
double TriadGbPerS(double mb) {
  const size_t n = static_cast<size_t>(mb * 1024 * 1024 / 8);
  std::vector<double> a(n, 0.0), b(n, 1.0), c(n, 2.0);
  const double s = 3.0;
  double best = 1e30;
  for (int pass = 0; pass < 6; ++pass) {
    const auto t0 = Clock::now();
    double* __restrict pa = a.data();
    const double* __restrict pb = b.data();
    const double* __restrict pc = c.data();
    for (size_t i = 0; i < n; ++i) pa[i] = pb[i] + s * pc[i];
    const double t = Seconds(t0, Clock::now());
    if (pass > 0) best = std::min(best, t);  // the first pass faults the pages in
  }
  volatile double sink = a[n / 2];
  (void)sink;
  return 24.0 * static_cast<double>(n) / best / 1e9;
}

std::vector<int> Stations(long n_dof, int pairs) {
  std::vector<int> s;
  for (int i = 1; i <= pairs; ++i) {
    s.push_back(static_cast<int>(
        std::lround(static_cast<double>(i) * static_cast<double>(n_dof + 1) / (pairs + 1))));
  }
  return s;
}

struct Timing {
  double p50_us, p99_us, min_us;
};

template <class StepFn>
Timing TimeSteps(int steps, StepFn&& step) {
  std::vector<double> t;
  t.reserve(static_cast<size_t>(steps));
  for (int k = 0; k < steps + 10; ++k) {
    const auto a = Clock::now();
    step();
    const auto b = Clock::now();
    if (k >= 10) t.push_back(Seconds(a, b) * 1e6);
  }
  std::sort(t.begin(), t.end());
  return {t[t.size() / 2], t[std::min(t.size() - 1, t.size() * 99 / 100)], t.front()};
}

/// One measured case: its own fields (JSON members, without braces) and what the bandwidth
/// comparison needs, which is formatted once the triad has been measured again at the end.
struct Case {
  std::string fields;
  Timing timing;
  double period_s;
  double bytes;
};

std::string CaseJson(const Case& c, double triad_gbs) {
  const double bound_us = c.bytes / (triad_gbs * 1e9) * 1e6;
  return fmt::format(
      "{{{}, \"step_us\": {{\"p50\": {:.2f}, \"p99\": {:.2f}, \"min\": {:.2f}}}, "
      "\"realtime_factor\": {:.3f}, \"bytes_per_step\": {:.0f}, \"bandwidth_bound_us\": {:.2f}, "
      "\"step_over_bound\": {:.2f}}}",
      c.fields, c.timing.p50_us, c.timing.p99_us, c.timing.min_us,
      c.period_s * 1e6 / c.timing.p50_us, c.bytes, bound_us, c.timing.p50_us / bound_us);
}

dofc::model::Structure Chain(long n) {
  return dofc::model::MakeChain({n, {1.0}, {10.0}, dofc::model::ChainSpec::Boundary::kFixedFixed});
}

dofc::sim::NewmarkPlant MakeNewmark(long n, const Args& a, double cubic_ratio,
                                    dofc::sim::NewmarkOptions::Solver solver, int threads = 1) {
  dofc::model::Structure s = Chain(n);
  s.damping_model.kind = dofc::model::DampingModel::Kind::kRayleigh;
  s.damping_model.alpha_per_s = 0.01;
  dofc::sim::NewmarkOptions o;
  o.cubic_ratio = cubic_ratio;
  o.solver = solver;
  o.threads = threads;
  dofc::sim::NewmarkPlant p(s, Stations(n, a.pairs), o, 1.0 / a.rate_hz);
  Eigen::VectorXd y0(n), v0 = Eigen::VectorXd::Zero(n);
  // A smooth start that vanishes at both fixed ends: 0.5 sin(j pi x), x = (i + 1) / (N + 1),
  // with j = round(3e-3 N / pi) half-waves, so neighbouring masses differ by at most ~1.5e-3 m
  // whatever N (a start that does not vanish at an end stretches the end spring by 0.5 m).
  const double waves =
      std::max(1.0, std::round(3.0e-3 * static_cast<double>(n) / std::numbers::pi));
  for (long i = 0; i < n; ++i) {
    y0(i) = 0.5 * std::sin(waves * std::numbers::pi * static_cast<double>(i + 1) /
                           static_cast<double>(n + 1));
  }
  p.Reset(y0, v0);
  return p;
}

// Times `plants` (one or two) step by step, in blocks of 50 steps taken in turn, so that both
// see the same machine; returns one Timing per plant and the largest iteration count.
double ThreadCpuSeconds() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

std::vector<Timing> TimeInterleaved(std::vector<dofc::sim::NewmarkPlant*> plants, int steps,
                                    int pairs, int* max_iterations,
                                    std::vector<double>* cpu_p50_us) {
  std::vector<std::vector<double>> t(plants.size()), cpu(plants.size());
  Eigen::VectorXd rate(pairs), disp(pairs), u(pairs);
  *max_iterations = 0;
  constexpr int kBlock = 50;
  for (int done = -10; done < steps; done += kBlock) {
    for (size_t q = 0; q < plants.size(); ++q) {
      for (int k = 0; k < kBlock && done + k < steps; ++k) {
        const double c0 = ThreadCpuSeconds();
        const auto t0 = Clock::now();
        plants[q]->Outputs(rate, disp);
        u = -0.5 * rate;
        const dofc::sim::StepStatus st = plants[q]->Step(u);
        const auto t1 = Clock::now();
        const double c1 = ThreadCpuSeconds();
        if (done + k >= 0) {
          t[q].push_back(Seconds(t0, t1) * 1e6);
          cpu[q].push_back((c1 - c0) * 1e6);
        }
        *max_iterations = std::max(*max_iterations, st.iterations);
      }
    }
  }
  cpu_p50_us->clear();
  for (auto& v : cpu) {
    std::sort(v.begin(), v.end());
    cpu_p50_us->push_back(v[v.size() / 2]);
  }
  std::vector<Timing> out;
  for (auto& v : t) {
    std::sort(v.begin(), v.end());
    out.push_back({v[v.size() / 2], v[std::min(v.size() - 1, v.size() * 99 / 100)], v.front()});
  }
  return out;
}

std::vector<Case> NewmarkCases(long n, const Args& a, double cubic_ratio, bool with_direct) {
  using Solver = dofc::sim::NewmarkOptions::Solver;
  const double period = 1.0 / a.rate_hz;
  const auto t0 = Clock::now();
  dofc::sim::NewmarkPlant fast = MakeNewmark(n, a, cubic_ratio, Solver::kAuto);
  const double build_s = Seconds(t0, Clock::now());
  std::vector<dofc::sim::NewmarkPlant*> plants{&fast};
  std::optional<dofc::sim::NewmarkPlant> direct;
  if (with_direct) {
    direct.emplace(MakeNewmark(n, a, cubic_ratio, Solver::kDirect));
    plants.push_back(&*direct);
  }
  int steps = n >= 1000000 ? std::max(20, a.steps / 5) : a.steps;
  if (cubic_ratio > 0.0 && with_direct) steps = std::max(20, steps / 5);  // Newton is slow
  int max_iterations = 0;
  std::vector<double> cpu_us;
  const std::vector<Timing> t = TimeInterleaved(plants, steps, a.pairs, &max_iterations, &cpu_us);
  // Least traffic of one linear step [bytes]: the factor L read forward and backward (value +
  // row index, 12 B per entry, each pass), -K and 2 alpha M in CSC (12 B per entry), and the
  // N-vectors it streams: 2y + h v (r, r, w), K x (r x, r+w rhs), D v (r v, r+w rhs), the solve's
  // permuted copies in and out (4 passes) and its two triangular passes over x (r+w each), and
  // Advance (y += h v + w: r, r, r, w; a = c w: r, w; v += c w: r, r, w) = 25 passes of 8 N.
  // (The Jacobi path moves less: y, v, the coefficient arrays and y, v, a out, ~11 passes.)
  std::vector<Case> out;
  for (size_t q = 0; q < plants.size(); ++q) {
    const dofc::sim::NewmarkPlant& p = *plants[q];
    const double lnz = p.factor_nonzeros();
    const double nnz_k = 3.0 * static_cast<double>(n) - 2.0;
    const double bytes = 2.0 * 12.0 * lnz + 12.0 * (nnz_k + static_cast<double>(n)) +
                         25.0 * 8.0 * static_cast<double>(n);
    out.push_back(
        {fmt::format("\"integrator\": \"newmark\", \"dof\": {}, \"pairs\": {}, "
                     "\"build_s\": {:.4f}, \"steps\": {}, \"factor_nonzeros\": {:.0f}, "
                     "\"supernodal\": {}, \"solver\": \"{}\", \"jacobi\": {}, "
                     "\"dominance\": {:.3g}, \"cubic_ratio\": {:g}, "
                     "\"max_iterations\": {}, \"thread_cpu_us_p50\": {:.2f}, "
                     "\"cpu_realtime_factor\": {:.3f}",
                     n, a.pairs, build_s, steps, lnz, p.factor_supernodal() ? "true" : "false",
                     q == 0 ? "auto" : "direct", p.jacobi() ? "true" : "false", p.dominance(),
                     cubic_ratio, max_iterations, cpu_us[q], period * 1e6 / cpu_us[q]),
         t[q], period, bytes});
  }
  return out;
}

// The analytic modes of the unit-mass chain (mass-normalised), N x r.
Eigen::MatrixXd ChainModes(long n, long r) {
  Eigen::MatrixXd phi(n, r);
  const double pi = std::numbers::pi;
  const double scale = std::sqrt(2.0 / static_cast<double>(n + 1));
  for (long j = 0; j < r; ++j) {
    for (long i = 0; i < n; ++i) {
      phi(i, j) = scale * std::sin(static_cast<double>((i + 1) * (j + 1)) * pi /
                                   static_cast<double>(n + 1));
    }
  }
  return phi;
}

double P50(std::vector<double>& v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

// What the testbed's plant does per step with a Newmark plant, in its order: the outputs,
// Prepare (while the pairs compute; with the modal state of the last step's result for the
// record and the interlock projected in its pass, SetProjection), ModalStateInto (which then
// only copies it), then Step once the commands are there.
// The timing is the whole; the parts are reported, "after_command_us" being what is left
// between the commands' arrival and the next step's samples.
Case LoopCase(long n, const Args& a, double cubic_ratio, int threads) {
  using Solver = dofc::sim::NewmarkOptions::Solver;
  const double period = 1.0 / a.rate_hz;
  dofc::sim::NewmarkPlant p = MakeNewmark(n, a, cubic_ratio, Solver::kAuto, threads);
  const Eigen::MatrixXd mass_phi = p.MassTimes(ChainModes(n, a.loop_modes));
  p.SetProjection(&mass_phi);  // as the testbed's LivePlant does
  Eigen::VectorXd rate(a.pairs), disp(a.pairs), u(a.pairs), x(2 * a.loop_modes);
  std::vector<double> outputs, modal, prepare, after;
  const int steps = a.steps;
  const int64_t helped_before = p.helper_chunks();
  const Timing t = TimeSteps(steps, [&] {
    const auto t0 = Clock::now();
    p.Outputs(rate, disp);
    const auto t1 = Clock::now();
    p.Prepare();  // with the modal state of the current state in its pass
    const auto t2 = Clock::now();
    p.ModalStateInto(mass_phi, x);
    const auto t3 = Clock::now();
    u = -0.5 * rate;
    p.Step(u);
    const auto t4 = Clock::now();
    outputs.push_back(Seconds(t0, t1) * 1e6);
    prepare.push_back(Seconds(t1, t2) * 1e6);
    modal.push_back(Seconds(t2, t3) * 1e6);
    after.push_back(Seconds(t3, t4) * 1e6);
  });
  // The share of the passes' chunks the helper threads took (TimeSteps runs 10 more steps).
  const double chunks = std::ceil(static_cast<double>(n) / 512.0) * (steps + 10);
  const double helper_share = static_cast<double>(p.helper_chunks() - helped_before) / chunks;
  // The step's traffic (as NewmarkCases' Jacobi estimate, ~11 passes of 8 N) plus M_s phi and
  // y, v once for the modal state.
  const double bytes =
      11.0 * 8.0 * static_cast<double>(n) + 8.0 * static_cast<double>(n * a.loop_modes + 2 * n);
  return {fmt::format("\"integrator\": \"newmark_loop\", \"dof\": {}, \"pairs\": {}, "
                      "\"modes\": {}, \"threads\": {}, \"helper_share\": {:.3f}, "
                      "\"steps\": {}, \"jacobi\": {}, "
                      "\"prepares\": {}, "
                      "\"cubic_ratio\": {:g}, \"outputs_us\": {:.2f}, \"modal_state_us\": "
                      "{:.2f}, \"prepare_us\": {:.2f}, \"after_command_us\": {:.2f}",
                      n, a.pairs, a.loop_modes, threads, helper_share, steps,
                      p.jacobi() ? "true" : "false", p.prepares() ? "true" : "false", cubic_ratio,
                      P50(outputs), P50(modal), P50(prepare), P50(after)),
          t, period, bytes};
}

Case ModalCase(long n, long modes, const Args& a) {
  dofc::model::Structure s = Chain(n);
  s.damping_model.kind = dofc::model::DampingModel::Kind::kModal;
  s.damping_model.ratios = {0.005};
  const long r = std::min(modes, n);
  dofc::modal::ModalBasis basis;
  basis.omega_rad_s.resize(r);
  basis.phi.resize(n, r);
  const double pi = std::numbers::pi;
  const double scale = std::sqrt(2.0 / static_cast<double>(n + 1));
  for (long j = 0; j < r; ++j) {
    basis.omega_rad_s(j) =
        2.0 * std::sqrt(10.0) *
        std::sin(static_cast<double>(j + 1) * pi / (2.0 * static_cast<double>(n + 1)));
    for (long i = 0; i < n; ++i) {
      basis.phi(i, j) = scale * std::sin(static_cast<double>((i + 1) * (j + 1)) * pi /
                                         static_cast<double>(n + 1));
    }
  }
  basis.complete = r == n;
  basis.method = "analytic chain modes";
  const double period = 1.0 / a.rate_hz;
  const auto t0 = Clock::now();
  dofc::sim::DiscretePlant p(dofc::sim::BuildPlant(s, basis, Stations(n, a.pairs), {}), period);
  const double build_s = Seconds(t0, Clock::now());
  Eigen::VectorXd x = Eigen::VectorXd::Zero(p.continuous().dim());
  x(0) = 1.0;
  p.Reset(x);
  Eigen::VectorXd rate(a.pairs), disp(a.pairs), u(a.pairs);
  const long dim = p.continuous().dim();
  const int steps = dim >= 1000 ? std::max(50, a.steps / 5) : a.steps;
  const Timing t = TimeSteps(steps, [&] {
    p.Outputs(rate, disp);
    u = -0.5 * rate;
    p.Step(u);
  });
  // Ad is read once per step (dense: dim^2 doubles; compressed: 12 B per nonzero + column
  // pointers); Bd, C_rate, C_disp, F are dim x n each; x is read and next written.
  const double d = static_cast<double>(dim);
  const double ad_bytes =
      p.sparse_ad() ? 12.0 * static_cast<double>((p.ad().array() != 0.0).count()) + 4.0 * d
                    : 8.0 * d * d;
  const double bytes = ad_bytes + 4.0 * 8.0 * d * a.pairs + 3.0 * 8.0 * d;
  return {fmt::format("\"integrator\": \"modal\", \"dof\": {}, \"modes\": {}, "
                      "\"state_dim\": {}, \"pairs\": {}, \"build_s\": {:.4f}, \"steps\": {}, "
                      "\"sparse_ad\": {}",
                      n, r, dim, a.pairs, build_s, steps, p.sparse_ad() ? "true" : "false"),
          t, period, bytes};
}

}  // namespace

int main(int argc, char** argv) {
  try {
    CLI::App app{"Plant step cost vs N: Newmark and the modal propagator vs a STREAM triad"};
    Args a;
    AddOptions(app, a);
    CLI11_PARSE(app, argc, argv);
    const double triad = TriadGbPerS(a.triad_mb);
    std::fprintf(stderr, "plant_step_bench: triad %.2f GB/s\n", triad);
    std::vector<Case> cases;
    auto add = [&](Case c) {
      std::fprintf(stderr, "%s\n", CaseJson(c, triad).c_str());
      cases.push_back(std::move(c));
    };
    // (An empty list on the command line arrives as {0}.)
    auto has = [](const std::vector<long>& v, long n) {
      return std::find(v.begin(), v.end(), n) != v.end();
    };
    for (long n : a.sizes) {
      if (n <= 0) continue;
      for (Case& c : NewmarkCases(n, a, 0.0, has(a.direct_sizes, n))) add(std::move(c));
    }
    for (long n : a.cubic_sizes) {
      if (n <= 0) continue;
      for (Case& c : NewmarkCases(n, a, a.cubic_ratio, has(a.direct_sizes, n))) add(std::move(c));
    }
    for (long n : a.loop_sizes) {
      if (n <= 0) continue;
      for (int threads : a.loop_threads) {
        add(LoopCase(n, a, 0.0, threads));
        add(LoopCase(n, a, a.cubic_ratio, threads));
      }
    }
    for (long n : a.modal_sizes) {
      if (n > 0) add(ModalCase(n, n, a));
    }
    for (long n : a.reduced_sizes) {
      if (n > 0) add(ModalCase(n, a.reduced_modes, a));
    }
    const double triad_after = TriadGbPerS(a.triad_mb);
    // The machine's bandwidth: the better of the two triads (both are disturbed by others).
    const double bandwidth = std::max(triad, triad_after);
    std::string out;
    for (const Case& c : cases) out += (out.empty() ? "" : ",\n  ") + CaseJson(c, bandwidth);
    std::printf(
        "{\"triad\": {\"array_mb\": %.1f, \"gb_per_s_before\": %.3f, \"gb_per_s_after\": %.3f, "
        "\"gb_per_s\": %.3f}, \"rate_hz\": %g, \"pairs\": %d,\n \"cases\": [\n  %s]}\n",
        a.triad_mb, triad, triad_after, bandwidth, a.rate_hz, a.pairs, out.c_str());
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "plant_step_bench: %s\n", e.what());
    return 2;
  }
}
