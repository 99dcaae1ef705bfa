#include "model/structure.hpp"

namespace dofc::model {

double DampingModel::RatioOfMode(Eigen::Index mode) const {
  if (kind != Kind::kModal || ratios.empty()) return 0.0;
  const auto last = static_cast<Eigen::Index>(ratios.size()) - 1;
  return ratios[static_cast<size_t>(mode < last ? mode : last)];
}

}  // namespace dofc::model
