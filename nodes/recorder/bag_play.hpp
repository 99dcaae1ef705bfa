#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace dofc::recorder {

/// `dofc bag play` options. Every field has a default.
struct PlayOptions {
  std::string file;
  double rate = 1.0;                ///< playback speed: 2 = twice as fast; must be > 0
  std::vector<std::string> topics;  ///< empty: every dofc topic in the file
  double start_s = 0.0;             ///< from this log time, s after the first message
  double end_s = -1.0;              ///< up to this one; < 0: the end
  int64_t domain_id = -1;           ///< -1: $DOFC_DOMAIN, else 0
  std::string partition;            ///< empty: $DOFC_PARTITION, else ""
  bool all_interfaces = false;
  /// Before the first message, wait up to this long [s] until every played topic has
  /// `min_readers` matched readers (so nothing is published into the void). Default 5.
  double wait_readers_s = 5.0;
  /// Readers each played topic must have matched before the first message. Default 1.
  uint32_t min_readers = 1;
  /// Lockstep replay: ignore the timing; before the first sensor sample of step k + 1, wait
  /// (at most `gate_timeout_s`) until every matched dofc/command writer has published its
  /// command of step k, as the plant does in a lockstep run. Makes replaying into `sa` nodes
  /// deterministic whatever the machine load. dofc/command itself is then not played.
  bool lockstep = false;
  double gate_timeout_s = 5.0;
};

/// Republishes the recorded messages on DDS with the original spacing of their log times
/// (divided by `rate`), each with the nodes' own QoS of its topic; cdr channels are decoded
/// from their bytes, protobuf channels from the mirror. Waits for acknowledgements at the end.
/// Returns 0. @throws model::InputError for bad options, record::RecordError for the file.
int RunBagPlay(const PlayOptions& options);

}  // namespace dofc::recorder
