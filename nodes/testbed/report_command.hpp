#pragma once

#include <string>

namespace dofc::nodes {

/// `dofc report DIR`: rebuilds report.json and report.html of a testbed run directory from the
/// files the nodes streamed there (run.json, scenario, faults.json, nodes.json, plant.json,
/// trajectory.csv, sa-*.json, coordinator.json, the recording), also when the launcher was
/// killed: without plant.json (the plant dies with the launcher) the verdict is "interrupted"
/// and says how many rows trajectory.csv holds; nodes' exit codes and the launcher's fault
/// events are taken from an earlier report.json when there is one, else null with a note.
/// Returns 0 (verdict decaying/at rest/not decaying), 4 (diverged/interlocked) or 1
/// (interrupted: the run is incomplete), and prints the summary unless `quiet`.
/// @throws model::InputError naming the file when DIR is not a run directory.
int RebuildReport(const std::string& dir, bool quiet);

}  // namespace dofc::nodes
