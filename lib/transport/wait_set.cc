#include "transport/wait_set.hpp"

#include <algorithm>

#include <fmt/format.h>

#include "transport/transport_error.hpp"

namespace dofc::transport {

WaitSet::WaitSet(Participant& participant) {
  const std::string where = fmt::format("domain {}", participant.domain_id());
  waitset_ = CheckDds(dds_create_waitset(participant.handle()), "dds_create_waitset", where);
  try {
    guard_ = CheckDds(dds_create_guardcondition(participant.handle()),
                      "dds_create_guardcondition", where);
    CheckDds(dds_waitset_attach(waitset_, guard_, guard_), "dds_waitset_attach", "guard");
  } catch (...) {
    if (guard_ > 0) (void)dds_delete(guard_);
    (void)dds_delete(waitset_);
    throw;
  }
}

WaitSet::~WaitSet() {
  // Errors are ignored: the participant (and with it these entities) may already be gone.
  if (waitset_ > 0) (void)dds_delete(waitset_);
  if (guard_ > 0) (void)dds_delete(guard_);
}

void WaitSet::AttachReader(dds_entity_t reader, const std::string& topic_name) {
  const dds_entity_t condition = CheckDds(dds_create_readcondition(reader, DDS_ANY_STATE),
                                          "dds_create_readcondition", topic_name);
  const dds_return_t rc = dds_waitset_attach(waitset_, condition, reader);
  if (rc < 0) {
    (void)dds_delete(condition);
    CheckDds(rc, "dds_waitset_attach", topic_name);
  }
}

bool WaitSet::Wait(std::chrono::nanoseconds timeout) noexcept {
  using Clock = std::chrono::steady_clock;
  guard_fired_ = signal_fired_ = false;
  last_error_ = DDS_RETCODE_OK;
  // Clamp so that now + timeout cannot overflow (nanoseconds::max() means "very long").
  const auto bounded = std::clamp(timeout, std::chrono::nanoseconds(0), kMaxTimeout);
  const auto deadline = Clock::now() + bounded;
  while (true) {
    if (signal_.exchange(false, std::memory_order_relaxed)) {
      signal_fired_ = true;
      return true;
    }
    const auto left = std::chrono::duration_cast<std::chrono::nanoseconds>(deadline -
                                                                           Clock::now());
    const auto slice = std::clamp(left, std::chrono::nanoseconds(0),
                                  std::chrono::nanoseconds(kSignalPoll));
    const dds_return_t n = dds_waitset_wait(waitset_, nullptr, 0, slice.count());
    if (n < 0) {
      last_error_ = n;
      return false;
    }
    if (n > 0) {
      bool triggered = false;
      const dds_return_t rc = dds_take_guardcondition(guard_, &triggered);
      if (rc < 0) last_error_ = rc;
      guard_fired_ = triggered;
      signal_fired_ = signal_.exchange(false, std::memory_order_relaxed);
      return true;
    }
    if (left <= slice) {
      signal_fired_ = signal_.exchange(false, std::memory_order_relaxed);
      return signal_fired_;
    }
  }
}

void WaitSet::Trigger() noexcept {
  const dds_return_t rc = dds_set_guardcondition(guard_, true);
  if (rc < 0) last_error_ = rc;
}

}  // namespace dofc::transport
