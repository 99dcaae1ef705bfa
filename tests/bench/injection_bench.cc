// Overhead of the fault-injection layer when no rule acts (issue: delay and loss scenarios).
// Not a test; built and run by `tests/bench/run injection` against a built tree.
//
// Same process, same run, alternating (ABAB...) so drifts hit every variant alike: a writer
// publishes a batch of 64 Command samples (64 stations, so keep-last 1 keeps them all) into a
// reader in the same participant; only the take is timed. Variants:
//   raw        Reader<Command>::Take (no injection layer: the baseline)
//   null       InjectingReader with no injector (what a run without a network section uses)
//   inactive   InjectingReader with an injector whose only rule selects another link
//   active0    InjectingReader with a matching rule that does nothing (delay 0, loss 0): the
//              per-sample random draws and release bookkeeping run
// and, without DDS, LinkInjector::Decide alone for an inactive and an active link.
// Output: one JSON object on stdout (medians in ns per sample, overhead vs raw).
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <stdexcept>
#include <string>
#include <vector>

#include "transport/endpoint.hpp"
#include "transport/fault_injector.hpp"
#include "transport/injecting_reader.hpp"
#include "transport/participant.hpp"

namespace {

using Clock = std::chrono::steady_clock;
using namespace dofc::transport;

constexpr int kBatch = 64;
constexpr int kReps = 400;

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

void WriteBatch(Writer<dofc_wire_Command>& w, int64_t step) {
  for (int i = 0; i < kBatch; ++i) {
    dofc_wire_Command c{};
    c.station = static_cast<uint32_t>(i + 1);
    c.step = step;
    c.force = 1.0;
    if (w.Write(c) != DDS_RETCODE_OK) throw std::runtime_error("injection_bench: dds_write failed");
  }
}

// Waits until the reader holds a whole batch (so the take times only the take).
void WaitForBatch(dds_entity_t reader) {
  const auto end = Clock::now() + std::chrono::seconds(5);
  for (;;) {
    dds_sample_info_t info[kBatch];
    void* ptrs[kBatch] = {nullptr};
    const dds_return_t n = dds_read(reader, ptrs, info, kBatch, kBatch);
    if (n > 0) dds_return_loan(reader, ptrs, n);
    if (n >= kBatch || Clock::now() > end) return;
  }
}

}  // namespace

int main() {
  TransportOptions o;
  o.domain_id = 0;
  o.partition = "dofc-injection-bench-" + std::to_string(::getpid());
  Participant participant(o);
  Writer<dofc_wire_Command> writer(participant);
  Reader<dofc_wire_Command> raw(participant);

  FaultPlan other;
  other.period_s = 0.01;
  LinkRule elsewhere;
  elsewhere.from = "sa-999";
  elsewhere.to = "sa-998";
  elsewhere.loss = 0.5;
  other.rules = {elsewhere};
  FaultInjector inactive_injector(other, "plant");
  FaultPlan noop = other;
  noop.rules[0] = LinkRule{};  // every link, does nothing
  FaultInjector active_injector(noop, "plant");

  InjectingReader<dofc_wire_Command> null_reader(participant, nullptr);
  InjectingReader<dofc_wire_Command> inactive_reader(participant, &inactive_injector);
  InjectingReader<dofc_wire_Command> active_reader(participant, &active_injector);
  WaitForMatched(writer, 4, Clock::now() + std::chrono::seconds(10));

  std::vector<dofc_wire_Command> out;
  out.reserve(kBatch);
  std::vector<double> t_raw, t_null, t_inactive, t_active;
  int64_t step = 0;
  for (int rep = 0; rep < kReps; ++rep) {
    WriteBatch(writer, step++);
    for (dds_entity_t r : {raw.handle(), null_reader.handle(), inactive_reader.handle(),
                           active_reader.handle()}) {
      WaitForBatch(r);
    }
    auto time = [&](auto&& take) {
      const auto t0 = Clock::now();
      take();
      return std::chrono::duration<double, std::nano>(Clock::now() - t0).count() / kBatch;
    };
    // Rotate the order so none is always first (cache warmth).
    for (int v = 0; v < 4; ++v) {
      switch ((v + rep) % 4) {
        case 0: t_raw.push_back(time([&] { raw.Take(out, kBatch); })); break;
        case 1: t_null.push_back(time([&] { null_reader.Take(out, kBatch, {step, 0}); })); break;
        case 2:
          t_inactive.push_back(time([&] { inactive_reader.Take(out, kBatch, {step, 0}); }));
          break;
        case 3: t_active.push_back(time([&] { active_reader.Take(out, kBatch, {step, 0}); })); break;
      }
      if (out.size() != static_cast<size_t>(kBatch)) {
        std::fprintf(stderr, "injection_bench: variant %d took %zu of %d samples\n", (v + rep) % 4,
                     out.size(), kBatch);
        return 1;
      }
    }
  }
  // Decide alone, no DDS.
  LinkInjector idle(other, "sa-2", "plant", "dofc/command", 2);
  LinkInjector busy(noop, "sa-2", "plant", "dofc/command", 2);
  auto decide = [](LinkInjector& l) {
    const int n = 2'000'000;
    int64_t sink = 0;
    const auto t0 = Clock::now();
    for (int k = 0; k < n; ++k) sink += l.Decide(k, k).release_cycle;
    const double ns = std::chrono::duration<double, std::nano>(Clock::now() - t0).count() / n;
    return sink == 42 ? 0.0 : ns;
  };
  const double raw_ns = Median(t_raw);
  std::printf(
      "{\"batch\": %d, \"reps\": %d,\n \"take_ns_per_sample\": {\"raw\": %.1f, \"null\": %.1f, "
      "\"inactive\": %.1f, \"active_noop\": %.1f},\n \"overhead_ns_per_sample\": {\"null\": %.1f, "
      "\"inactive\": %.1f, \"active_noop\": %.1f},\n \"decide_ns\": {\"inactive_link\": %.2f, "
      "\"active_link\": %.2f}}\n",
      kBatch, kReps, raw_ns, Median(t_null), Median(t_inactive), Median(t_active),
      Median(t_null) - raw_ns, Median(t_inactive) - raw_ns, Median(t_active) - raw_ns,
      decide(idle), decide(busy));
  return 0;
}
