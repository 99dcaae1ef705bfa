#pragma once

#include <dds/dds.h>

#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "transport/refusal_reason.hpp"

namespace dofc::transport {

/// Counts a node's refused samples by topic, reason and writer. The node writes Json() as
/// `refused` {topic: {reason: count}} and WritersJson() as `refused_writers` into its JSON
/// output; the launcher merges them into report.json `network.refused`.
///
/// A writer is described once, on its first refusal, from the reader's matched-publication data
/// (DescribePublication: its GUID and partition), so the description survives the writer.
/// At most kMaxWriters (topic, reason, writer) entries are kept per log; beyond that refusals
/// are still counted by topic and reason. Not thread-safe; Count never throws except
/// std::bad_alloc on a new entry.
class RefusalLog {
 public:
  static constexpr size_t kMaxWriters = 64;

  /// Counts one refusal of a sample of `topic` (e.g. kCommandTopic) from `writer`, taken by
  /// `reader` (0: no description lookup). `reason` kAccepted is ignored.
  void Count(std::string_view topic, RefusalReason reason, dds_entity_t reader,
             dds_instance_handle_t writer);

  /// Refusals so far, in total and of one topic and reason.
  uint64_t total() const { return total_; }
  uint64_t count(const std::string& topic, RefusalReason reason) const;

  /// {topic: {reason: count}} (only non-zero counts; {} when nothing was refused).
  nlohmann::json Json() const;
  /// [{"topic", "reason", "writer" (GUID or "handle N"), "partition", "count"}].
  nlohmann::json WritersJson() const;

 private:
  struct ByReason {
    std::string topic;
    uint64_t counts[kRefusalReasonCount] = {};
  };
  struct ByWriter {
    std::string topic;
    RefusalReason reason;
    dds_instance_handle_t writer;
    std::string guid, partition;
    uint64_t count;
  };
  std::vector<ByReason> by_reason_;
  std::vector<ByWriter> by_writer_;
  uint64_t total_ = 0;
};

/// The GUID (hex) and partition of the writer `publication` matched by `reader`, as
/// {"writer", "partition"}; "handle N" and "" when the reader no longer matches it. Never throws
/// except std::bad_alloc.
std::pair<std::string, std::string> DescribePublication(dds_entity_t reader,
                                                        dds_instance_handle_t publication);

/// Whether `reader` still matches the writer `publication` (dds_get_matched_publication_data).
/// Never throws.
bool PublicationMatched(dds_entity_t reader, dds_instance_handle_t publication) noexcept;

}  // namespace dofc::transport
