#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace dofc::recorder {

/// `dofc record` options. Every field has a default.
struct RecorderOptions {
  /// A testbed output directory: its run.json gives domain, partition and stations; the file
  /// goes to DIR/recording.mcap unless `out` is set. Empty: use domain/partition below.
  std::string join_dir;
  int64_t domain_id = -1;  ///< -1: from --join, else $DOFC_DOMAIN, else 0
  std::string partition;   ///< empty: from --join, else $DOFC_PARTITION, else ""
  bool all_interfaces = false;
  std::string interface_address;      ///< --interface: bind to this IPv4 address (multi-host).
  std::vector<std::string> peers;     ///< --peers: unicast discovery peers.
  std::string secure_dir;             ///< --secure: DDS Security material (identity "recorder").
  std::vector<std::string> topics;    ///< empty: every dofc topic
  std::string out;                    ///< default DIR/recording.mcap or ./recording.mcap
  std::string encoding = "protobuf";  ///< protobuf | cdr
  std::string compression = "zstd";   ///< zstd | lz4 | none
  double chunk_kb = 1024.0;           ///< chunk size [KiB]
  /// A chunk is closed (and written to the OS) once it has been open this long [ms], or at
  /// chunk_kb, whichever comes first: what a SIGKILL can lose. Must be > 0. Default 250.
  double chunk_ms = 250.0;
  double split_size_mb = 0.0;     ///< 0: one file
  double split_duration_s = 0.0;  ///< 0: one file
  double snapshot_s = 0.0;        ///< > 0: snapshot mode
  double buffer_mb = 512.0;       ///< recorder queue bound [MiB]
  /// Pairs expected (READY once every reader matched its writers); -1: from run.json
  /// `stations`, else not waited for (READY at once).
  int expect_pairs = -1;
  double ready_timeout_s = 60.0;  ///< Wait this long for the writers, then record anyway.
  double drain_s = 1.5;           ///< After the plant's DONE, keep taking this long at most.
  /// Stop by itself after this long [s] (0: only on the plant's DONE or a signal).
  double max_duration_s = 0.0;
};

/// Records every selected dofc topic to MCAP until the plant reports NODE_DONE (or SIGINT /
/// SIGTERM / max_duration), then writes the summary and the sidecar JSON (<stem>.json: counts
/// and losses per topic). Publishes NodeStatus "recorder": READY once matched. SIGUSR1 (or a
/// dofc/status sample with state FAILED or detail "snapshot…") writes a snapshot in snapshot
/// mode. Returns 0, or 1 if the file could not be written.
/// @throws model::InputError for bad options (unknown topic, missing run.json, bad encoding).
int RunRecorder(const RecorderOptions& options);

}  // namespace dofc::recorder
