#pragma once

#include <cstdint>
#include <filesystem>
#include <map>
#include <string>
#include <tuple>
#include <vector>

#include <dds/dds.h>
#include <nlohmann/json.hpp>

#include "recorder/topic_codec.hpp"

namespace dofc::recorder {

/// Per-topic completeness of a recording: what arrived, what is missing and who is to blame.
struct TopicCompleteness {
  uint64_t received = 0;        ///< valid samples taken from DDS
  uint64_t invalid = 0;         ///< dispose/unregister notifications (not data)
  /// Steps missing between consecutive samples of one writer+key (Observe); ToJson adds the
  /// steps missing at a key's start or end against the other keys of its writer (EndGaps).
  uint64_t step_gaps = 0;
  uint64_t out_of_order = 0;    ///< a step not above the last one of its writer+key
  uint64_t dds_sample_lost = 0;      ///< Cyclone sample-lost status (total)
  uint64_t dds_sample_rejected = 0;  ///< Cyclone sample-rejected status (total)
  uint64_t recorder_dropped = 0;     ///< dropped by the recorder's own full buffer
  uint64_t injected = 0;        ///< dropped on purpose by fault injection (nodes' summaries)
  uint32_t writers = 0;         ///< distinct writers seen
  uint32_t matched_writers = 0; ///< at the end
  /// Lost inside DDS: Cyclone's sample-lost + sample-rejected counts. Step gaps are kept apart:
  /// a missing step may also never have been published (a realtime pair that skipped one) or
  /// have been dropped on purpose; compare them with the publishers' own counts.
  uint64_t LostInDds() const;
};

/// Tracks step sequences per (topic, writer, key) and collects the loss figures.
class Completeness {
 public:
  explicit Completeness(size_t topics) : topics_(topics) {}
  /// One valid sample of topic index `topic` from `writer` (publication handle).
  void Observe(size_t topic, dds_instance_handle_t writer, const SampleFacts& facts);
  TopicCompleteness& at(size_t topic) { return topics_.at(topic); }
  const TopicCompleteness& at(size_t topic) const { return topics_.at(topic); }

  /// Reads what fault injection dropped on purpose from the nodes' summary files in `dir`
  /// (plant.json, coordinator.json, sa-*.json: key "injection" {"links": [{topic, dropped}]}
  /// or "injected" {topic: n}) into `injected`. Returns a description of the source ("none
  /// found: 0 assumed" when no file has such a key).
  std::string ReadInjected(const std::filesystem::path& dir,
                           const std::vector<const TopicCodec*>& topics);

  /// Steps of topic `topic` missing at the start or the end of a key's samples against the
  /// other keys of the same writer, whose keys all carry every step (the plant's sensor writer:
  /// one key per station; the other step topics' writers have one key): a station whose step 0
  /// never arrived while the others' did is a gap, which no pair of consecutive samples shows.
  uint64_t EndGaps(size_t topic) const;

  /// {"<topic>": {received, written, …, step_gaps (with EndGaps), lost_in_dds,
  /// dropped_by_recorder, injected}, …}.
  nlohmann::json ToJson(const std::vector<const TopicCodec*>& topics,
                        const std::vector<uint64_t>& written) const;

 private:
  std::vector<TopicCompleteness> topics_;
  struct StepRange {
    int64_t first = 0;  // lowest step seen
    int64_t last = 0;   // highest step seen
  };
  std::map<std::tuple<size_t, dds_instance_handle_t, uint64_t>, StepRange> steps_;
  std::map<std::pair<size_t, dds_instance_handle_t>, bool> writers_;
};

}  // namespace dofc::recorder
