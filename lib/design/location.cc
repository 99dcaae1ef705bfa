#include "design/location.hpp"

#include <Eigen/QR>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <numeric>

#include "design/gain_synthesis.hpp"

namespace dofc::design {

const char* CriterionName(Criterion criterion) {
  return criterion == Criterion::kThesis ? "thesis" : "conditioning";
}

Eigen::VectorXd RowMinima(const modal::ModalBasis& basis) {
  return basis.phi.cwiseAbs().rowwise().minCoeff();
}

Eigen::VectorXd Controllability(const modal::ModalBasis& basis, const std::vector<int>& stations) {
  return StationRows(basis, stations).colwise().norm().transpose();
}

double LocationIndex(const Eigen::VectorXd& row_minima, const std::vector<int>& stations) {
  double j = 0.0;
  for (int s : stations) j += row_minima(s - 1);
  return j;
}

std::vector<RankedStation> ThesisRanking(const Eigen::VectorXd& rm) {
  std::vector<int> order(static_cast<size_t>(rm.size()));
  std::iota(order.begin(), order.end(), 1);
  // A strict order first (value descending, then station), then tie groups along it: a group
  // holds the stations within the tolerance of its first (largest) value, by station number.
  std::sort(order.begin(), order.end(), [&](int a, int b) {
    const double da = rm(a - 1);
    const double db = rm(b - 1);
    return da != db ? da > db : a < b;
  });
  const double tie = kThesisTieTolerance * std::max(rm.size() > 0 ? rm.maxCoeff() : 0.0, 1e-300);
  std::vector<RankedStation> out;
  out.reserve(order.size());
  size_t start = 0;
  int group = 0;
  while (start < order.size()) {
    const double lead = rm(order[start] - 1);
    size_t end = start;
    while (end < order.size() && lead - rm(order[end] - 1) <= tie) ++end;
    std::sort(order.begin() + static_cast<long>(start), order.begin() + static_cast<long>(end));
    for (size_t i = start; i < end; ++i) out.push_back({order[i], rm(order[i] - 1), group});
    ++group;
    start = end;
  }
  return out;
}

namespace {

std::vector<int> ThesisPlacement(const modal::ModalBasis& basis, Eigen::Index n) {
  const std::vector<RankedStation> ranking = ThesisRanking(RowMinima(basis));
  std::vector<int> chosen;
  for (Eigen::Index i = 0; i < n; ++i) chosen.push_back(ranking[static_cast<size_t>(i)].station);
  std::sort(chosen.begin(), chosen.end());
  return chosen;
}

// sigma_min of Theta_I (the stations' rows of the first n modes), built n x n directly: the
// exchange loop below calls this thousands of times, and StationRows copies every mode.
double SigmaMin(const modal::ModalBasis& basis, const std::vector<int>& stations) {
  const auto n = static_cast<Eigen::Index>(stations.size());
  Eigen::MatrixXd theta_i(n, n);
  for (Eigen::Index i = 0; i < n; ++i) {
    theta_i.row(i) = basis.phi.row(stations[static_cast<size_t>(i)] - 1).head(n);
  }
  return ConditionOf(theta_i).sigma_min;
}

// Relative margin below the exchange threshold under which the bound of ConditioningPlacement
// skips a candidate's SVD.
constexpr double kBoundMargin = 1e-6;

std::vector<int> ConditioningPlacement(const modal::ModalBasis& basis, Eigen::Index n) {
  const Eigen::MatrixXd phi_i = basis.phi.leftCols(n);  // N x n
  // Column-pivoted QR of Phi_I^T picks n well-separated rows (the QR-DEIM choice).
  Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(phi_i.transpose());
  const auto& perm = qr.colsPermutation().indices();
  std::vector<int> chosen;
  for (Eigen::Index i = 0; i < n; ++i) chosen.push_back(perm(i) + 1);
  // Candidates for exchanges: the stations with the largest row norms over the first n modes.
  const Eigen::VectorXd norms = phi_i.rowwise().norm();
  std::vector<int> candidates(static_cast<size_t>(norms.size()));
  std::iota(candidates.begin(), candidates.end(), 1);
  const size_t keep = std::min<size_t>(candidates.size(), 400);
  std::partial_sort(candidates.begin(), candidates.begin() + static_cast<long>(keep),
                    candidates.end(), [&](int a, int b) { return norms(a - 1) > norms(b - 1); });
  candidates.resize(keep);
  double best = SigmaMin(basis, chosen);
  for (int pass = 0; pass < 20; ++pass) {
    bool improved = false;
    for (size_t slot = 0; slot < chosen.size(); ++slot) {
      // The other stations' rows (the slot's row zeroed), Z, and the right singular vector x of
      // its smallest singular value: any trial T (Z with candidate row r in the slot) has
      // sigma_min(T) <= |T x| / |x| = sqrt(|Z x|^2 + (r . x)^2) / |x|, for any x. A candidate
      // whose bound stays below the improvement threshold (with a margin of 1e-6 for the
      // rounding of the full SVD below) cannot be taken; the others are decided as before.
      Eigen::MatrixXd z(n, n);
      for (Eigen::Index i = 0; i < n; ++i) {
        z.row(i) = basis.phi.row(chosen[static_cast<size_t>(i)] - 1).head(n);
      }
      z.row(static_cast<Eigen::Index>(slot)).setZero();
      const Eigen::JacobiSVD<Eigen::MatrixXd> zsvd(z, Eigen::ComputeFullV);
      const Eigen::MatrixXd& v = zsvd.matrixV();
      const Eigen::VectorXd x = v.col(n - 1);
      const double zx2 = (z * x).squaredNorm();
      const double x2 = x.squaredNorm();
      // The Gram matrix of a trial is Z^T Z + r r^T = V (diag(d) + c c^T) V^T with d_i = s_i^2
      // (Z's singular values) and c = V^T r: its smallest eigenvalue lies in [d_n, d_n-1] and
      // is below beta exactly when beta >= d_n-1, or beta in (d_n, d_n-1) and the secular
      // function 1 + sum_i c_i^2 / (d_i - beta) is positive there (it increases from -inf to
      // +inf on that interval). One evaluation, n divisions, instead of a trial's SVD. Used
      // only while rounding in d (about eps d_1) is far below the margin.
      Eigen::VectorXd d = zsvd.singularValues().cwiseAbs2(), cv(n);
      for (int c : candidates) {
        if (std::find(chosen.begin(), chosen.end(), c) != chosen.end()) continue;
        const double threshold = best * (1.0 + 1e-12) * (1.0 - kBoundMargin);
        const double rx = basis.phi.row(c - 1).head(n).dot(x);
        if (std::sqrt((zx2 + rx * rx) / x2) < threshold) continue;
        const double beta = threshold * threshold;
        if (n >= 2 && beta > 1e-10 * d(0) && beta > d(n - 1)) {
          if (beta >= d(n - 2)) continue;
          cv.noalias() = v.transpose() * basis.phi.row(c - 1).head(n).transpose();
          double f = 1.0;
          for (Eigen::Index i = 0; i < n; ++i) f += cv(i) * cv(i) / (d(i) - beta);
          if (f > 0.0) continue;
        }
        std::vector<int> trial = chosen;
        trial[slot] = c;
        const double s = SigmaMin(basis, trial);
        if (s > best * (1.0 + 1e-12)) {
          best = s;
          chosen = trial;
          improved = true;
        }
      }
    }
    if (!improved) break;
  }
  std::sort(chosen.begin(), chosen.end());
  return chosen;
}

}  // namespace

std::vector<int> PlaceStations(const modal::ModalBasis& basis, Eigen::Index n,
                               Criterion criterion) {
  return criterion == Criterion::kThesis ? ThesisPlacement(basis, n)
                                         : ConditioningPlacement(basis, n);
}

PlacementScore ScorePlacement(const modal::ModalBasis& basis, const Eigen::VectorXd& row_minima,
                              Criterion criterion, const std::vector<int>& stations) {
  PlacementScore p;
  p.criterion = criterion;
  p.stations = stations;
  p.location_index = LocationIndex(row_minima, stations);
  const auto n = static_cast<Eigen::Index>(stations.size());
  const ThetaConditioning c = ConditionOf(StationRows(basis, stations).leftCols(n));
  p.sigma_min = c.sigma_min;
  p.condition = c.condition();
  return p;
}

}  // namespace dofc::design
