#include "recorder/raw_reader.hpp"

#include <dds/ddsi/ddsi_serdata.h>

#include "transport/endpoint.hpp"
#include "transport/transport_error.hpp"

namespace dofc::recorder {

RawReader::RawReader(transport::Participant& participant, std::string topic_name,
                     const dds_topic_descriptor_t* descriptor,
                     const transport::Qos& topic_qos, const transport::Qos& reader_qos)
    : name_(std::move(topic_name)) {
  topic_ = transport::detail::CreateTopic(participant, name_, descriptor, topic_qos);
  try {
    reader_ = transport::detail::CreateReader(participant, topic_, name_, reader_qos);
  } catch (...) {
    transport::detail::DeleteQuietly(topic_);
    throw;
  }
}

RawReader::~RawReader() {
  Release();
  transport::detail::DeleteQuietly(reader_);
  transport::detail::DeleteQuietly(topic_);
}

void RawReader::Release() noexcept {
  for (ddsi_serdata* d : held_) ddsi_serdata_unref(d);
  held_.clear();
}

dds_return_t RawReader::Take(std::vector<Taken>& out, uint32_t max) {
  Release();
  out.clear();
  buf_.assign(max, nullptr);
  infos_.resize(max);
  const dds_return_t rc = dds_takecdr(reader_, buf_.data(), max, infos_.data(), DDS_ANY_STATE);
  if (rc < 0) return rc;
  for (dds_return_t i = 0; i < rc; ++i) {
    const auto k = static_cast<size_t>(i);
    held_.push_back(buf_[k]);
    out.push_back({buf_[k], infos_[k]});
  }
  return rc;
}

uint32_t RawReader::SerializedSize(const ddsi_serdata* d) { return ddsi_serdata_size(d); }

void RawReader::AppendSerialized(const ddsi_serdata* d, std::vector<uint8_t>& out) {
  const size_t size = ddsi_serdata_size(d);
  const size_t at = out.size();
  out.resize(at + size);
  ddsi_serdata_to_ser(d, 0, size, out.data() + at);
}

bool RawReader::ToSample(const ddsi_serdata* d, void* sample) {
  return ddsi_serdata_to_sample(d, sample, nullptr, nullptr);
}

uint32_t RawReader::Matched() const { return transport::detail::SubscriptionMatched(reader_, name_); }
uint32_t RawReader::IncompatibleQos() const {
  return transport::detail::RequestedIncompatibleQos(reader_, name_);
}
uint32_t RawReader::SampleLostTotal() const {
  return transport::detail::SampleLost(reader_, name_).total_count;
}
uint32_t RawReader::SampleRejectedTotal() const {
  return transport::detail::SampleRejected(reader_, name_).total_count;
}

}  // namespace dofc::recorder
