#include "transport/topics.hpp"

#include <stdexcept>
#include <string>

namespace dofc::transport {
namespace {

void RequireDepth(int32_t depth, const char* what) {
  if (depth < 1) {
    throw std::invalid_argument(std::string(what) + ": history depth must be >= 1, got " +
                                std::to_string(depth));
  }
}

// Reliable, volatile, keep-last(depth): the cycle topics.
Qos CycleQos(int32_t depth, const char* what) {
  RequireDepth(depth, what);
  Qos qos;
  // max_blocking_time only matters if resource limits were ever hit; keep-last never blocks on
  // history, so the value is a bound, not an expected wait.
  dds_qset_reliability(qos.get(), DDS_RELIABILITY_RELIABLE, DDS_MSECS(10));
  dds_qset_durability(qos.get(), DDS_DURABILITY_VOLATILE);
  dds_qset_history(qos.get(), DDS_HISTORY_KEEP_LAST, depth);
  return qos;
}

}  // namespace

std::string StationPartition(const std::string& run_partition, int station) {
  return run_partition + "/station-" + std::to_string(station);
}
std::string StationPartitionPattern(const std::string& run_partition) {
  return run_partition + "/station-*";
}
std::string AnyStationPartition(const std::string& run_partition) {
  return run_partition + "/station-any";
}
std::string NoStationPartition(const std::string& run_partition) {
  return run_partition + "/station-none";
}

Qos SensorQos(int32_t depth) { return CycleQos(depth, "SensorQos"); }
Qos MeasurementQos(int32_t depth) { return CycleQos(depth, "MeasurementQos"); }
Qos CommandQos(int32_t depth) { return CycleQos(depth, "CommandQos"); }

Qos GainQos() {
  Qos qos;
  dds_qset_reliability(qos.get(), DDS_RELIABILITY_RELIABLE, DDS_MSECS(100));
  // Transient-local: the coordinator's writer keeps the newest row per station for readers
  // that join later (a restarted pair). No durability service is involved.
  dds_qset_durability(qos.get(), DDS_DURABILITY_TRANSIENT_LOCAL);
  dds_qset_history(qos.get(), DDS_HISTORY_KEEP_LAST, 1);
  return qos;
}

Qos StatusQos(std::chrono::nanoseconds lease) {
  if (lease.count() <= 0) {
    throw std::invalid_argument("StatusQos: liveliness lease must be > 0 ns, got " +
                                std::to_string(lease.count()));
  }
  Qos qos;
  dds_qset_reliability(qos.get(), DDS_RELIABILITY_RELIABLE, DDS_MSECS(100));
  dds_qset_durability(qos.get(), DDS_DURABILITY_TRANSIENT_LOCAL);
  dds_qset_history(qos.get(), DDS_HISTORY_KEEP_LAST, 1);
  // Automatic: Cyclone asserts it for the writer as long as the process's DDS threads run; the
  // peer notices a dead process once the lease expires without a heartbeat/PMD message.
  dds_qset_liveliness(qos.get(), DDS_LIVELINESS_AUTOMATIC, lease.count());
  return qos;
}

Qos StatusReaderQos(std::chrono::nanoseconds lease) {
  Qos qos = StatusQos(lease);
  dds_qset_history(qos.get(), DDS_HISTORY_KEEP_LAST, kStatusReaderHistoryDepth);
  return qos;
}

Qos PlantStateQos(int32_t depth) {
  RequireDepth(depth, "PlantStateQos");
  Qos qos;
  dds_qset_reliability(qos.get(), DDS_RELIABILITY_RELIABLE, DDS_MSECS(10));
  dds_qset_durability(qos.get(), DDS_DURABILITY_VOLATILE);
  dds_qset_history(qos.get(), DDS_HISTORY_KEEP_LAST, depth);
  return qos;
}

}  // namespace dofc::transport
