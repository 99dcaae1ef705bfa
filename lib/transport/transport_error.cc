#include "transport/transport_error.hpp"

#include <fmt/format.h>

namespace dofc::transport {

std::string RetcodeName(dds_return_t rc) {
  switch (rc) {
    case DDS_RETCODE_OK: return "DDS_RETCODE_OK";
    case DDS_RETCODE_ERROR: return "DDS_RETCODE_ERROR";
    case DDS_RETCODE_UNSUPPORTED: return "DDS_RETCODE_UNSUPPORTED";
    case DDS_RETCODE_BAD_PARAMETER: return "DDS_RETCODE_BAD_PARAMETER";
    case DDS_RETCODE_PRECONDITION_NOT_MET: return "DDS_RETCODE_PRECONDITION_NOT_MET";
    case DDS_RETCODE_OUT_OF_RESOURCES: return "DDS_RETCODE_OUT_OF_RESOURCES";
    case DDS_RETCODE_NOT_ENABLED: return "DDS_RETCODE_NOT_ENABLED";
    case DDS_RETCODE_IMMUTABLE_POLICY: return "DDS_RETCODE_IMMUTABLE_POLICY";
    case DDS_RETCODE_INCONSISTENT_POLICY: return "DDS_RETCODE_INCONSISTENT_POLICY";
    case DDS_RETCODE_ALREADY_DELETED: return "DDS_RETCODE_ALREADY_DELETED";
    case DDS_RETCODE_TIMEOUT: return "DDS_RETCODE_TIMEOUT";
    case DDS_RETCODE_NO_DATA: return "DDS_RETCODE_NO_DATA";
    case DDS_RETCODE_ILLEGAL_OPERATION: return "DDS_RETCODE_ILLEGAL_OPERATION";
    case DDS_RETCODE_NOT_ALLOWED_BY_SECURITY: return "DDS_RETCODE_NOT_ALLOWED_BY_SECURITY";
    case DDS_RETCODE_IN_PROGRESS: return "DDS_RETCODE_IN_PROGRESS";
    case DDS_RETCODE_TRY_AGAIN: return "DDS_RETCODE_TRY_AGAIN";
    case DDS_RETCODE_INTERRUPTED: return "DDS_RETCODE_INTERRUPTED";
    case DDS_RETCODE_NOT_ALLOWED: return "DDS_RETCODE_NOT_ALLOWED";
    case DDS_RETCODE_HOST_NOT_FOUND: return "DDS_RETCODE_HOST_NOT_FOUND";
    case DDS_RETCODE_NO_NETWORK: return "DDS_RETCODE_NO_NETWORK";
    case DDS_RETCODE_NO_CONNECTION: return "DDS_RETCODE_NO_CONNECTION";
    case DDS_RETCODE_NOT_ENOUGH_SPACE: return "DDS_RETCODE_NOT_ENOUGH_SPACE";
    case DDS_RETCODE_OUT_OF_RANGE: return "DDS_RETCODE_OUT_OF_RANGE";
    case DDS_RETCODE_NOT_FOUND: return "DDS_RETCODE_NOT_FOUND";
    default: return fmt::format("DDS_RETCODE_{}", rc);
  }
}

dds_return_t CheckDds(dds_return_t rc, std::string_view call, std::string_view object,
                      std::string_view hint) {
  if (rc >= 0) return rc;
  if (hint.empty()) {
    throw TransportError(fmt::format("{}({}): {}", call, object, RetcodeName(rc)));
  }
  throw TransportError(fmt::format("{}({}): {}; {}", call, object, RetcodeName(rc), hint));
}

}  // namespace dofc::transport
