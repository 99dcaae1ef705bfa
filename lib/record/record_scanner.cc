#include "record/record_scanner.hpp"

#include <algorithm>

#include "record/mcap_codec.hpp"
#include "record/mcap_types.hpp"

namespace dofc::record {

RecordScanner::RecordScanner(const Source& source, uint64_t max_record_bytes, size_t window_bytes)
    : source_(source), max_record_bytes_(max_record_bytes), window_bytes_(window_bytes) {}

RecordScanner::Prefix RecordScanner::ReadPrefix(uint64_t pos, uint64_t end, uint8_t& op,
                                                uint64_t& length) {
  if (pos >= end) return Prefix::kEnd;
  if (end - pos < kRecordPrefixSize) return Prefix::kPartial;
  const uint8_t* p = Bytes(pos, kRecordPrefixSize);
  op = p[0];
  length = codec::U64At(p + 1);
  if (length > end - pos - kRecordPrefixSize) return Prefix::kPastEnd;
  if (length > max_record_bytes_) return Prefix::kTooLarge;
  return Prefix::kOk;
}

const uint8_t* RecordScanner::Bytes(uint64_t offset, size_t size) {
  if (offset >= window_start_ && offset - window_start_ <= window_.size() &&
      size <= window_.size() - (offset - window_start_)) {
    return window_.data() + (offset - window_start_);
  }
  if (size > window_bytes_) {
    source_.Read(offset, size, large_);
    return large_.data();
  }
  const uint64_t file_size = source_.Size();
  const uint64_t want =
      offset < file_size ? std::min<uint64_t>(window_bytes_, file_size - offset) : 0;
  source_.Read(offset, static_cast<size_t>(std::max<uint64_t>(want, size)), window_);
  window_start_ = offset;
  return window_.data();
}

}  // namespace dofc::record
