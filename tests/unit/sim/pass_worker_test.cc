#include "sim/pass_worker.hpp"

#include <gtest/gtest.h>

#include <chrono>
#include <stdexcept>
#include <thread>
#include <vector>

namespace dofc::sim {
namespace {

// What a task writes (plain memory, no atomics) is what the caller reads after Wait, over many
// rounds, whether Wait spins (the default) or sleeps at once (spin 0) or the task outlasts the
// spin (it sleeps 2 ms).
struct Round {
  std::vector<long> data;
  long round = 0;
  bool slow = false;
};

void Fill(void* context) {
  auto* r = static_cast<Round*>(context);
  if (r->slow) std::this_thread::sleep_for(std::chrono::milliseconds(2));
  for (size_t i = 0; i < r->data.size(); ++i) r->data[i] = r->round * 1000 + static_cast<long>(i);
}

TEST(PassWorker, WaitSeesEverythingTheTaskWrote) {
  for (const int64_t spin_ns : {int64_t{50'000}, int64_t{0}}) {
    SCOPED_TRACE(spin_ns);
    PassWorker worker(spin_ns);
    worker.Wait();  // nothing started: returns at once
    Round r;
    r.data.assign(4096, -1);
    for (long k = 1; k <= 2000; ++k) {
      r.round = k;
      r.slow = k % 500 == 0;
      worker.Start(&Fill, &r);
      worker.Wait();
      ASSERT_EQ(r.data.front(), k * 1000) << "round " << k;
      ASSERT_EQ(r.data.back(), k * 1000 + 4095) << "round " << k;
    }
  }
}

TEST(PassWorker, DestructorWaitsForTheRunningTask) {
  Round r;
  r.data.assign(16, -1);
  r.round = 7;
  r.slow = true;
  {
    PassWorker worker;
    worker.Start(&Fill, &r);
  }  // joins after the task
  EXPECT_EQ(r.data.back(), 7015);
}

TEST(PassWorker, NegativeSpinThrows) { EXPECT_THROW(PassWorker(-1), std::invalid_argument); }

}  // namespace
}  // namespace dofc::sim
