#include "recorder/topic_codec.hpp"

#include <dds/ddsi/ddsi_cdrstream.h>
#include <dds/ddsi/ddsi_serdata.h>
#include <fmt/format.h>
#include <google/protobuf/descriptor.pb.h>

#include <cstring>
#include <stdexcept>

#include "recorder/raw_reader.hpp"
#include "recording.pb.h"
#include "transport/endpoint.hpp"
#include "transport/topics.hpp"

namespace dofc::recorder {
namespace {

namespace pb = dofc::recording;

template <class S>
S SeqView(auto* data, int n) {
  S s{};
  s._maximum = s._length = static_cast<uint32_t>(n);
  s._buffer = data;
  s._release = false;
  return s;
}

// Field-for-field conversions between the idlc structs and the protobuf mirror.
void ToProto(const dofc_wire_SensorSample& s, pb::SensorSample& p) {
  p.set_station(s.station);
  p.set_step(s.step);
  p.set_source_time_ns(s.source_time_ns);
  p.set_rate(s.rate);
  p.set_displacement(s.displacement);
}
void FromProto(pb::SensorSample& p, dofc_wire_SensorSample& s) {
  s.station = p.station();
  s.step = p.step();
  s.source_time_ns = p.source_time_ns();
  s.rate = p.rate();
  s.displacement = p.displacement();
}
void ToProto(const dofc_wire_Measurement& s, pb::Measurement& p) {
  p.set_station(s.station);
  p.set_step(s.step);
  p.set_source_time_ns(s.source_time_ns);
  p.set_sample_time_ns(s.sample_time_ns);
  p.set_sample_step(s.sample_step);
  p.set_rate(s.rate);
  p.set_displacement(s.displacement);
}
void FromProto(pb::Measurement& p, dofc_wire_Measurement& s) {
  s.station = p.station();
  s.step = p.step();
  s.source_time_ns = p.source_time_ns();
  s.sample_time_ns = p.sample_time_ns();
  s.sample_step = p.sample_step();
  s.rate = p.rate();
  s.displacement = p.displacement();
}
void ToProto(const dofc_wire_Command& s, pb::Command& p) {
  p.set_station(s.station);
  p.set_step(s.step);
  p.set_source_time_ns(s.source_time_ns);
  p.set_sample_time_ns(s.sample_time_ns);
  p.set_sample_step(s.sample_step);
  p.set_epoch(s.epoch);
  p.set_terms_used(s.terms_used);
  p.set_force(s.force);
}
void FromProto(pb::Command& p, dofc_wire_Command& s) {
  s.station = p.station();
  s.step = p.step();
  s.source_time_ns = p.source_time_ns();
  s.sample_time_ns = p.sample_time_ns();
  s.sample_step = p.sample_step();
  s.epoch = p.epoch();
  s.terms_used = p.terms_used();
  s.force = p.force();
}
void ToProto(const dofc_wire_GainRow& s, pb::GainRow& p) {
  p.set_station(s.station);
  p.set_epoch(s.epoch);
  p.set_activation_step(s.activation_step);
  p.mutable_stations()->Add(s.stations._buffer, s.stations._buffer + s.stations._length);
  p.mutable_rate_gain()->Add(s.rate_gain._buffer, s.rate_gain._buffer + s.rate_gain._length);
  p.mutable_displacement_gain()->Add(
      s.displacement_gain._buffer, s.displacement_gain._buffer + s.displacement_gain._length);
}
void FromProto(pb::GainRow& p, dofc_wire_GainRow& s) {
  s.station = p.station();
  s.epoch = p.epoch();
  s.activation_step = p.activation_step();
  s.stations = SeqView<dds_sequence_uint32>(p.mutable_stations()->mutable_data(), p.stations_size());
  s.rate_gain =
      SeqView<dds_sequence_double>(p.mutable_rate_gain()->mutable_data(), p.rate_gain_size());
  s.displacement_gain = SeqView<dds_sequence_double>(
      p.mutable_displacement_gain()->mutable_data(), p.displacement_gain_size());
}
void ToProto(const dofc_wire_NodeStatus& s, pb::NodeStatus& p) {
  p.set_name(s.name);
  p.set_pid(s.pid);
  p.set_state(static_cast<pb::NodeState>(s.state));
  p.set_step(s.step);
  p.set_epoch(s.epoch);
  p.set_source_time_ns(s.source_time_ns);
  p.set_detail(s.detail);
  // steps 0: the status carries no progress (every status but the plant loop's, and those
  // recorded before NodeStatus had it): absent, so exports show null / empty cells.
  if (s.progress.steps == 0) return;
  pb::NodeProgress& q = *p.mutable_progress();
  q.set_latency_p50_us(s.progress.latency_p50_us);
  q.set_latency_p99_us(s.progress.latency_p99_us);
  q.set_latency_samples(s.progress.latency_samples);
  q.set_late(s.progress.late);
  q.set_missing(s.progress.missing);
  q.set_energy(s.progress.energy);
  q.set_steps(s.progress.steps);
}
void FromProto(pb::NodeStatus& p, dofc_wire_NodeStatus& s) {
  const size_t n = std::min(p.name().size(), sizeof s.name - 1);
  std::memcpy(s.name, p.name().data(), n);
  s.name[n] = '\0';
  s.pid = p.pid();
  s.state = static_cast<dofc_wire_NodeState>(p.state());
  s.step = p.step();
  s.epoch = p.epoch();
  s.source_time_ns = p.source_time_ns();
  const size_t d = std::min(p.detail().size(), sizeof s.detail - 1);
  std::memcpy(s.detail, p.detail().data(), d);
  s.detail[d] = '\0';
  const pb::NodeProgress& q = p.progress();  // all zero when absent
  s.progress.latency_p50_us = q.latency_p50_us();
  s.progress.latency_p99_us = q.latency_p99_us();
  s.progress.latency_samples = q.latency_samples();
  s.progress.late = q.late();
  s.progress.missing = q.missing();
  s.progress.energy = q.energy();
  s.progress.steps = q.steps();
}
void ToProto(const dofc_wire_PlantState& s, pb::PlantState& p) {
  p.set_step(s.step);
  p.set_time_s(s.time_s);
  p.set_source_time_ns(s.source_time_ns);
  p.set_energy(s.energy);
  const auto& x = s.modal_displacement;
  const auto& v = s.modal_velocity;
  const auto& f = s.force;
  p.mutable_modal_displacement()->Add(x._buffer, x._buffer + x._length);
  p.mutable_modal_velocity()->Add(v._buffer, v._buffer + v._length);
  p.mutable_force()->Add(f._buffer, f._buffer + f._length);
}
void FromProto(pb::PlantState& p, dofc_wire_PlantState& s) {
  s.step = p.step();
  s.time_s = p.time_s();
  s.source_time_ns = p.source_time_ns();
  s.energy = p.energy();
  s.modal_displacement = SeqView<dds_sequence_double>(p.mutable_modal_displacement()->mutable_data(),
                                                      p.modal_displacement_size());
  s.modal_velocity = SeqView<dds_sequence_double>(p.mutable_modal_velocity()->mutable_data(),
                                                  p.modal_velocity_size());
  s.force = SeqView<dds_sequence_double>(p.mutable_force()->mutable_data(), p.force_size());
}

void Facts(const dofc_wire_SensorSample& s, SampleFacts& f) {
  f = {true, s.step, s.station, s.source_time_ns, {}, -1, {}};
}
void Facts(const dofc_wire_Measurement& s, SampleFacts& f) {
  f = {true, s.step, s.station, s.source_time_ns, {}, -1, {}};
}
void Facts(const dofc_wire_Command& s, SampleFacts& f) {
  f = {true, s.step, s.station, s.source_time_ns, {}, -1, {}};
}
void Facts(const dofc_wire_GainRow& s, SampleFacts& f) { f = {false, 0, s.station, 0, {}, -1, {}}; }
void Facts(const dofc_wire_NodeStatus& s, SampleFacts& f) {
  f = {false, s.step, 0, s.source_time_ns, s.name, static_cast<int>(s.state), s.detail};
}
void Facts(const dofc_wire_PlantState& s, SampleFacts& f) {
  f = {true, s.step, 0, s.source_time_ns, {}, -1, {}};
}

transport::Qos RecorderQosFor(bool transient_local, bool status) {
  transport::Qos q;
  dds_qset_reliability(q.get(), DDS_RELIABILITY_RELIABLE, DDS_MSECS(100));
  dds_qset_durability(q.get(),
                      transient_local ? DDS_DURABILITY_TRANSIENT_LOCAL : DDS_DURABILITY_VOLATILE);
  dds_qset_history(q.get(), DDS_HISTORY_KEEP_ALL, 0);
  if (status) {
    dds_qset_liveliness(q.get(), DDS_LIVELINESS_AUTOMATIC, DDS_INFINITY);
    dds_qset_ignorelocal(q.get(), DDS_IGNORELOCAL_PARTICIPANT);
  }
  return q;
}

template <class T, class P>
class WireCodec final : public TopicCodec {
 public:
  WireCodec(const char* idl_name, bool transient_local, bool status)
      : idl_name_(idl_name), transient_local_(transient_local), status_(status) {}
  const char* topic() const override { return transport::WireTopic<T>::kName; }
  const dds_topic_descriptor_t* descriptor() const override {
    return transport::WireTopic<T>::descriptor();
  }
  transport::Qos TopicQos() const override { return transport::WireTopic<T>::DefaultQos(); }
  transport::Qos RecorderQos() const override { return RecorderQosFor(transient_local_, status_); }
  const google::protobuf::Descriptor* proto_descriptor() const override {
    return P::descriptor();
  }
  std::string idl_type_name() const override { return idl_name_; }

  bool Decode(const ddsi_serdata* d, SampleFacts& facts, std::string* proto_out) const override {
    T sample{};
    if (!RawReader::ToSample(d, &sample)) return false;
    Facts(sample, facts);
    if (proto_out != nullptr) {
      proto_.Clear();
      ToProto(sample, proto_);
      proto_.AppendToString(proto_out);
    }
    if constexpr (!transport::WireTopic<T>::kFlat) {
      dds_sample_free(&sample, descriptor(), DDS_FREE_CONTENTS);
    }
    return true;
  }

  std::unique_ptr<google::protobuf::Message> ToMessage(std::string_view encoding,
                                                       const uint8_t* data,
                                                       size_t size) const override {
    auto p = std::make_unique<P>();
    if (encoding == "protobuf") {
      if (!p->ParseFromArray(data, static_cast<int>(size))) {
        throw std::invalid_argument(
            fmt::format("{}: a {}-byte payload is not a valid {}", topic(), size,
                        P::descriptor()->full_name()));
      }
      return p;
    }
    if (encoding != "cdr") {
      throw std::invalid_argument(fmt::format(
          "{}: message encoding '{}' is not one dofc writes (protobuf, cdr)", topic(), encoding));
    }
    T sample{};
    DecodeCdr(descriptor(), data, size, &sample);
    ToProto(sample, *p);
    dds_sample_free(&sample, descriptor(), DDS_FREE_CONTENTS);
    return p;
  }

  class Out final : public Republisher {
   public:
    explicit Out(transport::Participant& p) : writer_(p) {}
    dds_return_t Write(std::string_view encoding, const uint8_t* data, size_t size) override {
      T sample{};
      if (encoding == "cdr") {
        DecodeCdr(transport::WireTopic<T>::descriptor(), data, size, &sample);
        const dds_return_t rc = writer_.Write(sample);
        dds_sample_free(&sample, transport::WireTopic<T>::descriptor(), DDS_FREE_CONTENTS);
        return rc;
      }
      if (!proto_.ParseFromArray(data, static_cast<int>(size))) {
        throw std::invalid_argument(fmt::format("{}: payload of {} bytes is not a valid {}",
                                                writer_.topic_name(), size,
                                                P::descriptor()->full_name()));
      }
      FromProto(proto_, sample);  // sequences point into proto_
      return writer_.Write(sample);
    }
    uint32_t Matched() const override { return writer_.Matched(); }
    dds_return_t WaitForAcks(std::chrono::nanoseconds timeout) override {
      return writer_.WaitForAcks(timeout);
    }

   private:
    transport::Writer<T> writer_;
    P proto_;
  };
  std::unique_ptr<Republisher> MakeRepublisher(transport::Participant& p) const override {
    return std::make_unique<Out>(p);
  }

 private:
  std::string idl_name_;
  bool transient_local_;
  bool status_;
  mutable P proto_;  // scratch of Decode
};

}  // namespace

const std::vector<std::unique_ptr<TopicCodec>>& AllTopics() {
  static const auto* topics = [] {
    auto* v = new std::vector<std::unique_ptr<TopicCodec>>();
    v->push_back(std::make_unique<WireCodec<dofc_wire_SensorSample, pb::SensorSample>>(
        "dofc::wire::SensorSample", false, false));
    v->push_back(std::make_unique<WireCodec<dofc_wire_Measurement, pb::Measurement>>(
        "dofc::wire::Measurement", false, false));
    v->push_back(std::make_unique<WireCodec<dofc_wire_Command, pb::Command>>(
        "dofc::wire::Command", false, false));
    v->push_back(std::make_unique<WireCodec<dofc_wire_GainRow, pb::GainRow>>(
        "dofc::wire::GainRow", true, false));
    v->push_back(std::make_unique<WireCodec<dofc_wire_NodeStatus, pb::NodeStatus>>(
        "dofc::wire::NodeStatus", true, true));
    v->push_back(std::make_unique<WireCodec<dofc_wire_PlantState, pb::PlantState>>(
        "dofc::wire::PlantState", false, false));
    return v;
  }();
  return *topics;
}

TopicCodec* FindTopic(std::string_view topic) {
  for (const auto& t : AllTopics()) {
    if (topic == t->topic()) return t.get();
  }
  return nullptr;
}

std::vector<uint8_t> RecordingFileDescriptorSet() {
  google::protobuf::FileDescriptorSet set;
  pb::SensorSample::descriptor()->file()->CopyTo(set.add_file());
  const std::string bytes = set.SerializeAsString();
  return std::vector<uint8_t>(bytes.begin(), bytes.end());
}

namespace {

// A dofc/status payload recorded before NodeStatus had `progress` (main before 2026-12-24
// 09:00 UTC) ends after `detail`. It is taken as today's type with the progress absent (all
// zero, steps 0: "no progress") only if it is exactly that: `body` padded to the member's
// alignment plus a zero NodeProgress normalizes and ends where the zeros end. Appends the
// zeros to `body` when it is; leaves it as it was otherwise.
template <typename Normalize>
bool LegacyNodeStatus(std::vector<char>& body, uint32_t xcdr, uint32_t& used, Normalize normalize) {
  const size_t old_size = body.size();
  const size_t align = xcdr == 1 ? 8 : 4;  // of the struct's 8-byte members
  const size_t padded = (old_size + align - 1) / align * align;
  constexpr size_t kProgressBytes = 7 * 8;  // seven 8-byte members, no padding between them
  static_assert(sizeof(dofc_wire_NodeProgress) == kProgressBytes);
  body.resize(padded + kProgressBytes, 0);
  if (normalize() && used == body.size()) return true;
  body.resize(old_size);
  return false;
}

}  // namespace

void DecodeCdr(const dds_topic_descriptor_t* descriptor, const uint8_t* data, size_t size,
               void* sample) {
  if (size < 4) {
    throw std::invalid_argument(
        fmt::format("{}: CDR payload of {} bytes has no 4-byte encapsulation header",
                    descriptor->m_typename, size));
  }
  const unsigned id = (static_cast<unsigned>(data[0]) << 8) | data[1];
  uint32_t xcdr = 0;
  switch (id) {
    case 0x0001:  // CDR_LE
    case 0x0003:  // PL_CDR_LE
      xcdr = 1;
      break;
    case 0x0007:  // CDR2_LE
    case 0x0009:  // D_CDR2_LE
    case 0x000b:  // PL_CDR2_LE
      xcdr = 2;
      break;
    default:
      throw std::invalid_argument(fmt::format(
          "{}: CDR encapsulation 0x{:04x} is not little-endian XCDR1/XCDR2 (big-endian "
          "recordings are not supported)",
          descriptor->m_typename, id));
  }
  // Normalize (bounds- and validity-check) a copy first: dds_stream_read trusts its input.
  std::vector<char> body(data + 4, data + size);
  uint32_t used = 0;
  auto normalize = [&] {
    used = 0;
    return dds_stream_normalize_data(body.data(), &used, static_cast<uint32_t>(body.size()), false,
                                     xcdr, descriptor->m_ops) != nullptr;
  };
  if (!normalize() && !(descriptor == &dofc_wire_NodeStatus_desc &&
                        LegacyNodeStatus(body, xcdr, used, normalize))) {
    throw std::invalid_argument(fmt::format("{}: CDR payload of {} bytes is truncated or invalid",
                                            descriptor->m_typename, size));
  }
  dds_istream_t is;
  dds_istream_init(&is, static_cast<uint32_t>(body.size()), body.data(), xcdr);
  dds_stream_read(&is, static_cast<char*>(sample), descriptor->m_ops);
  dds_istream_fini(&is);
}

}  // namespace dofc::recorder
