#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "testbed/process_group.hpp"

namespace dofc::recorder {

/// How the testbed launcher records a run (scenario `recording { … }`). Every field has a
/// default: record everything, protobuf, zstd, one file.
struct RecorderLaunchConfig {
  bool disabled = false;
  std::string encoding = "protobuf";  ///< protobuf | cdr
  std::string compression = "zstd";   ///< zstd | lz4 | none
  std::vector<std::string> topics;    ///< empty: all
  double split_size_mb = 0.0;
  double split_duration_s = 0.0;
  double chunk_kb = 0.0;  ///< 0: the recorder's default (1024 KiB)
  double chunk_ms = 0.0;  ///< 0: the recorder's default (250 ms)
};

/// The config from a scenario's `recording { … }` message (dofc.scenario.Recording; a template
/// so that this header does not depend on the generated scenario code). Unset fields keep the
/// defaults above.
template <class RecordingProto>
RecorderLaunchConfig RecorderConfigFrom(const RecordingProto& r) {
  RecorderLaunchConfig c;
  c.disabled = r.disabled();
  if (!r.encoding().empty()) c.encoding = r.encoding();
  if (!r.compression().empty()) c.compression = r.compression();
  c.topics.assign(r.topics().begin(), r.topics().end());
  c.split_size_mb = r.split_size_mb();
  c.split_duration_s = r.split_duration_s();
  c.chunk_kb = r.chunk_kb();
  c.chunk_ms = r.chunk_ms();
  return c;
}

/// Starts `dofc record --join OUT --out OUT/recording.mcap --expect-pairs n …` in `group` as
/// node "recorder" (log OUT/recorder.log) unless `config.disabled`. `join` are the
/// --domain/--partition arguments every node gets. Returns true when a recorder was started:
/// then pass `--expect-recorder` to the plant so the loop starts only once the recorder has
/// matched every writer (nothing of the run is missing from the file). Of `join` only
/// --domain/--partition/--all-interfaces are passed on (the recorder never injects faults).
/// @throws std::runtime_error from ProcessGroup::Spawn.
bool SpawnRecorder(nodes::ProcessGroup& group, const std::string& self, const std::string& out,
                   const std::vector<std::string>& join, size_t pairs,
                   const RecorderLaunchConfig& config);

/// The report's `recording` key after the run: file, files, encoding, per-topic counts and the
/// three loss figures (lost_in_dds, dropped_by_recorder, injected), totals, and where
/// `injected` came from. Re-reads the nodes' summaries for `injected` (they are complete only
/// after every node exited) and updates the sidecar OUT/recording.json with them. When the
/// recorder left no sidecar: {"file": …, "error": "…"} (and {"disabled": true} if disabled).
nlohmann::json RecordingReport(const std::string& out, const RecorderLaunchConfig& config);

}  // namespace dofc::recorder
