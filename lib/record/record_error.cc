#include "record/record_error.hpp"

#include <fmt/format.h>

#include <limits>

namespace dofc::record {

RecordError::RecordError(const std::string& file, uint64_t offset, const std::string& what)
    : std::runtime_error(fmt::format("{}: offset {}: {}", file, offset, what)),
      file_(file),
      offset_(offset) {}

RecordError::RecordError(const std::string& file, const std::string& what)
    : std::runtime_error(fmt::format("{}: {}", file, what)),
      file_(file),
      offset_(std::numeric_limits<uint64_t>::max()) {}

}  // namespace dofc::record
