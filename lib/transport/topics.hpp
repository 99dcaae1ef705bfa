#pragma once

#include <dds/dds.h>

#include <chrono>
#include <cstdint>
#include <string>

#include "dofc.h"  // idlc-generated wire types (idl/dofc.idl)
#include "transport/qos.hpp"
#include "transport/topic_names.hpp"  // kSensorTopic, ..., kAllTopics

namespace dofc::transport {

/// Commands and measurements are published per station, in the partition
/// "<run partition>/station-<i>": a pair subscribes to the stations its gain row needs (its
/// neighbours in the communication graph), so a step costs deliveries per edge, not n(n - 1);
/// and DDS
/// Security's access control (which grants topics and partitions, not keys) can allow only
/// pair i to command station i. Every command reader subscribes to all of them through the
/// pattern "<run partition>/station-*". Precondition: station >= 1.
std::string StationPartition(const std::string& run_partition, int station);
/// "<run partition>/station-*": where command readers subscribe, and measurement readers that
/// listen to every station (the recorder; a pair without --listen-to).
std::string StationPartitionPattern(const std::string& run_partition);
/// "<run partition>/station-any": where a command writer not bound to one station publishes
/// (bag play, tools); no secure run grants it.
std::string AnyStationPartition(const std::string& run_partition);
/// "<run partition>/station-none": a partition no writer publishes in, for a reader that must
/// match nobody (a pair that listens to no other station).
std::string NoStationPartition(const std::string& run_partition);

/// How a cycle topic's reader on the loop's critical path (a pair's sensor and peers readers,
/// the plant's command reader) asks for its data. The writers are always reliable, so readers
/// that need repair (the recorder, lockstep) get it from the same writers.
/// - kReliable: lost packets are repaired. Lockstep needs it: a lost sample stalls the loop.
/// - kBestEffort: no repair, and no acknowledgement traffic. Realtime uses it: a repaired sample
///   arrives a heartbeat round (milliseconds) after its step's deadline, when the data-age
///   rule already holds the previous value, while the acknowledgements of a reliable reader
///   double the datagrams per step (each wakes the writer's receive thread). A packet that the
///   network loses shows as a missing or held term, as injected loss does.
enum class CycleReliability { kReliable, kBestEffort };

/// Per-key history of the cycle topics (sensor, measurement, command): the newest sample of a
/// station is the only one worth acting on.
inline constexpr int32_t kCycleHistoryDepth = 1;
/// Per-key history of the pairs' cycle writers (measurement, command). Readers on the control
/// path still keep only the newest sample; the writer keeps more so that a reliable reader that
/// lags (the recorder under load) gets a lost packet repaired instead of losing step k because
/// step k+1 was written before k was acknowledged (a 1599-of-1600 recording). Cyclone frees
/// acknowledged samples at once, so the depth costs memory only while a reader lags, and one
/// key x 64 samples (about 4 kB) stays under Cyclone's initial WHC high-water mark (30 kB):
/// the writer is never throttled by a lagging recorder. The plant's sensor writer has n keys:
/// SensorWriterHistoryDepth.
inline constexpr int32_t kCycleWriterHistoryDepth = 64;
/// Samples the plant's sensor writer keeps over all its n keys for a lagging reliable reader
/// (the recorder): 256 samples of about 64 bytes, 16 kB, half Cyclone's initial WHC
/// high-water mark, so the plant is never throttled by the recorder either.
inline constexpr int32_t kSensorWriterHistorySamples = 256;
/// Per-key history of the plant's sensor writer for `stations` pairs: kSensorWriterHistorySamples
/// / stations, at least 1 and at most kCycleWriterHistoryDepth (64 at n <= 4, 8 at n = 32). With
/// depth 1, step k of a station was gone from the writer once k+1 was written, so a packet to
/// the recorder lost under load could not be repaired (a recording with a sensor sample missing).
/// Precondition: stations >= 1.
constexpr int32_t SensorWriterHistoryDepth(int stations) {
  const int32_t depth = kSensorWriterHistorySamples / (stations < 1 ? 1 : stations);
  return depth < 1 ? 1 : depth > kCycleWriterHistoryDepth ? kCycleWriterHistoryDepth : depth;
}
/// Per-key history of the cycle topics' validating readers (InjectingReader): the key's
/// history is shared by all writers of the key, so with depth 1 one forged sample of a second
/// writer would displace the pinned writer's sample before the node takes (and refuses) it;
/// the node takes everything each cycle and acts on the newest accepted step anyway.
inline constexpr int32_t kCycleReaderHistoryDepth = 8;
/// Liveliness lease of dofc/status writers and readers [ns]: a node that stops (crash, SIGKILL,
/// hang of its DDS threads) is reported not alive within about one lease.
inline constexpr std::chrono::nanoseconds kDefaultStatusLease = std::chrono::seconds(1);
/// History of dofc/plant_state: 8192 samples = 8 s at 1 kHz of recorder lag before anything is
/// dropped.
inline constexpr int32_t kPlantStateHistoryDepth = 8192;

// QoS per topic. Writers and readers of one topic use the same function (and, for depth/lease
// parameters, compatible values: a reader's requested lease must be >= the writer's offered one).
// All throw TransportError if Cyclone cannot allocate the QoS and std::invalid_argument for a
// depth < 1 or a lease <= 0.

/// dofc/sensor (plant -> pair): RELIABLE, KEEP_LAST(depth) per station, VOLATILE.
/// Reliable because in lockstep a lost sample stalls the loop (the plant waits for the command
/// answering it); keep-last because a newer sample of the same station supersedes an older one,
/// so a slow reader gets fresh data instead of a backlog, and the writer never blocks on it.
/// Volatile: a sample from before a reader joined is stale by definition.
Qos SensorQos(int32_t depth = kCycleHistoryDepth);

/// dofc/measurement (pair -> peers): same as sensor and for the same reasons; a peer that
/// misses step k of station j uses the newest it has and reports fewer `terms_used`.
Qos MeasurementQos(int32_t depth = kCycleHistoryDepth);

/// dofc/command (pair -> plant): same as sensor. In lockstep the plant must not lose a command:
/// reliability repairs packet loss, and depth 1 suffices because pair i writes command k+1 only
/// after sensor k+1, which the plant publishes only after taking every command k. In realtime
/// mode the plant holds the newest command (zero-order hold), so older ones are worthless.
Qos CommandQos(int32_t depth = kCycleHistoryDepth);

/// dofc/gain (coordinator -> pairs): RELIABLE, TRANSIENT_LOCAL, KEEP_LAST(1) per station.
/// Every pair must get its row, including a pair that (re)starts after the coordinator
/// published: the writer keeps the newest row per station for late joiners. Only the newest
/// epoch matters, so depth 1.
Qos GainQos();

/// dofc/status (every node): RELIABLE, TRANSIENT_LOCAL, KEEP_LAST(1) per node name, liveliness
/// AUTOMATIC with `lease`. A late-joining launcher/recorder sees each node's last state; a dead
/// node's writer loses liveliness after `lease` (reader: liveliness-changed status, and the
/// instance becomes NOT_ALIVE_NO_WRITERS).
Qos StatusQos(std::chrono::nanoseconds lease = kDefaultStatusLease);
/// Per-name history of the nodes' dofc/status readers (plant, coordinator, pairs, launcher).
/// The instance of a node name is shared by every writer of the name, so with the writers'
/// depth 1 a forged status could displace the node's real one (its final DONE included) before
/// the reader takes it, or the real one the forged before it is refused. The readers take all
/// of it each cycle and act on each accepted sample in order; 8 samples are 40 ms of the
/// plant's statuses at their fastest (one per 5 ms), against the launcher's 2 ms polls.
inline constexpr int32_t kStatusReaderHistoryDepth = 8;
/// StatusQos(lease) with KEEP_LAST(kStatusReaderHistoryDepth): WireTopic<NodeStatus>'s reader
/// QoS, so every Reader<dofc_wire_NodeStatus>(participant) has it (the topic itself keeps
/// StatusQos). @throws as StatusQos.
Qos StatusReaderQos(std::chrono::nanoseconds lease = kDefaultStatusLease);

/// dofc/plant_state (plant -> recorder/analysis): RELIABLE, KEEP_LAST(depth), VOLATILE.
/// The recorder must not miss a step: reliable with a deep history absorbs `depth` samples of
/// recorder lag without loss, yet (unlike KEEP_ALL) a stalled recorder can never block the
/// plant's cycle; a recorder that falls further behind loses the oldest samples, which shows as
/// step gaps and in the sample-lost status.
Qos PlantStateQos(int32_t depth = kPlantStateHistoryDepth);

/// Static description of one wire type: topic name, type descriptor, default QoS and whether
/// the C struct is flat (no sequences/unbounded strings, so a plain struct copy is a deep copy).
template <class T>
struct WireTopic;

template <>
struct WireTopic<dofc_wire_SensorSample> {
  static constexpr const char* kName = kSensorTopic;
  static constexpr bool kFlat = true;
  static const dds_topic_descriptor_t* descriptor() { return &dofc_wire_SensorSample_desc; }
  static Qos DefaultQos() { return SensorQos(); }
  static Qos WriterQos() { return DefaultQos(); }
};

template <>
struct WireTopic<dofc_wire_Measurement> {
  static constexpr const char* kName = kMeasurementTopic;
  static constexpr bool kFlat = true;
  static const dds_topic_descriptor_t* descriptor() { return &dofc_wire_Measurement_desc; }
  static Qos DefaultQos() { return MeasurementQos(); }
  static Qos WriterQos() { return MeasurementQos(kCycleWriterHistoryDepth); }
};

template <>
struct WireTopic<dofc_wire_Command> {
  static constexpr const char* kName = kCommandTopic;
  static constexpr bool kFlat = true;
  static const dds_topic_descriptor_t* descriptor() { return &dofc_wire_Command_desc; }
  static Qos DefaultQos() { return CommandQos(); }
  static Qos WriterQos() { return CommandQos(kCycleWriterHistoryDepth); }
};

template <>
struct WireTopic<dofc_wire_GainRow> {
  static constexpr const char* kName = kGainTopic;
  static constexpr bool kFlat = false;  // three sequences
  static const dds_topic_descriptor_t* descriptor() { return &dofc_wire_GainRow_desc; }
  static Qos DefaultQos() { return GainQos(); }
  static Qos WriterQos() { return DefaultQos(); }
};

template <>
struct WireTopic<dofc_wire_NodeStatus> {
  static constexpr const char* kName = kStatusTopic;
  static constexpr bool kFlat = true;  // bounded strings are inline char arrays
  static const dds_topic_descriptor_t* descriptor() { return &dofc_wire_NodeStatus_desc; }
  static Qos DefaultQos() { return StatusQos(); }
  static Qos WriterQos() { return DefaultQos(); }
  static Qos ReaderQos() { return StatusReaderQos(); }  // deeper per-name history
};

template <>
struct WireTopic<dofc_wire_PlantState> {
  static constexpr const char* kName = kPlantStateTopic;
  static constexpr bool kFlat = false;  // three sequences
  static const dds_topic_descriptor_t* descriptor() { return &dofc_wire_PlantState_desc; }
  static Qos DefaultQos() { return PlantStateQos(); }
  static Qos WriterQos() { return DefaultQos(); }
};

/// True for wire types whose samples may be copied as plain structs (see WireTopic::kFlat).
template <class T>
concept FlatWireType = requires {
  WireTopic<T>::kFlat;
}
&&WireTopic<T>::kFlat;

}  // namespace dofc::transport
