// A node killed with SIGKILL (no goodbye on the wire) is noticed through the liveliness of its
// dofc/status writer within the lease plus a margin.

#include <cstring>
#include <string>
#include <vector>

#include <gtest/gtest.h>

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

class TransportLivelinessTest : public test_support::ForkingTest {};

// Polls the reader's liveliness status until `pred(status)` or the deadline.
template <class Pred>
bool WaitForLiveliness(const Reader<dofc_wire_NodeStatus>& reader, Pred pred,
                       Clock::time_point deadline) {
  while (!pred(reader.LivelinessChanged())) {
    if (Clock::now() >= deadline) return false;
    std::this_thread::sleep_for(1ms);
  }
  return true;
}

TEST_F(TransportLivelinessTest, KilledNodeLosesLivelinessWithinLease) {
  const auto lease = kDefaultStatusLease;
  const auto margin = 1500ms;
  const TransportOptions options = UniqueOptions("liveliness");
  Pipe ready, never;
  ChildProcess node([&]() -> int {
    Participant p(options);
    Writer<dofc_wire_NodeStatus> status(p);  // StatusQos(kDefaultStatusLease)
    dofc_wire_NodeStatus s{};
    std::strncpy(s.name, "sa-3", sizeof s.name - 1);
    s.pid = static_cast<int32_t>(getpid());
    s.state = dofc_wire_NODE_RUNNING;
    s.step = 17;
    s.epoch = 2;
    s.source_time_ns = NowRealtimeNs();
    std::strncpy(s.detail, "running, 3 peers", sizeof s.detail - 1);
    DOFC_CHILD_CHECK(status.Write(s) == DDS_RETCODE_OK, 10, "write status");
    ready.Send('w');
    // Sit here until SIGKILLed (the pipe never gets a byte); give up after 50 s.
    never.Receive('x', After(50s));
    return 1;
  });

  ASSERT_TRUE(ready.Receive('w', After(20s))) << "child did not publish its status";
  Participant p(options);
  Reader<dofc_wire_NodeStatus> status(p);
  WaitSet ws(p);
  ws.Attach(status);
  ASSERT_TRUE(WaitForLiveliness(
      status, [](const auto& st) { return st.alive_count == 1; }, After(20s)))
      << "the child's status writer never became alive";

  // Its last status is there (transient-local) with every field.
  std::vector<dofc_wire_NodeStatus> got;
  ASSERT_TRUE(ws.Wait(10s));
  ASSERT_EQ(status.Take(got, 10), 1u);
  EXPECT_STREQ(got[0].name, "sa-3");
  EXPECT_EQ(got[0].pid, static_cast<int32_t>(node.pid()));
  EXPECT_EQ(got[0].state, dofc_wire_NODE_RUNNING);
  EXPECT_EQ(got[0].step, 17);
  EXPECT_EQ(got[0].epoch, 2u);
  EXPECT_STREQ(got[0].detail, "running, 3 peers");

  // A live node stays alive without writing: automatic liveliness is asserted by Cyclone. Watch
  // for 2.5 leases that no false alarm is raised.
  const auto watch_end = After(lease * 5 / 2);
  EXPECT_FALSE(WaitForLiveliness(
      status, [](const auto& st) { return st.alive_count != 1; }, watch_end))
      << "liveliness lost while the node was alive";

  const auto t0 = Clock::now();
  node.Kill();
  const bool noticed = WaitForLiveliness(
      status, [](const auto& st) { return st.alive_count == 0; }, t0 + lease + margin);
  const auto elapsed = std::chrono::duration_cast<std::chrono::milliseconds>(Clock::now() - t0);
  ASSERT_TRUE(noticed) << "still alive " << elapsed.count() << " ms after SIGKILL (lease "
                       << std::chrono::duration_cast<std::chrono::milliseconds>(lease).count()
                       << " ms)";
  RecordProperty("liveliness_lost_after_ms", static_cast<int>(elapsed.count()));
  std::printf("liveliness lost %lld ms after SIGKILL (lease %lld ms)\n",
              static_cast<long long>(elapsed.count()),
              static_cast<long long>(
                  std::chrono::duration_cast<std::chrono::milliseconds>(lease).count()));
  const auto after = status.LivelinessChanged();
  EXPECT_EQ(after.alive_count, 0u);

  // The instance goes NOT_ALIVE_NO_WRITERS: Take consumes that notification as an invalid
  // sample.
  const auto deadline = After(margin);
  while (status.invalid_taken() == 0 && Clock::now() < deadline) {
    ws.Wait(deadline - Clock::now());
    status.Take(got, 10);
    EXPECT_TRUE(got.empty()) << "no new data from a dead node";
  }
  EXPECT_GE(status.invalid_taken(), 1u);
}

}  // namespace
}  // namespace dofc::transport
