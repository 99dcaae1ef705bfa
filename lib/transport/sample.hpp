#pragma once

#include <cstring>
#include <type_traits>
#include <utility>

#include <dds/dds.h>

namespace dofc::transport {

/// An owning copy of one received sample of a wire type that may contain sequences (GainRow,
/// PlantState). Cyclone deserialises into `value()` and allocates the sequence buffers with
/// dds_alloc; the destructor frees them with dds_sample_free(…, DDS_FREE_CONTENTS). Move-only:
/// a moved-from Sample holds a zeroed value (empty sequences).
template <class T>
class Sample {
  static_assert(std::is_trivially_copyable_v<T>, "T must be an idlc-generated C struct");

 public:
  /// A zeroed value (empty sequences) of the type described by `descriptor`, which must outlive
  /// the Sample (idlc descriptors are static).
  explicit Sample(const dds_topic_descriptor_t* descriptor) noexcept : descriptor_(descriptor) {
    std::memset(&value_, 0, sizeof value_);
    std::memset(&info_, 0, sizeof info_);
  }
  ~Sample() { Free(); }

  Sample(const Sample&) = delete;
  Sample& operator=(const Sample&) = delete;
  Sample(Sample&& other) noexcept : descriptor_(other.descriptor_) {
    std::memcpy(&value_, &other.value_, sizeof value_);
    info_ = other.info_;
    std::memset(&other.value_, 0, sizeof other.value_);
  }
  Sample& operator=(Sample&& other) noexcept {
    if (this != &other) {
      Free();
      descriptor_ = other.descriptor_;
      std::memcpy(&value_, &other.value_, sizeof value_);
      info_ = other.info_;
      std::memset(&other.value_, 0, sizeof other.value_);
    }
    return *this;
  }

  const T& value() const { return value_; }
  T& value() { return value_; }
  const T& operator*() const { return value_; }
  const T* operator->() const { return &value_; }
  /// Cyclone's sample info: source_timestamp (writer's clock, ns since the epoch), instance
  /// state, publication handle.
  const dds_sample_info_t& info() const { return info_; }

  /// For the Reader: the buffer Cyclone deserialises into, and where it stores the info.
  void* raw() { return &value_; }
  void set_info(const dds_sample_info_t& info) { info_ = info; }

 private:
  void Free() noexcept {
    dds_sample_free(&value_, descriptor_, DDS_FREE_CONTENTS);
    std::memset(&value_, 0, sizeof value_);
  }

  const dds_topic_descriptor_t* descriptor_;
  T value_;
  dds_sample_info_t info_;
};

}  // namespace dofc::transport
