#pragma once

#include <dds/dds.h>

#include <cstdint>
#include <functional>
#include <utility>
#include <vector>

namespace dofc::transport {

/// One writer per key (a station, a node name): the first writer a key is seen from is pinned,
/// and samples of that key from any other writer are refused while the pinned one is alive. The
/// pinned writer counts as gone, and the next writer is pinned instead (a restarted node), when
/// the reader no longer matches it (`still_matched` returns false), when it has not had a sample
/// admitted for more than `stale_after` ticks (the receiver's steps; e.g. max_age: a writer
/// silent that long was dead or its data too old to use anyway; < 0: never), or after Release
/// (e.g. its liveliness was lost). An intruder can therefore only take over the key of a node
/// that is dead or silent; with DDS Security the identity (partition permissions) closes that
/// gap.
///
/// Writers are DDS publication handles (dds_sample_info_t::publication_handle). Keys are
/// compared with ==; a handful per reader, so a vector. Not thread-safe; Admit never throws
/// except std::bad_alloc on the first sight of a key (no allocation afterwards).
template <class Key>
class WriterPins {
 public:
  /// @param still_matched whether a pinned writer is still matched by the reader; called only
  ///   when a sample comes from another writer than the pinned one. Empty: always matched.
  /// @param stale_after ticks of silence after which the pinned writer counts as gone (< 0:
  ///   never).
  explicit WriterPins(std::function<bool(dds_instance_handle_t)> still_matched = {},
                      int64_t stale_after = -1)
      : still_matched_(std::move(still_matched)), stale_after_(stale_after) {}

  /// Whether a sample of `key` from `writer` at tick `now` is admitted; pins `writer` if `key`
  /// has none, or if its pinned writer is gone.
  bool Admit(const Key& key, dds_instance_handle_t writer, int64_t now = 0) {
    for (Pin& p : pins_) {
      if (!(p.key == key)) continue;
      if (p.writer != writer) {
        const bool stale = stale_after_ >= 0 && now - p.last > stale_after_;
        if (!stale && (!still_matched_ || still_matched_(p.writer))) return false;
        p.writer = writer;  // the pinned writer is gone: a restarted node
      }
      p.last = now;
      return true;
    }
    pins_.push_back({key, writer, now});
    return true;
  }

  /// Forgets the pin of `key`: its next writer is pinned.
  void Release(const Key& key) {
    for (auto it = pins_.begin(); it != pins_.end(); ++it) {
      if (it->key == key) {
        pins_.erase(it);
        return;
      }
    }
  }

  /// The writer pinned for `key`, or 0.
  dds_instance_handle_t Pinned(const Key& key) const {
    for (const Pin& p : pins_) {
      if (p.key == key) return p.writer;
    }
    return 0;
  }

 private:
  struct Pin {
    Key key;
    dds_instance_handle_t writer;
    int64_t last;  // tick of the last admitted sample
  };
  std::function<bool(dds_instance_handle_t)> still_matched_;
  int64_t stale_after_;
  std::vector<Pin> pins_;
};

}  // namespace dofc::transport
