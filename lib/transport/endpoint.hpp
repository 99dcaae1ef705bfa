#pragma once

#include <dds/dds.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cstdint>
#include <string>
#include <thread>
#include <type_traits>
#include <utility>
#include <vector>

#include "transport/participant.hpp"
#include "transport/qos.hpp"
#include "transport/sample.hpp"
#include "transport/topics.hpp"

namespace dofc::transport {

namespace detail {

// Non-template halves of Writer/Reader (endpoint.cc). All throw TransportError naming the call.
dds_entity_t CreateTopic(const Participant& participant, const std::string& name,
                         const dds_topic_descriptor_t* descriptor, const Qos& qos);
// In `partition` if not empty, else the run's partition, except for the per-station topics
// (command, measurement): their writers go to AnyStationPartition and their readers to
// StationPartitionPattern (topics.hpp). A reader given `partitions` subscribes to those only.
dds_entity_t CreateWriter(Participant& participant, dds_entity_t topic, const std::string& name,
                          const Qos& qos, const std::string& partition = "");
dds_entity_t CreateReader(Participant& participant, dds_entity_t topic, const std::string& name,
                          const Qos& qos, const std::vector<std::string>& partitions = {});
// Whether `name` is published per station (StationPartition): command and measurement.
bool PerStationTopic(const std::string& name);
// Deletes the entity if it is a live handle; ignores errors (the participant may be gone).
void DeleteQuietly(dds_entity_t entity) noexcept;
uint32_t PublicationMatched(dds_entity_t writer, const std::string& name);
uint32_t SubscriptionMatched(dds_entity_t reader, const std::string& name);
uint32_t OfferedIncompatibleQos(dds_entity_t writer, const std::string& name);
uint32_t RequestedIncompatibleQos(dds_entity_t reader, const std::string& name);
dds_liveliness_changed_status_t LivelinessChanged(dds_entity_t reader, const std::string& name);
dds_sample_lost_status_t SampleLost(dds_entity_t reader, const std::string& name);
dds_sample_rejected_status_t SampleRejected(dds_entity_t reader, const std::string& name);

// Samples per dds_take call.
inline constexpr size_t kTakeBatch = 64;

}  // namespace detail

/// A data writer of wire type T (an idlc-generated C struct) on one topic, in the participant's
/// publisher (and so its partition). Owns its topic and writer entities; must not outlive the
/// Participant (after that, Write returns an error code and the destructor does nothing).
/// Non-copyable, movable. Not for concurrent use from several threads without external locking
/// of Write (Cyclone itself is thread-safe; the rule keeps sample order defined).
template <class T>
class Writer {
 public:
  /// @param topic_name e.g. kSensorTopic.
  /// @param descriptor the idlc descriptor of T (e.g. &dofc_wire_SensorSample_desc).
  /// @param qos used for the topic and the writer (see topics.hpp).
  /// @throws TransportError if dds_create_topic / dds_create_writer fails.
  /// @param partition publish there instead of the run's partition ("": the run's; for the
  ///   command topic AnyStationPartition).
  Writer(Participant& participant, std::string topic_name, const dds_topic_descriptor_t* descriptor,
         const Qos& qos, const std::string& partition = "")
      : Writer(participant, std::move(topic_name), descriptor, qos, qos, partition) {}
  /// As above with a topic QoS and a different writer QoS (e.g. a deeper history). The topic
  /// QoS must equal that of every other use of the topic in this participant (readers create
  /// the topic with theirs), or Cyclone refuses it with DDS_RETCODE_INCONSISTENT_POLICY.
  Writer(Participant& participant, std::string topic_name, const dds_topic_descriptor_t* descriptor,
         const Qos& topic_qos, const Qos& writer_qos, const std::string& partition)
      : name_(std::move(topic_name)) {
    topic_ = detail::CreateTopic(participant, name_, descriptor, topic_qos);
    try {
      writer_ = detail::CreateWriter(participant, topic_, name_, writer_qos, partition);
    } catch (...) {
      detail::DeleteQuietly(topic_);
      throw;
    }
  }
  /// A writer on WireTopic<T>::kName with WireTopic<T>'s writer QoS (the default QoS, with a
  /// deeper history on the cycle topics: kCycleWriterHistoryDepth).
  explicit Writer(Participant& participant) requires requires {
    WireTopic<T>::kName;
  } : Writer(participant, WireTopic<T>::kName, WireTopic<T>::descriptor(),
             WireTopic<T>::DefaultQos(), WireTopic<T>::WriterQos(), "") {
  }
  /// A writer on WireTopic<T>::kName in `partition` (e.g. StationPartition for commands).
  Writer(Participant& participant, const std::string& partition) requires requires {
    WireTopic<T>::kName;
  } : Writer(participant, WireTopic<T>::kName, WireTopic<T>::descriptor(),
             WireTopic<T>::DefaultQos(), WireTopic<T>::WriterQos(), partition) {
  }

  ~Writer() { Reset(); }
  Writer(const Writer&) = delete;
  Writer& operator=(const Writer&) = delete;
  Writer(Writer&& other) noexcept
      : name_(std::move(other.name_)),
        topic_(std::exchange(other.topic_, 0)),
        writer_(std::exchange(other.writer_, 0)) {}
  Writer& operator=(Writer&& other) noexcept {
    if (this != &other) {
      Reset();
      name_ = std::move(other.name_);
      topic_ = std::exchange(other.topic_, 0);
      writer_ = std::exchange(other.writer_, 0);
    }
    return *this;
  }

  /// Publishes one sample (source timestamp: now). Never throws: returns DDS_RETCODE_OK or the
  /// Cyclone error (e.g. DDS_RETCODE_TIMEOUT if a reliable writer was blocked longer than the
  /// QoS max_blocking_time, DDS_RETCODE_BAD_PARAMETER after the participant was deleted). The
  /// result must be looked at: a node counts its failed writes and reports them.
  [[nodiscard]] dds_return_t Write(const T& sample) noexcept { return dds_write(writer_, &sample); }

  /// Blocks until every matched reliable reader acknowledged all samples written so far, or
  /// `timeout` passes. Returns DDS_RETCODE_OK or DDS_RETCODE_TIMEOUT (or another error); never
  /// throws. Use before a clean exit so the last samples are not lost with the process.
  dds_return_t WaitForAcks(std::chrono::nanoseconds timeout) noexcept {
    return dds_wait_for_acks(writer_, static_cast<dds_duration_t>(timeout.count()));
  }

  /// Readers currently matched (same topic, type, partition, compatible QoS).
  /// @throws TransportError if the status cannot be read.
  uint32_t Matched() const { return detail::PublicationMatched(writer_, name_); }
  /// Total number of readers found on the topic with incompatible QoS (a reason why Matched()
  /// stays low). @throws TransportError.
  uint32_t IncompatibleQos() const { return detail::OfferedIncompatibleQos(writer_, name_); }

  dds_entity_t handle() const { return writer_; }
  const std::string& topic_name() const { return name_; }

 private:
  void Reset() noexcept {
    detail::DeleteQuietly(writer_);
    detail::DeleteQuietly(topic_);
    writer_ = topic_ = 0;
  }

  std::string name_;
  dds_entity_t topic_ = 0;
  dds_entity_t writer_ = 0;
};

/// A data reader of wire type T on one topic, in the participant's subscriber (and partition).
/// Ownership and lifetime as for Writer. Take is for one thread at a time per Reader.
template <class T>
class Reader {
 public:
  /// @throws TransportError if dds_create_topic / dds_create_reader fails.
  Reader(Participant& participant, std::string topic_name, const dds_topic_descriptor_t* descriptor,
         const Qos& qos)
      : Reader(participant, std::move(topic_name), descriptor, qos, qos) {}
  /// As above with a reader QoS of its own (e.g. a deeper history); the topic gets `topic_qos`,
  /// which must equal the other endpoints' of the topic in this participant.
  /// @param partitions subscribe in these partitions only (e.g. StationPartition of the
  ///   stations a pair listens to); empty: the run's (per-station topics: every station's).
  Reader(Participant& participant, std::string topic_name, const dds_topic_descriptor_t* descriptor,
         const Qos& topic_qos, const Qos& reader_qos,
         const std::vector<std::string>& partitions = {})
      : name_(std::move(topic_name)), descriptor_(descriptor) {
    topic_ = detail::CreateTopic(participant, name_, descriptor, topic_qos);
    try {
      reader_ = detail::CreateReader(participant, topic_, name_, reader_qos, partitions);
    } catch (...) {
      detail::DeleteQuietly(topic_);
      throw;
    }
  }
  /// A reader on WireTopic<T>::kName with WireTopic<T>'s default QoS for the topic and its
  /// ReaderQos(), where it has one, for the reader (else the default too).
  explicit Reader(Participant& participant) requires requires {
    WireTopic<T>::kName;
  } : Reader(participant, WireTopic<T>::kName, WireTopic<T>::descriptor(),
             WireTopic<T>::DefaultQos(), DefaultReaderQos()) {
  }

  ~Reader() { Reset(); }

 private:
  static Qos DefaultReaderQos() requires requires { WireTopic<T>::kName; }
  {
    if constexpr (requires { WireTopic<T>::ReaderQos(); }) {
      return WireTopic<T>::ReaderQos();
    } else {
      return WireTopic<T>::DefaultQos();
    }
  }

 public:
  Reader(const Reader&) = delete;
  Reader& operator=(const Reader&) = delete;
  Reader(Reader&& other) noexcept
      : name_(std::move(other.name_)),
        descriptor_(other.descriptor_),
        topic_(std::exchange(other.topic_, 0)),
        reader_(std::exchange(other.reader_, 0)),
        last_error_(other.last_error_),
        invalid_taken_(other.invalid_taken_) {}
  Reader& operator=(Reader&& other) noexcept {
    if (this != &other) {
      Reset();
      name_ = std::move(other.name_);
      descriptor_ = other.descriptor_;
      topic_ = std::exchange(other.topic_, 0);
      reader_ = std::exchange(other.reader_, 0);
      last_error_ = other.last_error_;
      invalid_taken_ = other.invalid_taken_;
    }
    return *this;
  }

  /// Takes (removes from the reader cache) up to `max` available samples without blocking and
  /// replaces the contents of `out` with the valid ones (oldest first per instance); returns
  /// out.size(). Only for flat types (no sequences), where a struct copy out of Cyclone's loan
  /// is a deep copy; use the Sample<T> overload otherwise. Never throws except std::bad_alloc
  /// (reserve `out` to avoid allocating in the cycle): on a Cyclone error it stops, keeps what
  /// it has, and records the code in last_error(). Invalid samples (instance disposed or without
  /// writers) are consumed and counted in invalid_taken().
  size_t Take(std::vector<T>& out, size_t max) requires FlatWireType<T> {
    out.clear();
    TakeLoaned(max, [&](const T& sample, const dds_sample_info_t& info) {
      if (!info.valid_data) return false;
      out.push_back(sample);
      return true;
    });
    return out.size();
  }

  /// As Take for flat types, but keeps the invalid samples too, each with its sample info:
  /// for those (instance disposed, or no live writer left: e.g. the writer's process died and
  /// its liveliness lease expired) only the key fields of the sample are valid. Replaces `out`.
  size_t TakeWithInfo(std::vector<std::pair<T, dds_sample_info_t>>& out,
                      size_t max) requires FlatWireType<T> {
    out.clear();
    TakeLoaned(max, [&](const T& sample, const dds_sample_info_t& info) {
      out.emplace_back(sample, info);
      return true;
    });
    return out.size();
  }

  /// As above for any T: each taken sample is deserialised into an owning Sample<T> (sequences
  /// allocated by Cyclone, freed by ~Sample). Replaces the contents of `out`; returns out.size().
  size_t Take(std::vector<Sample<T>>& out, size_t max) {
    out.clear();
    std::array<void*, detail::kTakeBatch> ptrs{};
    std::array<dds_sample_info_t, detail::kTakeBatch> infos;
    while (out.size() < max) {
      const size_t n = std::min(max - out.size(), detail::kTakeBatch);
      const size_t base = out.size();
      for (size_t i = 0; i < n; ++i) out.emplace_back(descriptor_);
      for (size_t i = 0; i < n; ++i) ptrs[i] = out[base + i].raw();
      // Non-null buffers: Cyclone deserialises into our zeroed samples.
      const dds_return_t rc =
          dds_take(reader_, ptrs.data(), infos.data(), n, static_cast<uint32_t>(n));
      if (rc < 0) {
        last_error_ = rc;
        while (out.size() > base) out.pop_back();
        break;
      }
      const auto got = static_cast<size_t>(rc);
      size_t kept = base;
      for (size_t i = 0; i < got; ++i) {
        if (!infos[i].valid_data) {
          ++invalid_taken_;
          continue;
        }
        if (kept != base + i) out[kept] = std::move(out[base + i]);
        out[kept].set_info(infos[i]);
        ++kept;
      }
      while (out.size() > kept) out.pop_back();  // frees the unused/invalid ones
      if (got < n) break;
    }
    return out.size();
  }

  /// Writers currently matched. @throws TransportError.
  uint32_t Matched() const { return detail::SubscriptionMatched(reader_, name_); }
  /// Total writers found with incompatible QoS. @throws TransportError.
  uint32_t IncompatibleQos() const { return detail::RequestedIncompatibleQos(reader_, name_); }
  /// Liveliness of the matched writers (alive_count, not_alive_count, and the changes since the
  /// previous call: reading resets the *_change fields). @throws TransportError.
  dds_liveliness_changed_status_t LivelinessChanged() const {
    return detail::LivelinessChanged(reader_, name_);
  }
  /// Samples DDS itself lost for this reader (total_count; total_count_change since the last
  /// call). @throws TransportError.
  dds_sample_lost_status_t SampleLost() const { return detail::SampleLost(reader_, name_); }
  /// Samples rejected for lack of resources (resource limits). @throws TransportError.
  dds_sample_rejected_status_t SampleRejected() const {
    return detail::SampleRejected(reader_, name_);
  }

  /// The last Cyclone error seen by Take (DDS_RETCODE_OK if none).
  dds_return_t last_error() const { return last_error_; }
  /// Invalid samples (dispose / no-writers notifications) consumed by Take so far.
  uint64_t invalid_taken() const { return invalid_taken_; }

  dds_entity_t handle() const { return reader_; }
  const std::string& topic_name() const { return name_; }

 private:
  // Takes up to `max` loaned samples batch by batch; `keep(sample, info)` copies what it wants
  // and returns whether it counted against `max`. Invalid samples are counted in
  // invalid_taken_; Cyclone errors end the take and go to last_error_.
  template <class Keep>
  void TakeLoaned(size_t max, Keep&& keep) requires FlatWireType<T> {
    std::array<void*, detail::kTakeBatch> ptrs{};
    std::array<dds_sample_info_t, detail::kTakeBatch> infos;
    size_t kept = 0;
    while (kept < max) {
      const size_t n = std::min(max - kept, detail::kTakeBatch);
      ptrs[0] = nullptr;  // ask Cyclone for loaned samples
      const dds_return_t rc =
          dds_take(reader_, ptrs.data(), infos.data(), n, static_cast<uint32_t>(n));
      if (rc < 0) {
        last_error_ = rc;
        break;
      }
      const auto got = static_cast<size_t>(rc);
      for (size_t i = 0; i < got; ++i) {
        if (!infos[i].valid_data) ++invalid_taken_;
        if (keep(*static_cast<const T*>(ptrs[i]), infos[i])) ++kept;
      }
      if (got > 0) {
        const dds_return_t loan = dds_return_loan(reader_, ptrs.data(), rc);
        if (loan < 0) last_error_ = loan;
      }
      if (got < n) break;
    }
  }

  void Reset() noexcept {
    detail::DeleteQuietly(reader_);
    detail::DeleteQuietly(topic_);
    reader_ = topic_ = 0;
  }

  std::string name_;
  const dds_topic_descriptor_t* descriptor_;
  dds_entity_t topic_ = 0;
  dds_entity_t reader_ = 0;
  dds_return_t last_error_ = DDS_RETCODE_OK;
  uint64_t invalid_taken_ = 0;
};

/// Polls endpoint.Matched() (Writer or Reader) until it is >= n or `deadline` passes; returns
/// whether it got there. The poll interval starts at 1 ms and backs off to 10 ms, so many
/// processes waiting for discovery at once do not steal the CPU that discovery needs.
/// @throws TransportError from Matched().
template <class Endpoint>
bool WaitForMatched(const Endpoint& endpoint, uint32_t n,
                    std::chrono::steady_clock::time_point deadline) {
  auto interval = std::chrono::milliseconds(1);
  while (endpoint.Matched() < n) {
    const auto now = std::chrono::steady_clock::now();
    if (now >= deadline) return endpoint.Matched() >= n;
    std::this_thread::sleep_for(
        std::min<std::chrono::steady_clock::duration>(interval, deadline - now));
    interval = std::min(interval * 2, std::chrono::milliseconds(10));
  }
  return true;
}

}  // namespace dofc::transport
