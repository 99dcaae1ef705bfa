// WaitSet wake-ups: data, Trigger() from another thread, NotifyFromSignal() from a signal
// handler, and the timeout.

#include <signal.h>

#include <atomic>
#include <thread>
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
using test_support::Clock;
using test_support::UniqueOptions;
using namespace std::chrono_literals;

std::atomic<WaitSet*> g_wait_set{nullptr};

extern "C" void OnSignal(int) {
  if (WaitSet* ws = g_wait_set.load()) ws->NotifyFromSignal();
}

TEST(TransportWaitSetTest, TimesOutWithoutEvents) {
  Participant p(UniqueOptions("ws-timeout"));
  WaitSet ws(p);
  const auto t0 = Clock::now();
  EXPECT_FALSE(ws.Wait(50ms));
  const auto elapsed = Clock::now() - t0;
  EXPECT_GE(elapsed, 50ms);
  EXPECT_LT(elapsed, 2s);
  EXPECT_EQ(ws.last_error(), DDS_RETCODE_OK);
  EXPECT_FALSE(ws.Wait(0ns));
}

TEST(TransportWaitSetTest, TriggerFromAnotherThreadWakes) {
  Participant p(UniqueOptions("ws-trigger"));
  WaitSet ws(p);
  std::thread other([&ws] { ws.Trigger(); });
  const auto t0 = Clock::now();
  EXPECT_TRUE(ws.Wait(std::chrono::nanoseconds::max()));  // clamped, no overflow
  EXPECT_LT(Clock::now() - t0, 5s);
  other.join();
  EXPECT_TRUE(ws.guard_fired());
  EXPECT_FALSE(ws.signal_fired());
  // The guard was reset by the Wait that reported it.
  EXPECT_FALSE(ws.Wait(20ms));
}

TEST(TransportWaitSetTest, SignalHandlerWakes) {
  Participant p(UniqueOptions("ws-signal"));
  WaitSet ws(p);
  g_wait_set = &ws;
  struct sigaction action {};
  struct sigaction previous {};
  action.sa_handler = OnSignal;
  sigemptyset(&action.sa_mask);
  ASSERT_EQ(sigaction(SIGUSR1, &action, &previous), 0);
  std::thread other([] { kill(getpid(), SIGUSR1); });
  EXPECT_TRUE(ws.Wait(10s));
  other.join();
  EXPECT_TRUE(ws.signal_fired());
  sigaction(SIGUSR1, &previous, nullptr);
  g_wait_set = nullptr;
}

TEST(TransportWaitSetTest, DataWakesUntilTaken) {
  Participant p(UniqueOptions("ws-data"));
  Writer<dofc_wire_Command> writer(p);
  Reader<dofc_wire_Command> reader(p);
  WaitSet ws(p);
  ws.Attach(reader);
  ASSERT_TRUE(WaitForMatched(writer, 1, After(5s)));
  EXPECT_FALSE(ws.Wait(10ms));
  ASSERT_EQ(writer.Write({2, 5, NowRealtimeNs(), NowRealtimeNs(), 5, 1, 2, -3.5}), DDS_RETCODE_OK);
  ASSERT_TRUE(ws.Wait(5s));
  EXPECT_FALSE(ws.guard_fired());
  EXPECT_TRUE(ws.Wait(0ns)) << "data still there: the read condition stays triggered";
  std::vector<dofc_wire_Command> got;
  ASSERT_EQ(reader.Take(got, 8), 1u);
  EXPECT_EQ(got[0].force, -3.5);
  EXPECT_FALSE(ws.Wait(20ms));
}

}  // namespace
}  // namespace dofc::transport
