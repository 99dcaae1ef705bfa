#pragma once

#include <stdexcept>
#include <string>
#include <string_view>

#include <dds/dds.h>

namespace dofc::transport {

/// A DDS operation failed while setting up or tearing down transport (domain, participant,
/// topic, reader, writer, waitset, status query). The message names the Cyclone call, the object
/// it was applied to and the return code, e.g.
/// "dds_create_topic(dofc/sensor): DDS_RETCODE_BAD_PARAMETER", plus a hint where one helps.
/// The cycle path (Writer::Write, Reader::Take, WaitSet::Wait) never throws; it returns codes.
class TransportError : public std::runtime_error {
 public:
  explicit TransportError(const std::string& message) : std::runtime_error(message) {}
};

/// The symbolic name of a Cyclone return code ("DDS_RETCODE_TIMEOUT"); "DDS_RETCODE_<n>" for a
/// code this version does not name. Never throws.
std::string RetcodeName(dds_return_t rc);

/// Throws TransportError("<call>(<object>): <RetcodeName(rc)>[; <hint>]") if rc < 0, else
/// returns rc unchanged (entity handles are positive return values).
dds_return_t CheckDds(dds_return_t rc, std::string_view call, std::string_view object,
                      std::string_view hint = {});

}  // namespace dofc::transport
