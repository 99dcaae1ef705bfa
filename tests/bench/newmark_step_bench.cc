// Ad-hoc timing of NewmarkPlant::Step on uniform fixed-fixed chains (not a test; not in any
// CMakeLists). Build against a built tree B (one command line):
//   g++ -std=c++20 -O2 -DNDEBUG -DFMT_SHARED -I lib -isystem /usr/include/eigen3
//     tests/bench/newmark_step_bench.cc B/lib/sim/libdofc_sim.a B/lib/modal/libdofc_modal.a
//     B/lib/model/libdofc_model.a -lcholmod -lsuitesparseconfig -lfmt -o newmark_step_bench
// Usage: newmark_step_bench [cubic_ratio] [N ...]   (default: linear, N = 1e4 1e5 1e6)
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <vector>

#include "model/chain.hpp"
#include "sim/newmark_plant.hpp"

namespace {

using Clock = std::chrono::steady_clock;

double Seconds(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double>(b - a).count();
}

}  // namespace

int main(int argc, char** argv) {
  double cubic = argc > 1 ? std::atof(argv[1]) : 0.0;
  std::vector<long> sizes;
  for (int i = 2; i < argc; ++i) sizes.push_back(std::atol(argv[i]));
  if (sizes.empty()) sizes = {10000, 100000, 1000000};
  std::printf("%9s %10s %11s %11s %11s %11s %10s %9s\n", "N", "build_s", "step_us_med",
              "step_us_min", "nnz(L)", "L_MB_2pass", "L_GB/s", "newton_it");
  for (long n : sizes) {
    const dofc::model::Structure s =
        dofc::model::MakeChain({n, {1.0}, {10.0}, dofc::model::ChainSpec::Boundary::kFixedFixed});
    dofc::sim::NewmarkOptions o;
    o.cubic_ratio = cubic;
    const auto t0 = Clock::now();
    dofc::sim::NewmarkPlant p(s, {2, static_cast<int>(n / 2), static_cast<int>(n - 1)}, o, 0.01);
    const auto t1 = Clock::now();
    Eigen::VectorXd y0(n), v0 = Eigen::VectorXd::Zero(n);
    for (long i = 0; i < n; ++i) y0(i) = 0.5 * std::sin(3.0e-3 * static_cast<double>(i));
    p.Reset(y0, v0);
    Eigen::VectorXd rate(3), disp(3), u(3);
    const int steps = n >= 1000000 ? 100 : 500;
    std::vector<double> times;
    long iterations = 0;
    for (int k = 0; k < steps + 10; ++k) {
      p.Outputs(rate, disp);
      u = -0.5 * rate;
      const auto a = Clock::now();
      const dofc::sim::StepStatus st = p.Step(u);
      const auto b = Clock::now();
      if (k >= 10) {
        times.push_back(Seconds(a, b));
        iterations += st.iterations;
      }
    }
    std::sort(times.begin(), times.end());
    const double median = times[times.size() / 2];
    const double lnz = p.factor_nonzeros();
    const double bytes = lnz * 8.0 * 2.0;  // Values of L read once forward, once backward.
    std::printf("%9ld %10.3f %11.1f %11.1f %11.0f %11.2f %10.2f %9.2f\n", n, Seconds(t0, t1),
                median * 1e6, times.front() * 1e6, lnz, bytes / 1e6, bytes / median / 1e9,
                static_cast<double>(iterations) / static_cast<double>(steps));
  }
  return 0;
}
