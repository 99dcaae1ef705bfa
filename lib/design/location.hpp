#pragma once

#include <string>
#include <vector>

#include "modal/modal_analysis.hpp"

namespace dofc::design {

/// Criteria for placing n collocated S/A pairs.
enum class Criterion {
  /// Thesis Ch. 3, Steps 1-2: the n stations with the largest row minima min_j |Phi_ij|.
  kThesis,
  /// Maximise sigma_min(Theta_I), the smallest singular value of the stations' rows of the first
  /// n modes: ||C1||_2 <= max(Lambda*) / sigma_min^2, so this keeps the gains small and Theta_I
  /// well conditioned. Pivoted QR of Phi_I^T, then single-station exchanges.
  kConditioning,
};

const char* CriterionName(Criterion criterion);

/// Row minima phi_i = min_j |Phi_ij| over the basis' modes (all N for a complete basis).
Eigen::VectorXd RowMinima(const modal::ModalBasis& basis);

/// Controllability = observability measures c_j = ||b_j|| (eq. 3.26): the norm of mode j's
/// column of S Phi, for every mode of the basis.
Eigen::VectorXd Controllability(const modal::ModalBasis& basis, const std::vector<int>& stations);

/// Performance index J = sum of the stations' row minima (eq. 3.38).
double LocationIndex(const Eigen::VectorXd& row_minima, const std::vector<int>& stations);

/// Row minima closer than this times the largest are tied (thesis criterion).
inline constexpr double kThesisTieTolerance = 1e-9;

/// One place in the thesis criterion's ranking.
struct RankedStation {
  int station = 0;       ///< 1-based DOF index.
  double row_min = 0.0;  ///< min_j |Phi_ij|.
  int tie_group = 0;     ///< Stations with the same group have tied row minima (0, 1, ...).
};

/// The thesis criterion's ranking of every station: row minima descending; stations whose row
/// minima are within kThesisTieTolerance x the largest of the first of their group are tied and
/// ranked by station number, lower first. PlaceStations(kThesis) takes the first n of it, so the
/// ranking and the choice are one algorithm.
std::vector<RankedStation> ThesisRanking(const Eigen::VectorXd& row_minima);

/// Chooses `n` stations (1-based, ascending) by `criterion`. Ties in the thesis criterion
/// (ThesisRanking) go to the lower station number.
/// Preconditions: 1 <= n <= N, basis.count() >= n.
std::vector<int> PlaceStations(const modal::ModalBasis& basis, Eigen::Index n,
                               Criterion criterion);

/// One candidate placement and what it implies.
struct PlacementScore {
  Criterion criterion;
  std::vector<int> stations;
  double location_index = 0.0;  ///< J.
  double sigma_min = 0.0;       ///< of Theta_I.
  double condition = 0.0;       ///< of Theta_I.
};
PlacementScore ScorePlacement(const modal::ModalBasis& basis, const Eigen::VectorXd& row_minima,
                              Criterion criterion, const std::vector<int>& stations);

}  // namespace dofc::design
