#include "recorder/recorder_node.hpp"

#include <signal.h>

#include <atomic>
#include <utility>
#include <vector>

#include "recorder/recorder_loop.hpp"
#include "recorder/recorder_setup.hpp"
#include "testbed/node_common.hpp"

namespace dofc::recorder {
namespace {

std::atomic<bool> g_snapshot{false};
void OnSnapshotSignal(int) { g_snapshot.store(true); }

}  // namespace

int RunRecorder(const RecorderOptions& o) {
  nodes::InstallStopHandlers();
  nodes::InstallSignalHandler(OnSnapshotSignal, {SIGUSR1});

  const RecorderRun run = ResolveRun(o);
  std::vector<const TopicCodec*> topics = SelectTopics(o);
  RecordingFileOptions file = RecordingFileOptionsFrom(o);
  RecorderLoop recorder(o, run, std::move(topics), std::move(file));
  recorder.Run(g_snapshot);
  return recorder.Finish();
}

}  // namespace dofc::recorder
