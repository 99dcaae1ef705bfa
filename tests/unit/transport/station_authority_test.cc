// Commands travel per station partition; the command reader subscribes to all of them and
// StationAuthority accepts a command only from its own station's partition.
#include "transport/station_authority.hpp"

#include <gtest/gtest.h>

#include <set>
#include <thread>
#include <vector>

#include "test_support.hpp"
#include "transport/endpoint.hpp"
#include "transport/injecting_reader.hpp"
#include "transport/participant.hpp"
#include "transport/topics.hpp"

namespace dofc::transport {
namespace {

using test_support::After;
using test_support::Clock;
using test_support::UniqueOptions;
using namespace std::chrono_literals;

dofc_wire_Command Command(uint32_t station, int64_t step) {
  dofc_wire_Command c{};
  c.station = station;
  c.step = step;
  c.force = 1.0 + static_cast<double>(station);
  return c;
}

// Pulls until `n` samples arrived (accepted or refused) or the deadline.
std::vector<dofc_wire_Command> Collect(InjectingReader<dofc_wire_Command>& r, size_t n) {
  std::vector<dofc_wire_Command> all, got;
  const auto deadline = After(10s);
  while (Clock::now() < deadline) {
    r.Take(got, 64, {0, 0});
    all.insert(all.end(), got.begin(), got.end());
    const uint64_t refused = r.authority() ? r.authority()->rejected() : 0;
    if (all.size() + refused >= n) break;
    std::this_thread::sleep_for(2ms);
  }
  return all;
}

TEST(StationAuthority, CommandsCountOnlyFromTheirStationsPartition) {
  const TransportOptions options = UniqueOptions("authority");
  Participant p(options);
  EXPECT_EQ(StationPartition(p.partition(), 2), p.partition() + "/station-2");
  Writer<dofc_wire_Command> two(p, StationPartition(p.partition(), 2));
  Writer<dofc_wire_Command> nine(p, StationPartition(p.partition(), 9));
  Writer<dofc_wire_Command> any(p);                 // a tool's writer: AnyStationPartition
  Writer<dofc_wire_Command> run(p, p.partition());  // the run's partition: no command reader
  InjectingReader<dofc_wire_Command> strict(p, nullptr);
  strict.RequireStationAuthority(p.partition(), /*allow_any_station=*/false);
  InjectingReader<dofc_wire_Command> tolerant(p, nullptr);
  tolerant.RequireStationAuthority(p.partition(), /*allow_any_station=*/true);
  // Both readers match the three station partitions through the pattern, not the run's.
  ASSERT_TRUE(WaitForMatched(two, 2, After(20s)));
  ASSERT_TRUE(WaitForMatched(nine, 2, After(20s)));
  ASSERT_TRUE(WaitForMatched(any, 2, After(20s)));
  EXPECT_EQ(run.Matched(), 0u);

  // One station (instance) per write: the readers keep the newest sample per station.
  ASSERT_EQ(two.Write(Command(2, 1)), DDS_RETCODE_OK);   // its own station: accepted
  ASSERT_EQ(two.Write(Command(5, 2)), DDS_RETCODE_OK);   // another station: refused
  ASSERT_EQ(nine.Write(Command(9, 3)), DDS_RETCODE_OK);  // accepted
  ASSERT_EQ(any.Write(Command(7, 4)), DDS_RETCODE_OK);   // accepted only by the tolerant one
  ASSERT_EQ(run.Write(Command(3, 5)), DDS_RETCODE_OK);   // nobody reads it

  std::set<int64_t> strict_steps, tolerant_steps;
  for (const auto& c : Collect(strict, 4)) strict_steps.insert(c.step);
  for (const auto& c : Collect(tolerant, 4)) tolerant_steps.insert(c.step);
  EXPECT_EQ(strict_steps, (std::set<int64_t>{1, 3}));
  EXPECT_EQ(tolerant_steps, (std::set<int64_t>{1, 3, 4}));
  EXPECT_EQ(strict.authority()->rejected(), 2u);
  EXPECT_EQ(tolerant.authority()->rejected(), 1u);
  const auto report = strict.authority()->Report();
  ASSERT_EQ(report["writers"].size(), 2u) << report.dump();
  EXPECT_EQ(report["writers"][0]["partition"], StationPartition(p.partition(), 2));
  EXPECT_EQ(report["writers"][0]["claimed_station"], 5);
  EXPECT_EQ(report["writers"][1]["partition"], AnyStationPartition(p.partition()));
}

TEST(StationAuthority, AWriterNotYetMatchedIsUnknownAndLookedUpAgain) {
  // A sample can overtake the reader's discovery of its writer: refused as unknown, never
  // cached as unentitled, so the writer's next sample is judged by its partition.
  const TransportOptions options = UniqueOptions("authority-unknown");
  Participant p(options);
  InjectingReader<dofc_wire_Command> reader(p, nullptr);
  reader.RequireStationAuthority(p.partition(), /*allow_any_station=*/false);
  StationAuthority a(reader.handle(), p.partition(), /*allow_any_station=*/false);
  const dds_instance_handle_t stranger = 0x7fffffff12345ull;  // no such publication
  EXPECT_EQ(a.Check(stranger, 2), RefusalReason::kUnknownWriter);
  EXPECT_EQ(a.Check(stranger, 2), RefusalReason::kUnknownWriter);  // looked up again
  EXPECT_EQ(a.rejected(), 2u);
  EXPECT_STREQ(ReasonName(RefusalReason::kUnknownWriter), "unknown_writer");
  Writer<dofc_wire_Command> two(p, StationPartition(p.partition(), 2));
  ASSERT_TRUE(WaitForMatched(two, 1, After(20s)));
  ASSERT_EQ(two.Write(Command(2, 1)), DDS_RETCODE_OK);
  EXPECT_EQ(Collect(reader, 1).size(), 1u);  // a matched writer of its own station: accepted
}

}  // namespace
}  // namespace dofc::transport
