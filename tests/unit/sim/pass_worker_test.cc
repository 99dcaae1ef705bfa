#include "sim/pass_worker.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <thread>

namespace dofc::sim {
namespace {

// The task copies what the caller published last; every Wake is followed by a run that starts
// after it, so the last value published before the last Wake is always seen in the end, however
// the wakes bunch up (some while a run is under way, some while the thread sleeps).
struct Mailbox {
  std::atomic<long> published{0};
  std::atomic<long> seen{0};
  std::atomic<bool> slow{false};
  std::atomic<bool> started{false};
};

void Copy(void* context) {
  auto* m = static_cast<Mailbox*>(context);
  m->started.store(true);
  if (m->slow.load()) std::this_thread::sleep_for(std::chrono::microseconds(200));
  m->seen.store(m->published.load());
}

// Polls until `done` holds or 10 s pass; returns whether it held.
template <typename Done>
bool Eventually(Done done) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while (!done()) {
    if (std::chrono::steady_clock::now() > deadline) return false;
    std::this_thread::sleep_for(std::chrono::microseconds(50));
  }
  return true;
}

TEST(PassWorker, EveryWakeIsFollowedByARunThatSeesIt) {
  Mailbox m;
  PassWorker worker(&Copy, &m);
  EXPECT_EQ(worker.runs(), 0u);  // asleep until woken
  for (long k = 1; k <= 3000; ++k) {
    m.slow.store(k % 100 == 0);
    m.published.store(k);
    worker.Wake();
    if (k % 500 == 0) {
      ASSERT_TRUE(Eventually([&] { return m.seen.load() == k; })) << "wake " << k;
      std::this_thread::sleep_for(std::chrono::milliseconds(2));  // let it fall asleep
    }
  }
  ASSERT_TRUE(Eventually([&] { return m.seen.load() == 3000; }));
  EXPECT_GE(worker.runs(), 6u);
  EXPECT_LE(worker.runs(), 3000u);  // wakes during a run merge into one more run
}

TEST(PassWorker, DestructorJoinsARunUnderWay) {
  Mailbox m;
  m.slow.store(true);
  m.published.store(7);
  {
    PassWorker worker(&Copy, &m);
    worker.Wake();
    ASSERT_TRUE(Eventually([&] { return m.started.load(); }));
  }  // joins the run, which is sleeping for 200 us before it writes

  EXPECT_EQ(m.seen.load(), 7);
}

}  // namespace
}  // namespace dofc::sim
