#include "testbed/pair_epochs.hpp"

#include <algorithm>
#include <utility>

namespace dofc::nodes {

bool PairEpochs::Offer(Row ready) {
  if (has_next_ && ready.epoch <= next_.epoch) return false;
  next_ = std::move(ready);
  has_next_ = true;
  return true;
}

void PairEpochs::Activate() {
  row_ = next_;
  has_next_ = false;
}

bool PairEpochs::ActivateAt(int64_t cycle) {
  if (!has_next_ || cycle < next_.activation_step) return false;
  Activate();
  return true;
}

std::vector<uint32_t> PairEpochs::NextEpochStations() const {
  return has_next_ ? next_.epoch_stations : std::vector<uint32_t>{};
}

bool PairEpochs::FirstRefusalOf(uint32_t epoch) {
  if (epoch == last_refused_epoch_) return false;
  last_refused_epoch_ = epoch;
  return true;
}

std::vector<uint32_t> UnheardStations(const std::vector<uint32_t>& needed,
                                      const std::optional<std::vector<int>>& listen_to) {
  std::vector<uint32_t> unheard;
  if (!listen_to) return unheard;
  for (uint32_t j : needed) {
    if (!std::binary_search(listen_to->begin(), listen_to->end(), static_cast<int>(j))) {
      unheard.push_back(j);
    }
  }
  return unheard;
}

}  // namespace dofc::nodes
