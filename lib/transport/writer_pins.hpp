#pragma once

#include <dds/dds.h>

#include <functional>
#include <utility>
#include <vector>

namespace dofc::transport {

/// One writer per key (a station, a node name): the first writer a key is seen from is pinned,
/// and samples of that key from any other writer are refused while the pinned one is still
/// matched. When the pinned writer is gone (its process died or left, so the reader no longer
/// matches it: `still_matched` returns false), the next writer is pinned instead, so that a
/// restarted node is accepted again. An intruder can therefore only take over the key of a node
/// that is dead; with DDS Security the identity (partition permissions) closes that gap.
///
/// Writers are DDS publication handles (dds_sample_info_t::publication_handle). Keys are
/// compared with ==; a handful per reader, so a vector. Not thread-safe; Admit never throws
/// except std::bad_alloc on the first sight of a key (no allocation afterwards).
template <class Key>
class WriterPins {
 public:
  /// @param still_matched whether a pinned writer is still matched by the reader; called only
  ///   when a sample comes from another writer than the pinned one. Empty: always matched.
  explicit WriterPins(std::function<bool(dds_instance_handle_t)> still_matched = {})
      : still_matched_(std::move(still_matched)) {}

  /// Whether a sample of `key` from `writer` is admitted; pins `writer` if `key` has none, or if
  /// its pinned writer is no longer matched.
  bool Admit(const Key& key, dds_instance_handle_t writer) {
    for (auto& [k, w] : pins_) {
      if (!(k == key)) continue;
      if (w == writer) return true;
      if (still_matched_ && !still_matched_(w)) {
        w = writer;  // the pinned writer is gone: a restarted node
        return true;
      }
      return false;
    }
    pins_.emplace_back(key, writer);
    return true;
  }

  /// The writer pinned for `key`, or 0.
  dds_instance_handle_t Pinned(const Key& key) const {
    for (const auto& [k, w] : pins_) {
      if (k == key) return w;
    }
    return 0;
  }

 private:
  std::function<bool(dds_instance_handle_t)> still_matched_;
  std::vector<std::pair<Key, dds_instance_handle_t>> pins_;
};

}  // namespace dofc::transport
