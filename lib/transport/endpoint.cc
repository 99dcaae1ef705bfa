#include "transport/endpoint.hpp"

#include <fmt/format.h>

#include "transport/run_key.hpp"
#include "transport/transport_error.hpp"

namespace dofc::transport::detail {

dds_entity_t CreateTopic(const Participant& participant, const std::string& name,
                         const dds_topic_descriptor_t* descriptor, const Qos& qos) {
  if (descriptor == nullptr) {
    throw TransportError("dds_create_topic(" + name + "): null type descriptor");
  }
  return CheckDds(
      dds_create_topic(participant.handle(), descriptor, name.c_str(), qos.get(), nullptr),
      "dds_create_topic", name,
      "is the participant alive, and is this name used with another type?");
}

dds_entity_t CreateWriter(Participant& participant, dds_entity_t topic, const std::string& name,
                          const Qos& qos, const std::string& partition) {
  std::string where = partition;
  if (where.empty() && PerStationTopic(name)) where = AnyStationPartition(participant.partition());
  const dds_entity_t publisher =
      where.empty() ? participant.publisher() : participant.PublisherIn(where);
  dds_entity_t writer = 0;
  if (participant.run_key().empty()) {
    writer = dds_create_writer(publisher, topic, qos.get(), nullptr);
  } else {
    // The run's readers admit only writers with the run's key (RunMembership).
    Qos keyed = qos;
    const std::string data = RunKeyUserData(participant.run_key());
    dds_qset_userdata(keyed.get(), data.data(), data.size());
    writer = dds_create_writer(publisher, topic, keyed.get(), nullptr);
  }
  if (writer == DDS_RETCODE_NOT_ALLOWED_BY_SECURITY) {
    throw TransportError(
        fmt::format("dds_create_writer({}, partition '{}'): not allowed by DDS Security: this "
                    "participant's permissions do not grant publishing there",
                    name, where.empty() ? participant.partition() : where));
  }
  return CheckDds(writer, "dds_create_writer", name);
}

bool PerStationTopic(const std::string& name) {
  return name == kCommandTopic || name == kMeasurementTopic;
}

dds_entity_t CreateReader(Participant& participant, dds_entity_t topic, const std::string& name,
                          const Qos& qos, const std::vector<std::string>& partitions) {
  const dds_entity_t subscriber =
      !partitions.empty() ? participant.SubscriberIn(partitions)
      : PerStationTopic(name)
          ? participant.SubscriberIn(StationPartitionPattern(participant.partition()))
          : participant.subscriber();
  const dds_entity_t reader = dds_create_reader(subscriber, topic, qos.get(), nullptr);
  if (reader == DDS_RETCODE_NOT_ALLOWED_BY_SECURITY) {
    throw TransportError(fmt::format(
        "dds_create_reader({}): not allowed by DDS Security: this participant's permissions do "
        "not grant subscribing to it",
        name));
  }
  return CheckDds(reader, "dds_create_reader", name);
}

void DeleteQuietly(dds_entity_t entity) noexcept {
  if (entity > 0) (void)dds_delete(entity);
}

uint32_t PublicationMatched(dds_entity_t writer, const std::string& name) {
  dds_publication_matched_status_t status{};
  CheckDds(dds_get_publication_matched_status(writer, &status),
           "dds_get_publication_matched_status", name);
  return status.current_count;
}

uint32_t SubscriptionMatched(dds_entity_t reader, const std::string& name) {
  dds_subscription_matched_status_t status{};
  CheckDds(dds_get_subscription_matched_status(reader, &status),
           "dds_get_subscription_matched_status", name);
  return status.current_count;
}

uint32_t OfferedIncompatibleQos(dds_entity_t writer, const std::string& name) {
  dds_offered_incompatible_qos_status_t status{};
  CheckDds(dds_get_offered_incompatible_qos_status(writer, &status),
           "dds_get_offered_incompatible_qos_status", name);
  return status.total_count;
}

uint32_t RequestedIncompatibleQos(dds_entity_t reader, const std::string& name) {
  dds_requested_incompatible_qos_status_t status{};
  CheckDds(dds_get_requested_incompatible_qos_status(reader, &status),
           "dds_get_requested_incompatible_qos_status", name);
  return status.total_count;
}

dds_liveliness_changed_status_t LivelinessChanged(dds_entity_t reader, const std::string& name) {
  dds_liveliness_changed_status_t status{};
  CheckDds(dds_get_liveliness_changed_status(reader, &status), "dds_get_liveliness_changed_status",
           name);
  return status;
}

dds_sample_lost_status_t SampleLost(dds_entity_t reader, const std::string& name) {
  dds_sample_lost_status_t status{};
  CheckDds(dds_get_sample_lost_status(reader, &status), "dds_get_sample_lost_status", name);
  return status;
}

dds_sample_rejected_status_t SampleRejected(dds_entity_t reader, const std::string& name) {
  dds_sample_rejected_status_t status{};
  CheckDds(dds_get_sample_rejected_status(reader, &status), "dds_get_sample_rejected_status", name);
  return status;
}

}  // namespace dofc::transport::detail
