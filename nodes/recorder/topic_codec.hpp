#pragma once

#include <google/protobuf/descriptor.h>
#include <google/protobuf/message.h>

#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include <dds/dds.h>

#include "transport/participant.hpp"
#include "transport/qos.hpp"

struct ddsi_serdata;

namespace dofc::recorder {

/// What the recorder learns from one decoded sample, for completeness tracking and stopping.
struct SampleFacts {
  bool has_step = false;  ///< sensor, measurement, command, plant_state carry a loop step
  int64_t step = 0;
  uint64_t key = 0;       ///< station (keyed cycle topics and gain), 0 otherwise
  int64_t source_time_ns = 0;
  // dofc/status only:
  std::string status_name;
  int status_state = -1;  ///< dofc_wire_NodeState, -1 for other topics
  std::string status_detail;
};

/// Republishes recorded payloads of one topic on DDS (`dofc bag play`).
class Republisher {
 public:
  virtual ~Republisher() = default;
  /// Decodes a payload in `encoding` ("protobuf" or "cdr") and writes it. Returns the
  /// dds_write code. @throws std::invalid_argument if the payload does not decode.
  virtual dds_return_t Write(std::string_view encoding, const uint8_t* data, size_t size) = 0;
  /// Readers matched now.
  virtual uint32_t Matched() const = 0;
  virtual dds_return_t WaitForAcks(std::chrono::nanoseconds timeout) = 0;
};

/// One dofc DDS topic as the recorder and `dofc bag` see it: its wire type, the reader QoS the
/// recorder uses, the protobuf mirror (idl/recording.proto), and conversions between Cyclone
/// serdata, the wire struct, protobuf and CDR bytes. Implementations for the six topics of
/// idl/dofc.idl; get them with AllTopics()/FindTopic().
class TopicCodec {
 public:
  virtual ~TopicCodec() = default;
  virtual const char* topic() const = 0;
  virtual const dds_topic_descriptor_t* descriptor() const = 0;
  /// The topic QoS the nodes use (transport/topics.hpp), for the topic entity.
  virtual transport::Qos TopicQos() const = 0;
  /// Recorder reader QoS: the writers' reliability and durability (transient-local where the
  /// writers offer it, so a late recorder still gets gains and statuses), KEEP_ALL history so
  /// the recorder never drops on its own side, and for dofc/status an infinite liveliness lease
  /// (always >= the writers' offered lease, so always compatible) and ignore-local (the
  /// recorder's own status is not recorded).
  virtual transport::Qos RecorderQos() const = 0;
  /// The protobuf message type (dofc.recording.<Type>).
  virtual const google::protobuf::Descriptor* proto_descriptor() const = 0;
  /// "dofc::wire::<Type>", the omgidl schema name.
  virtual std::string idl_type_name() const = 0;

  /// Deserializes a taken serdata; fills `facts`; appends the protobuf encoding to `proto_out`
  /// if non-null. Returns false if Cyclone cannot deserialize it. Not thread-safe (one scratch
  /// message per topic): call from one thread.
  virtual bool Decode(const ddsi_serdata* d, SampleFacts& facts, std::string* proto_out) const = 0;
  /// A recorded payload as a protobuf message of proto_descriptor()'s type (export).
  /// @throws std::invalid_argument naming the topic if the bytes do not decode.
  virtual std::unique_ptr<google::protobuf::Message> ToMessage(std::string_view encoding,
                                                               const uint8_t* data,
                                                               size_t size) const = 0;
  /// A writer on this topic with the nodes' own QoS. @throws TransportError.
  virtual std::unique_ptr<Republisher> MakeRepublisher(transport::Participant& p) const = 0;
};

/// The six dofc topics, in the order of idl/dofc.idl.
const std::vector<std::unique_ptr<TopicCodec>>& AllTopics();
/// The codec of `topic` or nullptr.
TopicCodec* FindTopic(std::string_view topic);

/// The serialized FileDescriptorSet of idl/recording.proto (the `protobuf` schema data).
std::vector<uint8_t> RecordingFileDescriptorSet();
/// The text of idl/dofc.idl (the `omgidl` schema data), embedded at build time.
std::string_view WireIdlText();

/// Decodes CDR bytes as stored by `--encoding cdr` (4-byte encapsulation header + body, XCDR1
/// or XCDR2, little-endian) into `sample`, a zeroed instance of `descriptor`'s type.
/// @throws std::invalid_argument naming what is wrong (short, big-endian, unknown header).
void DecodeCdr(const dds_topic_descriptor_t* descriptor, const uint8_t* data, size_t size,
               void* sample);

}  // namespace dofc::recorder
