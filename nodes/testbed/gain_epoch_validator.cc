#include "testbed/gain_epoch_validator.hpp"

#include <algorithm>
#include <cmath>

namespace dofc::nodes {

using transport::RefusalReason;

GainEpochValidator::GainEpochValidator(uint32_t station,
                                       std::function<bool(dds_instance_handle_t)> still_matched)
    : station_(station), pins_(std::move(still_matched)) {}

bool GainEpochValidator::SymmetricPsd(const Eigen::MatrixXd& c) {
  if (c.size() == 0) return true;
  if (!c.allFinite()) return false;
  const double scale = c.cwiseAbs().maxCoeff();
  const double tol = kRelativeTolerance * scale;
  if ((c - c.transpose()).cwiseAbs().maxCoeff() > tol) return false;
  const Eigen::MatrixXd sym = 0.5 * (c + c.transpose());
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(sym, Eigen::EigenvaluesOnly);
  if (eig.info() != Eigen::Success) return false;
  return eig.eigenvalues().minCoeff() >= -tol;
}

RefusalReason GainEpochValidator::Offer(const dofc_wire_GainRow& g, dds_instance_handle_t writer,
                                        int64_t k, uint32_t in_force) {
  const uint32_t n = g.stations._length;
  if (g.rate_gain._length != n || g.displacement_gain._length != n) {
    return RefusalReason::kBadLength;
  }
  Row r;
  r.epoch = g.epoch;
  r.activation_step = g.activation_step;
  r.stations.assign(g.stations._buffer, g.stations._buffer + n);
  r.rate.assign(g.rate_gain._buffer, g.rate_gain._buffer + n);
  r.disp.assign(g.displacement_gain._buffer, g.displacement_gain._buffer + n);
  std::vector<uint32_t> sorted = r.stations;
  std::sort(sorted.begin(), sorted.end());
  if (std::adjacent_find(sorted.begin(), sorted.end()) != sorted.end() ||
      (n > 0 && !std::binary_search(sorted.begin(), sorted.end(), g.station))) {
    return RefusalReason::kBadLength;
  }
  for (uint32_t i = 0; i < n; ++i) {
    if (!std::isfinite(r.rate[i]) || !std::isfinite(r.disp[i])) return RefusalReason::kNotFinite;
  }
  for (uint32_t i = 0; i < n; ++i) {
    if (std::abs(r.rate[i]) > bound_ || std::abs(r.disp[i]) > bound_) {
      return RefusalReason::kGainOutOfBound;
    }
  }
  if (g.epoch < in_force) return RefusalReason::kEpochNotNewer;
  if (g.activation_step < 0 ||
      g.activation_step > std::max<int64_t>(k, 0) + kMaxActivationLeadSteps) {
    return RefusalReason::kActivationImplausible;
  }
  if (!pins_.Admit(0, writer)) return RefusalReason::kSecondWriter;
  if (refused_.count(g.epoch)) return RefusalReason::kNotSymmetricPsd;
  // A late row of an epoch already taken (in force or pending): nothing left to decide.
  if (g.epoch <= std::max(in_force, taken_)) return RefusalReason::kAccepted;
  auto [it, fresh] = epochs_.try_emplace(g.epoch);
  Epoch& e = it->second;
  if (fresh) e.activation_step = r.activation_step;
  if (e.activation_step != r.activation_step) return RefusalReason::kInconsistentEpoch;
  if (n > 0) {
    if (e.stations.empty()) {
      e.stations = r.stations;
    } else if (e.stations != r.stations) {
      return RefusalReason::kInconsistentEpoch;
    }
  }
  e.rows[g.station] = std::move(r);
  return CheckComplete(g.epoch, e);
}

RefusalReason GainEpochValidator::CheckComplete(uint32_t epoch, Epoch& e) {
  const auto own = e.rows.find(station_);
  if (own == e.rows.end() || e.checked) return RefusalReason::kAccepted;
  // The own row empty: not part of the epoch; nothing of it enters this pair's command.
  if (!own->second.stations.empty()) {
    for (uint32_t s : e.stations) {
      if (e.rows.find(s) == e.rows.end()) return RefusalReason::kAccepted;  // not complete
    }
    const auto m = static_cast<Eigen::Index>(e.stations.size());
    Eigen::MatrixXd c1(m, m), c2(m, m);
    for (Eigen::Index i = 0; i < m; ++i) {
      const Row& r = e.rows.at(e.stations[static_cast<size_t>(i)]);
      for (Eigen::Index j = 0; j < m; ++j) {
        c1(i, j) = r.rate[static_cast<size_t>(j)];
        c2(i, j) = r.disp[static_cast<size_t>(j)];
      }
    }
    if (!SymmetricPsd(c1) || !SymmetricPsd(c2)) {
      refused_.insert(epoch);
      epochs_.erase(epoch);
      return RefusalReason::kNotSymmetricPsd;
    }
  }
  e.checked = true;
  return RefusalReason::kAccepted;
}

std::optional<GainEpochValidator::Row> GainEpochValidator::TakeReady(uint32_t in_force) {
  std::optional<Row> ready;
  double largest = 0.0;  // over every row of the epoch: its C1 and C2
  for (auto it = epochs_.rbegin(); it != epochs_.rend(); ++it) {
    if (it->first <= in_force) break;
    if (!it->second.checked) continue;
    ready = it->second.rows.at(station_);
    ready->epoch_stations = it->second.stations;
    for (const auto& [s, r] : it->second.rows) {
      for (double v : r.rate) largest = std::max(largest, std::abs(v));
      for (double v : r.disp) largest = std::max(largest, std::abs(v));
    }
    break;
  }
  if (!ready) return ready;
  epochs_.erase(epochs_.begin(), epochs_.upper_bound(ready->epoch));
  taken_ = ready->epoch;
  if (!first_taken_) {
    first_taken_ = true;
    if (largest > 0.0) bound_ = std::min(kMaxGain, kMaxGainGrowth * largest);
  }
  return ready;
}

}  // namespace dofc::nodes
