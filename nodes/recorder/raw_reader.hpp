#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <dds/dds.h>

#include "transport/participant.hpp"
#include "transport/qos.hpp"

struct ddsi_serdata;

namespace dofc::recorder {

/// A data reader that hands out samples in their serialized form (Cyclone serdata, taken with
/// dds_takecdr), for a recorder that stores the exact wire bytes and decodes only what it must.
/// Owns its topic and reader; must not outlive the Participant. Not for concurrent Take calls.
class RawReader {
 public:
  /// `topic_qos` must be the one every other entity of this participant uses for the topic
  /// (Cyclone refuses a second topic entity with other QoS: INCONSISTENT_POLICY); `reader_qos`
  /// is the reader's own.
  /// @throws TransportError naming dds_create_topic / dds_create_reader and the topic.
  RawReader(transport::Participant& participant, std::string topic_name,
            const dds_topic_descriptor_t* descriptor, const transport::Qos& topic_qos,
            const transport::Qos& reader_qos);
  ~RawReader();
  RawReader(const RawReader&) = delete;
  RawReader& operator=(const RawReader&) = delete;

  /// One taken sample: its serdata reference (owned by the RawReader until the next Take) and
  /// its info (valid_data, source_timestamp [ns, writer's CLOCK_REALTIME], publication_handle).
  struct Taken {
    ddsi_serdata* data = nullptr;
    dds_sample_info_t info{};
  };
  /// Takes up to `max` samples (valid or not) without blocking into `out` (replaced), releasing
  /// the references of the previous call first. Returns the count, or the negative Cyclone
  /// return code of dds_takecdr (and `out` empty). Never throws except std::bad_alloc.
  dds_return_t Take(std::vector<Taken>& out, uint32_t max);

  /// Size of the serialized form of `d` including the 4-byte encapsulation header [bytes].
  static uint32_t SerializedSize(const ddsi_serdata* d);
  /// Appends the serialized form (encapsulation header + CDR body, exactly as on the wire) to
  /// `out` (ddsi_serdata_to_ser).
  static void AppendSerialized(const ddsi_serdata* d, std::vector<uint8_t>& out);
  /// Deserializes into `sample`, a zeroed instance of the topic's C type (sequences allocated by
  /// Cyclone: free with dds_sample_free(…, DDS_FREE_CONTENTS)). Returns false on failure.
  static bool ToSample(const ddsi_serdata* d, void* sample);

  /// Writers matched now. @throws TransportError.
  uint32_t Matched() const;
  /// Total writers found with incompatible QoS. @throws TransportError.
  uint32_t IncompatibleQos() const;
  /// Samples DDS lost for this reader (dds_get_sample_lost_status total_count). @throws.
  uint32_t SampleLostTotal() const;
  /// Samples rejected for lack of resources (total_count). @throws TransportError.
  uint32_t SampleRejectedTotal() const;

  dds_entity_t handle() const { return reader_; }
  const std::string& topic_name() const { return name_; }

 private:
  void Release() noexcept;

  std::string name_;
  dds_entity_t topic_ = 0;
  dds_entity_t reader_ = 0;
  std::vector<ddsi_serdata*> held_;
  std::vector<ddsi_serdata*> buf_;
  std::vector<dds_sample_info_t> infos_;
};

}  // namespace dofc::recorder
