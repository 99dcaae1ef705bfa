#include "model/chain.hpp"

#include <fmt/format.h>

#include <cmath>
#include <numbers>

#include "model/input_error.hpp"
#include "model/memory_budget.hpp"

namespace dofc::model {
namespace {

// Expands a one-value-for-all list to `count` values, or checks that it has `count`.
std::vector<double> Expand(const std::vector<double>& values, Eigen::Index count,
                           const char* what, const std::string& expected) {
  if (values.size() != 1 && static_cast<Eigen::Index>(values.size()) != count) {
    throw InputError(fmt::format("Chain: got {} {}, expected 1 or {} ({})", values.size(), what,
                                 count, expected));
  }
  // A single value stands for all of them, so it is checked like a list.
  for (size_t i = 0; i < values.size(); ++i) {
    if (!std::isfinite(values[i]) || values[i] <= 0.0) {
      throw InputError(fmt::format("Chain: {}[{}] = {} must be positive and finite", what, i + 1,
                                   values[i]));
    }
  }
  if (values.size() == 1) return std::vector<double>(static_cast<size_t>(count), values[0]);
  return values;
}

}  // namespace

const char* BoundaryName(ChainSpec::Boundary boundary) {
  switch (boundary) {
    case ChainSpec::Boundary::kFixedFixed:
      return "FIXED_FIXED";
    case ChainSpec::Boundary::kFixedFree:
      return "FIXED_FREE";
    case ChainSpec::Boundary::kFreeFree:
      return "FREE_FREE";
  }
  return "?";
}

Eigen::Index SpringCount(Eigen::Index dof, ChainSpec::Boundary boundary) {
  switch (boundary) {
    case ChainSpec::Boundary::kFixedFixed:
      return dof + 1;
    case ChainSpec::Boundary::kFixedFree:
      return dof;
    case ChainSpec::Boundary::kFreeFree:
      return dof - 1;
  }
  return 0;
}

Structure MakeChain(const ChainSpec& spec) {
  Eigen::Index n = spec.dof;
  if (n == 0 && spec.masses.size() > 1) n = static_cast<Eigen::Index>(spec.masses.size());
  if (n < 1) {
    throw InputError(fmt::format(
        "Chain: got {} masses and dof {}, expected dof >= 1 or a list of every mass",
        spec.masses.size(), spec.dof));
  }
  if (spec.masses.empty() || spec.springs.empty()) {
    throw InputError("Chain: masses and springs are required (one value for all, or a list)");
  }
  if (spec.boundary == ChainSpec::Boundary::kFreeFree && n < 2) {
    throw InputError("Chain: a FREE_FREE chain needs at least 2 masses, got 1");
  }
  // M has N entries, K 3N - 2: refuse a chain that cannot fit before the lists are expanded.
  CheckModelFitsMemory(n, 4 * n, "Chain");
  const std::vector<double> m = Expand(spec.masses, n, "masses", fmt::format("dof {}", n));
  const Eigen::Index springs = SpringCount(n, spec.boundary);
  const std::vector<double> k =
      Expand(spec.springs, springs, "springs",
             fmt::format("{} masses {}", n, BoundaryName(spec.boundary)));

  // Spring s joins mass (s - 1) and mass s in 0-based indices for FIXED_*; mass s and s + 1
  // for FREE_FREE. A missing index is the ground.
  const Eigen::Index offset = spec.boundary == ChainSpec::Boundary::kFreeFree ? 0 : -1;
  std::vector<Eigen::Triplet<double, int>> kt;
  kt.reserve(static_cast<size_t>(3 * n));
  for (Eigen::Index s = 0; s < springs; ++s) {
    const Eigen::Index a = s + offset;
    const Eigen::Index b = a + 1;
    const double ks = k[static_cast<size_t>(s)];
    const bool has_a = a >= 0;
    const bool has_b = b < n;
    if (has_a) kt.emplace_back(static_cast<int>(a), static_cast<int>(a), ks);
    if (has_b) kt.emplace_back(static_cast<int>(b), static_cast<int>(b), ks);
    if (has_a && has_b) {
      kt.emplace_back(static_cast<int>(a), static_cast<int>(b), -ks);
      kt.emplace_back(static_cast<int>(b), static_cast<int>(a), -ks);
    }
  }
  Structure out;
  out.name = fmt::format("chain-{}-{}", n, BoundaryName(spec.boundary));
  out.source = fmt::format("chain generator ({} masses, {})", n, BoundaryName(spec.boundary));
  out.stiffness.resize(n, n);
  out.stiffness.setFromTriplets(kt.begin(), kt.end());
  out.mass.resize(n, n);
  out.mass.reserve(Eigen::VectorXi::Constant(n, 1));
  for (Eigen::Index i = 0; i < n; ++i) {
    out.mass.insert(i, i) = m[static_cast<size_t>(i)];
  }
  out.mass.makeCompressed();
  return out;
}

Eigen::VectorXd UniformChainFrequencies(Eigen::Index dof, double mass, double spring,
                                        ChainSpec::Boundary boundary, Eigen::Index count) {
  const double n = static_cast<double>(dof);
  const double scale = 2.0 * std::sqrt(spring / mass);
  Eigen::VectorXd w(count);
  for (Eigen::Index j = 1; j <= count; ++j) {
    const double jd = static_cast<double>(j);
    double angle = 0.0;
    switch (boundary) {
      case ChainSpec::Boundary::kFixedFixed:
        angle = jd * std::numbers::pi / (2.0 * (n + 1.0));
        break;
      case ChainSpec::Boundary::kFixedFree:
        angle = (2.0 * jd - 1.0) * std::numbers::pi / (2.0 * (2.0 * n + 1.0));
        break;
      case ChainSpec::Boundary::kFreeFree:
        angle = (jd - 1.0) * std::numbers::pi / (2.0 * n);
        break;
    }
    w(j - 1) = scale * std::sin(angle);
  }
  return w;
}

}  // namespace dofc::model
