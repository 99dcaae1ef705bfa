#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "recorder/recorder_node.hpp"
#include "recorder/recording_writer.hpp"
#include "recorder/topic_codec.hpp"

namespace dofc::recorder {

/// The run a recorder joins.
struct RecorderRun {
  uint32_t domain = 0;
  std::string partition;
  int pairs = -1;  ///< The run's pairs; -1: unknown (READY at once).
};

/// $DOFC_DOMAIN as a DDS domain id, or nullopt when it is not set.
/// @throws model::InputError when it is set but not an integer 0..transport::kMaxDomainId
///   ("got X, expected ...").
std::optional<uint32_t> DomainFromEnvironment();

/// $DOFC_PARTITION, or "" (the default partition) when it is not set. Any text is a partition
/// name (DDS wildcards '*' and '?' included: a recorder may listen to several runs).
std::string PartitionFromEnvironment();

/// The run from `dofc record` options: --join DIR's run.json (domain, partition, the number of
/// stations), else $DOFC_DOMAIN and $DOFC_PARTITION; --domain, --partition and --expect-pairs
/// override either.
/// @throws model::InputError naming DIR/run.json if it is missing or not a testbed run.json,
///   or a bad $DOFC_DOMAIN (DomainFromEnvironment).
RecorderRun ResolveRun(const RecorderOptions& options);

/// The topics to record: options.topics by name, or every dofc topic when empty.
/// @throws model::InputError naming the unknown topic and listing the known ones.
std::vector<const TopicCodec*> SelectTopics(const RecorderOptions& options);

/// The recording file's options: the path (--out, else DIR/recording.mcap with --join, else
/// ./recording.mcap), encoding, compression, chunk bounds, splitting, snapshot and buffer.
/// @throws model::InputError for an encoding other than protobuf or cdr, an unknown
///   compression, or a chunk_ms not in (0, 3600000].
RecordingFileOptions RecordingFileOptionsFrom(const RecorderOptions& options);

}  // namespace dofc::recorder
