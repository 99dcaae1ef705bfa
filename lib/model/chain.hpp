#pragma once

#include <vector>

#include "model/structure.hpp"

namespace dofc::model {

/// Lumped-mass chain (shear beam): N masses in a line, neighbours joined by springs.
struct ChainSpec {
  enum class Boundary {
    kFixedFixed,  ///< Both ends tied to ground (simply supported, thesis Ex. 2.1): N + 1 springs.
    kFixedFree,   ///< Cantilever, ground before mass 1 (thesis Ex. 3.2): N springs.
    kFreeFree,    ///< Unsupported, one rigid-body mode (thesis Ex. 2.3): N - 1 springs.
  };
  /// Number of masses N (>= 1). May be 0 when `masses` lists every mass.
  Eigen::Index dof = 0;
  /// Masses [kg]: one value for all, or exactly N values.
  std::vector<double> masses;
  /// Spring constants [N/m], ordered from the first end: one value for all, or exactly as many
  /// as the boundary needs (N + 1, N or N - 1).
  std::vector<double> springs;
  Boundary boundary = Boundary::kFixedFixed;
};

/// Number of springs a chain of `dof` masses has with `boundary`.
Eigen::Index SpringCount(Eigen::Index dof, ChainSpec::Boundary boundary);

/// Builds M (diagonal) and K (tridiagonal) of the chain; no damping.
/// @throws InputError when the counts disagree ("Chain: got 3 springs, expected 11 for 10 masses
///   FIXED_FIXED") or a mass/spring is not positive and finite.
Structure MakeChain(const ChainSpec& spec);

/// Natural frequencies [rad/s], ascending, of a *uniform* chain (all masses m, all springs k)
/// in closed form: FIXED_FIXED 2 sqrt(k/m) sin(j pi / (2(N+1))), FIXED_FREE
/// 2 sqrt(k/m) sin((2j-1) pi / (2(2N+1))), FREE_FREE 2 sqrt(k/m) sin((j-1) pi / (2N)),
/// j = 1..count. Used to check the numerical modal analysis independently.
Eigen::VectorXd UniformChainFrequencies(Eigen::Index dof, double mass, double spring,
                                        ChainSpec::Boundary boundary, Eigen::Index count);

/// Name of a boundary as written in scenarios ("FIXED_FIXED", ...).
const char* BoundaryName(ChainSpec::Boundary boundary);

}  // namespace dofc::model
