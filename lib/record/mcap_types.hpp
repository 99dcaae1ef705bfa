#pragma once
// The MCAP records dofc reads and writes (https://mcap.dev/spec, major version 0). All integers
// little-endian; strings and byte arrays carry a uint32 length prefix, maps a uint32 byte length.
// Times are nanoseconds since the Unix epoch (CLOCK_REALTIME).

#include <cstddef>
#include <cstdint>
#include <map>
#include <string>
#include <string_view>
#include <vector>

namespace dofc::record {

/// Leading and trailing magic: 0x89 "MCAP" '0' "\r\n".
inline constexpr uint8_t kMagic[8] = {0x89, 'M', 'C', 'A', 'P', '0', '\r', '\n'};
inline constexpr size_t kMagicSize = 8;
/// Opcode byte + uint64 content length in front of every record.
inline constexpr size_t kRecordPrefixSize = 9;
/// Footer content: summary_start, summary_offset_start (uint64), summary_crc (uint32).
inline constexpr size_t kFooterContentSize = 20;

/// What a reader allocates at most for one record read from a file (its content) unless
/// ReaderOptions says otherwise: 1 GiB. Every length is also checked against the bytes the file
/// has left, so a hostile length never allocates more than min(file size, this limit).
inline constexpr uint64_t kDefaultMaxRecordBytes = uint64_t{1} << 30;
/// What a reader decompresses one chunk into at most unless ReaderOptions says otherwise:
/// 256 MiB (a chunk's `uncompressed_size` is not bounded by the file size). dofc writes 1 MiB
/// chunks; other writers use 1 to 8 MiB.
inline constexpr uint64_t kDefaultMaxChunkBytes = uint64_t{256} << 20;

enum class Opcode : uint8_t {
  kHeader = 0x01,
  kFooter = 0x02,
  kSchema = 0x03,
  kChannel = 0x04,
  kMessage = 0x05,
  kChunk = 0x06,
  kMessageIndex = 0x07,
  kChunkIndex = 0x08,
  kAttachment = 0x09,
  kAttachmentIndex = 0x0A,
  kStatistics = 0x0B,
  kMetadata = 0x0C,
  kMetadataIndex = 0x0D,
  kSummaryOffset = 0x0E,
  kDataEnd = 0x0F,
};

/// Chunk compression. The spec's names: "" (none), "zstd", "lz4" (LZ4 frame format).
enum class Compression { kNone, kZstd, kLz4 };
/// "", "zstd" or "lz4".
std::string_view CompressionName(Compression c);
/// Parses "none"/"" , "zstd", "lz4". @throws std::invalid_argument naming the accepted values.
Compression ParseCompression(std::string_view name);

/// Schema record: how to decode a channel's messages. id 0 is reserved ("no schema").
struct Schema {
  uint16_t id = 0;
  std::string name;      ///< e.g. "dofc.recording.SensorSample" or "dofc::wire::SensorSample"
  std::string encoding;  ///< "protobuf" (data: FileDescriptorSet) or "omgidl" (data: IDL text)
  std::vector<uint8_t> data;
};

/// Channel record: one topic with one message encoding.
struct Channel {
  uint16_t id = 0;
  uint16_t schema_id = 0;
  std::string topic;                            ///< the DDS topic name, e.g. "dofc/sensor"
  std::string message_encoding;                 ///< "protobuf" or "cdr"
  std::map<std::string, std::string> metadata;  ///< e.g. the DDS QoS the recorder used
};

/// A message as stored: a view of its payload (valid while the reader's buffer lives, i.e.
/// during the callback it is passed to).
struct MessageView {
  uint16_t channel_id = 0;
  uint32_t sequence = 0;         ///< per channel, as the writer numbered them
  uint64_t log_time_ns = 0;      ///< receive time at the recorder
  uint64_t publish_time_ns = 0;  ///< the DDS source timestamp
  const uint8_t* data = nullptr;
  size_t size = 0;
};

/// Chunk Index record (summary section): where one chunk and its message indexes are.
struct ChunkIndex {
  uint64_t message_start_time_ns = 0;
  uint64_t message_end_time_ns = 0;
  uint64_t chunk_start_offset = 0;                     ///< file offset of the chunk's opcode byte
  uint64_t chunk_length = 0;                           ///< whole chunk record, prefix included
  std::map<uint16_t, uint64_t> message_index_offsets;  ///< channel id -> Message Index offset
  uint64_t message_index_length = 0;  ///< bytes of Message Index records after the chunk
  Compression compression = Compression::kNone;
  uint64_t compressed_size = 0;
  uint64_t uncompressed_size = 0;
};

/// Statistics record (summary section).
struct Statistics {
  uint64_t message_count = 0;
  uint16_t schema_count = 0;
  uint32_t channel_count = 0;
  uint32_t attachment_count = 0;
  uint32_t metadata_count = 0;
  uint32_t chunk_count = 0;
  uint64_t message_start_time_ns = 0;  ///< earliest log_time (0 if no message)
  uint64_t message_end_time_ns = 0;    ///< latest log_time
  std::map<uint16_t, uint64_t> channel_message_counts;
};

/// Metadata record: named string pairs (dofc stores the recorder's counts and losses as
/// "dofc.recording").
struct Metadata {
  std::string name;
  std::map<std::string, std::string> values;
};

/// An Attachment record as listed by a reader (its data is not kept).
struct AttachmentInfo {
  uint64_t offset = 0;  ///< file offset of the record's opcode byte
  uint64_t length = 0;  ///< whole record, prefix included
  uint64_t log_time_ns = 0;
  uint64_t create_time_ns = 0;
  std::string name;
  std::string media_type;
  uint64_t data_size = 0;
};

/// Footer record: where the summary is; 0 = none.
struct Footer {
  uint64_t summary_start = 0;
  uint64_t summary_offset_start = 0;
  uint32_t summary_crc = 0;
};

}  // namespace dofc::record
