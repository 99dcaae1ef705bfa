// Multi-process data exchange over real Cyclone DDS on loopback: a forked child is one node,
// the test process another.

#include <gtest/gtest.h>

#include <algorithm>
#include <cstring>
#include <functional>
#include <set>
#include <string>
#include <vector>

#include "test_support.hpp"
#include "transport/clock.hpp"
#include "transport/endpoint.hpp"
#include "transport/participant.hpp"
#include "transport/topics.hpp"
#include "transport/wait_set.hpp"

namespace dofc::transport {
namespace {

using test_support::After;
using test_support::ChildProcess;
using test_support::Clock;
using test_support::Pipe;
using test_support::UniqueOptions;
using namespace std::chrono_literals;

class TransportExchangeTest : public test_support::ForkingTest {};

constexpr uint32_t kStations = 3;
constexpr int64_t kSteps = 500;

double Rate(int64_t k, uint32_t s) { return 0.001 * static_cast<double>(k) + s; }
double Displacement(int64_t k, uint32_t s) { return -1e-6 * static_cast<double>(k) * s; }
double Force(int64_t k, uint32_t s) { return 1.5 * static_cast<double>(k) - s; }

// A source time stamped by another process on this host a moment ago.
bool Plausible(int64_t source_time_ns) {
  const int64_t age = NowRealtimeNs() - source_time_ns;
  return age >= -1'000'000 && age < 30'000'000'000;
}

// Lockstep, as the testbed runs it: the child (plant) publishes the sensor samples of step k
// for every station and waits for every command and measurement of step k before step k+1;
// the test process answers as the three pairs. 500 steps x 3 stations, no loss allowed.
TEST_F(TransportExchangeTest, LockstepSensorCommandMeasurementAcrossProcesses) {
  const TransportOptions options = UniqueOptions("lockstep");
  ChildProcess plant([&]() -> int {
    Participant p(options);
    Writer<dofc_wire_SensorSample> sensor(p);
    Reader<dofc_wire_Command> command(p);
    Reader<dofc_wire_Measurement> measurement(p);
    WaitSet ws(p);
    ws.Attach(command);
    ws.Attach(measurement);
    DOFC_CHILD_CHECK(WaitForMatched(sensor, 1, After(20s)), 10, "sensor writer matched");
    DOFC_CHILD_CHECK(WaitForMatched(command, 1, After(20s)), 11, "command reader matched");
    DOFC_CHILD_CHECK(WaitForMatched(measurement, 1, After(20s)), 12, "measurement matched");
    std::vector<dofc_wire_Command> commands;
    std::vector<dofc_wire_Measurement> measurements;
    commands.reserve(64);
    measurements.reserve(64);
    for (int64_t k = 0; k < kSteps; ++k) {
      for (uint32_t s = 1; s <= kStations; ++s) {
        const dofc_wire_SensorSample sample{s, k, NowRealtimeNs(), Rate(k, s), Displacement(k, s)};
        const dds_return_t rc = sensor.Write(sample);
        DOFC_CHILD_CHECK(rc == DDS_RETCODE_OK, 13, "write sensor step {}: {}", k, rc);
      }
      std::set<uint32_t> got_command, got_measurement;
      const auto deadline = After(10s);
      while (got_command.size() < kStations || got_measurement.size() < kStations) {
        DOFC_CHILD_CHECK(ws.Wait(deadline - Clock::now()), 14,
                         "step {}: {} commands, {} measurements by the deadline", k,
                         got_command.size(), got_measurement.size());
        command.Take(commands, 64);
        for (const auto& c : commands) {
          DOFC_CHILD_CHECK(c.step == k && c.station >= 1 && c.station <= kStations, 15,
                           "command step {} station {} during step {}", c.step, c.station, k);
          DOFC_CHILD_CHECK(got_command.insert(c.station).second, 16, "duplicate command");
          DOFC_CHILD_CHECK(c.force == Force(k, c.station) && c.epoch == 7 &&
                               c.terms_used == kStations && Plausible(c.source_time_ns) &&
                               c.sample_time_ns > 0 && c.sample_time_ns <= c.source_time_ns,
                           17, "command fields at step {}", k);
        }
        measurement.Take(measurements, 64);
        for (const auto& m : measurements) {
          DOFC_CHILD_CHECK(m.step == k && m.station >= 1 && m.station <= kStations, 18,
                           "measurement step {} station {} during step {}", m.step, m.station,
                           k);
          DOFC_CHILD_CHECK(got_measurement.insert(m.station).second, 19, "duplicate measurement");
          DOFC_CHILD_CHECK(m.rate == Rate(k, m.station) &&
                               m.displacement == Displacement(k, m.station) &&
                               Plausible(m.source_time_ns) && m.sample_time_ns > 0,
                           20, "measurement fields at step {}", k);
        }
      }
    }
    DOFC_CHILD_CHECK(command.SampleLost().total_count == 0, 21, "command samples lost");
    DOFC_CHILD_CHECK(measurement.SampleLost().total_count == 0, 22, "measurement lost");
    DOFC_CHILD_CHECK(command.SampleRejected().total_count == 0, 23, "commands rejected");
    return 0;
  });

  Participant p(options);
  Reader<dofc_wire_SensorSample> sensor(p);
  Writer<dofc_wire_Command> command(p);
  Writer<dofc_wire_Measurement> measurement(p);
  WaitSet ws(p);
  ws.Attach(sensor);
  ASSERT_TRUE(WaitForMatched(sensor, 1, After(20s)));
  ASSERT_TRUE(WaitForMatched(command, 1, After(20s)));
  ASSERT_TRUE(WaitForMatched(measurement, 1, After(20s)));

  std::vector<dofc_wire_SensorSample> samples;
  samples.reserve(64);
  int64_t received = 0;
  Clock::time_point t_first{};
  for (int64_t k = 0; k < kSteps; ++k) {
    if (k == 1) t_first = Clock::now();  // step 0 includes the child's matching
    std::set<uint32_t> got;
    const auto deadline = After(10s);
    while (got.size() < kStations) {
      ASSERT_TRUE(ws.Wait(deadline - Clock::now()))
          << "step " << k << ": " << got.size() << " sensor samples by the deadline";
      sensor.Take(samples, 64);
      for (const auto& s : samples) {
        ASSERT_EQ(s.step, k);
        ASSERT_TRUE(s.station >= 1 && s.station <= kStations) << s.station;
        ASSERT_TRUE(got.insert(s.station).second) << "duplicate station " << s.station;
        EXPECT_EQ(s.rate, Rate(k, s.station));
        EXPECT_EQ(s.displacement, Displacement(k, s.station));
        EXPECT_TRUE(Plausible(s.source_time_ns)) << s.source_time_ns;
        ++received;
        const dofc_wire_Measurement m{s.station, k,      NowRealtimeNs(), s.source_time_ns,
                                      k,         s.rate, s.displacement};
        ASSERT_EQ(measurement.Write(m), DDS_RETCODE_OK);
        const dofc_wire_Command c{s.station, k,         NowRealtimeNs(),    s.source_time_ns,
                                  k,         7,         kStations,          Force(k, s.station)};
        ASSERT_EQ(command.Write(c), DDS_RETCODE_OK);
      }
    }
  }
  const auto per_step_us =
      std::chrono::duration_cast<std::chrono::microseconds>(Clock::now() - t_first).count() /
      (kSteps - 1);
  std::printf("lockstep round trip: %lld us per step (%u stations)\n",
              static_cast<long long>(per_step_us), kStations);
  RecordProperty("lockstep_us_per_step", static_cast<int>(per_step_us));
  EXPECT_EQ(received, kSteps * kStations);
  EXPECT_EQ(plant.Wait(After(30s)), 0) << "child (plant) failed; see its stderr above";
  EXPECT_EQ(sensor.SampleLost().total_count, 0u);
  EXPECT_EQ(sensor.SampleRejected().total_count, 0u);
  EXPECT_EQ(sensor.last_error(), DDS_RETCODE_OK);
}

// Owning storage behind the sequences of a GainRow / PlantState to be written.
struct RowData {
  std::vector<uint32_t> stations;
  std::vector<double> rate, displacement;
};

template <class V>
auto Seq(V& v) {
  using E = typename V::value_type;
  if constexpr (std::is_same_v<E, uint32_t>) {
    return dds_sequence_uint32{static_cast<uint32_t>(v.size()), static_cast<uint32_t>(v.size()),
                               v.data(), false};
  } else {
    return dds_sequence_double{static_cast<uint32_t>(v.size()), static_cast<uint32_t>(v.size()),
                               v.data(), false};
  }
}

RowData MakeRow(uint32_t station, uint32_t epoch) {
  RowData d;
  for (uint32_t i = 0; i < station; ++i) {
    d.stations.push_back(i + 1);
    d.rate.push_back(station + 0.5 * i + 1000.0 * epoch);
    d.displacement.push_back(-(static_cast<double>(station) * i) - epoch);
  }
  return d;
}

void ExpectRow(const dofc_wire_GainRow& row, uint32_t epoch) {
  const RowData want = MakeRow(row.station, epoch);
  EXPECT_EQ(row.epoch, epoch);
  EXPECT_EQ(row.activation_step, 100 + row.station + epoch);
  ASSERT_EQ(row.stations._length, want.stations.size());
  ASSERT_EQ(row.rate_gain._length, want.rate.size());
  ASSERT_EQ(row.displacement_gain._length, want.displacement.size());
  for (size_t i = 0; i < want.stations.size(); ++i) {
    EXPECT_EQ(row.stations._buffer[i], want.stations[i]);
    EXPECT_EQ(row.rate_gain._buffer[i], want.rate[i]);
    EXPECT_EQ(row.displacement_gain._buffer[i], want.displacement[i]);
  }
}

dds_return_t WriteRow(Writer<dofc_wire_GainRow>& writer, uint32_t station, uint32_t epoch) {
  RowData d = MakeRow(station, epoch);
  const dofc_wire_GainRow row{station, epoch, 100 + station + epoch, Seq(d.stations), Seq(d.rate),
                              Seq(d.displacement)};
  return writer.Write(row);
}

struct StateData {
  std::vector<double> x, v, f;
};

StateData MakeState(int64_t k) {
  // Lengths vary (including empty force) and step 250 carries a large, fragmented sample.
  const size_t r = k == 250 ? 3000 : 1 + static_cast<size_t>(k % 12);
  StateData d;
  for (size_t i = 0; i < r; ++i) {
    d.x.push_back(static_cast<double>(k) + 0.1 * static_cast<double>(i));
    d.v.push_back(-static_cast<double>(k) - 0.01 * static_cast<double>(i));
  }
  for (size_t j = 0; j < static_cast<size_t>(k % 5); ++j) {
    d.f.push_back(1000.0 * static_cast<double>(j) + static_cast<double>(k));
  }
  return d;
}

// GainRow and PlantState carry sequences: every element must arrive; reliable topics lose
// nothing (40 rows, 500 plant states written as fast as possible).
TEST_F(TransportExchangeTest, SequencesArriveIntactAndNothingIsLost) {
  constexpr uint32_t kRows = 40;
  const TransportOptions options = UniqueOptions("sequences");
  ChildProcess coordinator_and_plant([&]() -> int {
    Participant p(options);
    Writer<dofc_wire_GainRow> gain(p);
    Writer<dofc_wire_PlantState> state(p);
    DOFC_CHILD_CHECK(WaitForMatched(gain, 1, After(20s)), 10, "gain writer matched");
    DOFC_CHILD_CHECK(WaitForMatched(state, 1, After(20s)), 11, "state writer matched");
    for (uint32_t s = 1; s <= kRows; ++s) {
      const dds_return_t rc = WriteRow(gain, s, 7);
      DOFC_CHILD_CHECK(rc == DDS_RETCODE_OK, 12, "write row {}: {}", s, rc);
    }
    for (int64_t k = 0; k < kSteps; ++k) {
      StateData d = MakeState(k);
      const dofc_wire_PlantState ps{k,        1e-3 * static_cast<double>(k), NowRealtimeNs(),
                                    1.0 / static_cast<double>(k + 1),  Seq(d.x), Seq(d.v),
                                    Seq(d.f)};
      const dds_return_t rc = state.Write(ps);
      DOFC_CHILD_CHECK(rc == DDS_RETCODE_OK, 13, "write state {}: {}", k, rc);
    }
    DOFC_CHILD_CHECK(gain.WaitForAcks(20s) == DDS_RETCODE_OK, 14, "gain acks");
    DOFC_CHILD_CHECK(state.WaitForAcks(20s) == DDS_RETCODE_OK, 15, "state acks");
    return 0;
  });

  Participant p(options);
  Reader<dofc_wire_GainRow> gain(p);
  Reader<dofc_wire_PlantState> state(p);
  WaitSet ws(p);
  ws.Attach(gain);
  ws.Attach(state);
  std::vector<Sample<dofc_wire_GainRow>> rows, row_batch;
  std::vector<Sample<dofc_wire_PlantState>> states, state_batch;
  const auto deadline = After(30s);
  while (rows.size() < kRows || states.size() < static_cast<size_t>(kSteps)) {
    ASSERT_TRUE(ws.Wait(deadline - Clock::now()))
        << rows.size() << " rows, " << states.size() << " states by the deadline";
    gain.Take(row_batch, 16);
    for (auto& r : row_batch) rows.push_back(std::move(r));
    state.Take(state_batch, 100);
    for (auto& s : state_batch) states.push_back(std::move(s));
  }
  EXPECT_EQ(coordinator_and_plant.Wait(After(30s)), 0) << "child failed; see its stderr above";

  ASSERT_EQ(rows.size(), kRows);
  std::set<uint32_t> stations;
  for (const auto& r : rows) {
    stations.insert(r->station);
    ExpectRow(r.value(), 7);
    EXPECT_TRUE(r.info().valid_data);
  }
  EXPECT_EQ(stations.size(), kRows);

  ASSERT_EQ(states.size(), static_cast<size_t>(kSteps));
  for (int64_t k = 0; k < kSteps; ++k) {
    const dofc_wire_PlantState& ps = states[static_cast<size_t>(k)].value();
    ASSERT_EQ(ps.step, k) << "plant states out of order or missing";
    EXPECT_EQ(ps.time_s, 1e-3 * static_cast<double>(k));
    EXPECT_EQ(ps.energy, 1.0 / static_cast<double>(k + 1));
    EXPECT_TRUE(Plausible(ps.source_time_ns));
    const StateData want = MakeState(k);
    ASSERT_EQ(ps.modal_displacement._length, want.x.size());
    ASSERT_EQ(ps.modal_velocity._length, want.v.size());
    ASSERT_EQ(ps.force._length, want.f.size());
    EXPECT_TRUE(std::equal(want.x.begin(), want.x.end(), ps.modal_displacement._buffer));
    EXPECT_TRUE(std::equal(want.v.begin(), want.v.end(), ps.modal_velocity._buffer));
    EXPECT_TRUE(std::equal(want.f.begin(), want.f.end(), ps.force._buffer));
  }
  EXPECT_EQ(gain.SampleLost().total_count, 0u);
  EXPECT_EQ(state.SampleLost().total_count, 0u);
  EXPECT_EQ(state.SampleRejected().total_count, 0u);
  EXPECT_EQ(state.last_error(), DDS_RETCODE_OK);
}

// dofc/gain is transient-local: a pair that starts after the coordinator published still gets
// its row, and only the newest epoch (keep-last 1 per station).
TEST_F(TransportExchangeTest, TransientLocalGainReachesLateJoiner) {
  const TransportOptions options = UniqueOptions("late");
  Pipe written, done;
  ChildProcess coordinator([&]() -> int {
    Participant p(options);
    Writer<dofc_wire_GainRow> gain(p);
    for (uint32_t epoch = 1; epoch <= 2; ++epoch) {
      for (uint32_t s = 1; s <= kStations; ++s) {
        const dds_return_t rc = WriteRow(gain, s, epoch);
        DOFC_CHILD_CHECK(rc == DDS_RETCODE_OK, 10, "write row {} epoch {}: {}", s, epoch, rc);
      }
    }
    written.Send('w');
    // Stay alive (the writer holds the durable data) until the test has read it.
    DOFC_CHILD_CHECK(done.Receive('d', After(40s)), 11, "parent never finished");
    return 0;
  });

  ASSERT_TRUE(written.Receive('w', After(20s))) << "child did not publish";
  // Only now does the reader's participant exist: a late joiner.
  Participant p(options);
  Reader<dofc_wire_GainRow> gain(p);
  WaitSet ws(p);
  ws.Attach(gain);
  std::vector<Sample<dofc_wire_GainRow>> rows, batch;
  const auto deadline = After(20s);
  while (rows.size() < kStations) {
    ASSERT_TRUE(ws.Wait(deadline - Clock::now())) << rows.size() << " rows by the deadline";
    gain.Take(batch, 16);
    for (auto& r : batch) rows.push_back(std::move(r));
  }
  // Anything else (an epoch-1 row) would have been delivered with the durable data already.
  gain.Take(batch, 16);
  EXPECT_TRUE(batch.empty()) << batch.size() << " extra rows";
  std::set<uint32_t> stations;
  for (const auto& r : rows) {
    stations.insert(r->station);
    ExpectRow(r.value(), 2);
  }
  EXPECT_EQ(stations, (std::set<uint32_t>{1, 2, 3}));
  done.Send('d');
  EXPECT_EQ(coordinator.Wait(After(20s)), 0) << "child failed; see its stderr above";
}

// What a reliable reader that keeps everything (the recorder) takes of `count` samples
// (`sample(k)`) that a child writes with `make_writer` while Cyclone drops 30 % of the child's
// outgoing packets (data and heartbeats alike). The writer waits for the acknowledgements every
// 16 samples, so at most 16 are unacknowledged at once: with a writer history deeper than that
// per key, none can be lost; with depth 1, sample k is gone from the writer once k+1 is
// written, and the reader loses it.
template <class T>
std::vector<Sample<T>> ThroughALossyLink(
    const TransportOptions& options, int64_t count,
    const std::function<Writer<T>(Participant&)>& make_writer,
    const std::function<T(int64_t)>& sample,
    const std::function<Reader<T>(Participant&)>& make_reader) {
  TransportOptions lossy = options;
  lossy.config_xml = "<Internal><Test><XmitLossiness>300</XmitLossiness></Test></Internal>";
  ChildProcess writer_process([&]() -> int {
    Participant p(lossy);
    Writer<T> writer = make_writer(p);
    DOFC_CHILD_CHECK(WaitForMatched(writer, 1, After(20s)), 10, "writer matched");
    for (int64_t k = 0; k < count; ++k) {
      DOFC_CHILD_CHECK(writer.Write(sample(k)) == DDS_RETCODE_OK, 11, "write {}", k);
      if (k % 16 == 15) {
        DOFC_CHILD_CHECK(writer.WaitForAcks(20s) == DDS_RETCODE_OK, 12, "acks after {}", k);
      }
    }
    DOFC_CHILD_CHECK(writer.WaitForAcks(20s) == DDS_RETCODE_OK, 13, "final acks");
    return 0;
  });
  Participant p(options);
  Reader<T> reader = make_reader(p);
  WaitSet ws(p);
  ws.Attach(reader);
  std::vector<Sample<T>> got, batch;
  const auto deadline = After(40s);
  while (got.size() < static_cast<size_t>(count) && Clock::now() < deadline) {
    ws.Wait(std::min<Clock::duration>(deadline - Clock::now(), 100ms));
    reader.Take(batch, 64);
    for (auto& c : batch) {
      if (c.info().valid_data) got.push_back(std::move(c));
    }
  }
  EXPECT_EQ(writer_process.Wait(After(30s)), 0) << "child failed; see its stderr above";
  return got;
}

// Every command reaches the recorder although the pair writes step k+1 before step k was
// repaired: the command writer keeps kCycleWriterHistoryDepth samples per key for the repair.
TEST_F(TransportExchangeTest, EveryCommandReachesAKeepAllReaderThroughALossyLink) {
  constexpr int64_t kCommands = 400;
  static_assert(16 < kCycleWriterHistoryDepth);
  const auto got = ThroughALossyLink<dofc_wire_Command>(
      UniqueOptions("lossy"), kCommands,
      [](Participant& p) {
        return Writer<dofc_wire_Command>(p, StationPartition(p.partition(), 1));
      },
      [](int64_t k) { return dofc_wire_Command{1, k, NowRealtimeNs(), 0, k, 1, 1, Force(k, 1)}; },
      [](Participant& p) {
        Qos keep_all = CommandQos();
        dds_qset_history(keep_all.get(), DDS_HISTORY_KEEP_ALL, 0);
        return Reader<dofc_wire_Command>(p, kCommandTopic, &dofc_wire_Command_desc, CommandQos(),
                                         keep_all, {StationPartitionPattern(p.partition())});
      });
  ASSERT_EQ(got.size(), static_cast<size_t>(kCommands)) << "commands lost for a keep-all reader";
  for (int64_t k = 0; k < kCommands; ++k) {
    EXPECT_EQ(got[static_cast<size_t>(k)]->step, k) << "out of order or missing";
    EXPECT_EQ(got[static_cast<size_t>(k)]->force, Force(k, 1));
  }
}

// The plant's sensor writer the same way, two stations a step as in a 2-pair run: it keeps
// SensorWriterHistoryDepth(2) samples per station (depth 1 here loses samples, as a recording
// under load once lost one of 1600).
TEST_F(TransportExchangeTest, EverySensorSampleReachesAKeepAllReaderThroughALossyLink) {
  constexpr int64_t kSamples = 400;  // 200 steps x 2 stations
  static_assert(16 < SensorWriterHistoryDepth(2));
  using Wire = WireTopic<dofc_wire_SensorSample>;
  const auto got = ThroughALossyLink<dofc_wire_SensorSample>(
      UniqueOptions("lossy-sensor"), kSamples,
      [](Participant& p) {
        return Writer<dofc_wire_SensorSample>(p, Wire::kName, Wire::descriptor(),
                                              Wire::DefaultQos(),
                                              SensorQos(SensorWriterHistoryDepth(2)), "");
      },
      [](int64_t k) {
        const auto station = static_cast<uint32_t>(1 + k % 2);
        return dofc_wire_SensorSample{station, k / 2, NowRealtimeNs(), Rate(k / 2, station),
                                      Displacement(k / 2, station)};
      },
      [](Participant& p) {
        Qos keep_all = SensorQos();
        dds_qset_history(keep_all.get(), DDS_HISTORY_KEEP_ALL, 0);
        return Reader<dofc_wire_SensorSample>(p, Wire::kName, Wire::descriptor(), SensorQos(),
                                              keep_all);
      });
  ASSERT_EQ(got.size(), static_cast<size_t>(kSamples)) << "samples lost for a keep-all reader";
  std::vector<int64_t> next(3, 0);  // per station, in order
  for (const auto& s : got) {
    ASSERT_TRUE(s->station == 1 || s->station == 2) << s->station;
    EXPECT_EQ(s->step, next[s->station]++) << "station " << s->station << ": missing or reordered";
    EXPECT_EQ(s->rate, Rate(s->step, s->station));
  }
  EXPECT_EQ(next[1], kSamples / 2);
  EXPECT_EQ(next[2], kSamples / 2);
}

// Two partitions on one domain: each writer matches only the reader in its own partition and
// each reader gets only its own partition's samples. The child has one participant per
// partition (one shared domain), the test process too.
TEST_F(TransportExchangeTest, PartitionsOnOneDomainAreIsolated) {
  constexpr int kSamples = 10;
  TransportOptions a = UniqueOptions("part");
  TransportOptions b = a;
  a.partition += "-a";
  b.partition += "-b";
  Pipe written, done;
  ChildProcess writers([&]() -> int {
    Participant pa(a);
    Participant pb(b);
    Writer<dofc_wire_SensorSample> wa(pa);
    Writer<dofc_wire_SensorSample> wb(pb);
    DOFC_CHILD_CHECK(WaitForMatched(wa, 1, After(20s)), 10, "writer a matched");
    DOFC_CHILD_CHECK(WaitForMatched(wb, 1, After(20s)), 11, "writer b matched");
    for (int i = 0; i < kSamples; ++i) {
      // Distinct instances (station) so keep-last 1 keeps all of them.
      const auto n = static_cast<uint32_t>(i);
      DOFC_CHILD_CHECK(wa.Write({100 + n, i, NowRealtimeNs(), 1.0, 0.0}) == DDS_RETCODE_OK, 12,
                       "write a");
      DOFC_CHILD_CHECK(wb.Write({200 + n, i, NowRealtimeNs(), 2.0, 0.0}) == DDS_RETCODE_OK, 13,
                       "write b");
    }
    DOFC_CHILD_CHECK(wa.WaitForAcks(20s) == DDS_RETCODE_OK, 14, "acks a");
    DOFC_CHILD_CHECK(wb.WaitForAcks(20s) == DDS_RETCODE_OK, 15, "acks b");
    DOFC_CHILD_CHECK(wa.Matched() == 1 && wb.Matched() == 1, 16, "matched a={} b={}",
                     wa.Matched(), wb.Matched());
    written.Send('w');
    DOFC_CHILD_CHECK(done.Receive('d', After(40s)), 17, "parent never finished");
    return 0;
  });

  Participant pa(a);
  Participant pb(b);
  Reader<dofc_wire_SensorSample> ra(pa);
  Reader<dofc_wire_SensorSample> rb(pb);
  ASSERT_TRUE(written.Receive('w', After(30s))) << "child did not publish";
  // The writers waited for our acknowledgements: everything is in the reader caches now.
  std::vector<dofc_wire_SensorSample> got_a, got_b;
  ra.Take(got_a, 100);
  rb.Take(got_b, 100);
  EXPECT_EQ(got_a.size(), static_cast<size_t>(kSamples));
  EXPECT_EQ(got_b.size(), static_cast<size_t>(kSamples));
  for (const auto& s : got_a) EXPECT_TRUE(s.station >= 100 && s.station < 200 && s.rate == 1.0);
  for (const auto& s : got_b) EXPECT_TRUE(s.station >= 200 && s.rate == 2.0);
  EXPECT_EQ(ra.Matched(), 1u);
  EXPECT_EQ(rb.Matched(), 1u);
  done.Send('d');
  EXPECT_EQ(writers.Wait(After(20s)), 0) << "child failed; see its stderr above";
}

}  // namespace
}  // namespace dofc::transport
