// dofc_intruder: a hostile participant, for the security and validation tests. Two modes.
//
// Flood (security tests):
//   dofc_intruder DOMAIN PARTITION STATION PUBLISH_PARTITION [SECURE_DIR IDENTITY]
// Publishes dofc/command samples for STATION in PUBLISH_PARTITION every 2 ms with force 777 N,
// stamped far ahead of any plant step (a run that accepted one would hold it), until SIGTERM or
// SIGINT; then prints "written N" and exits 0. If it cannot create its participant or writer
// (e.g. refused by DDS Security) it prints "error: WHAT" and exits 3.
//
// One sample (validation tests):
//   dofc_intruder --domain D --partition P --topic command|measurement|sensor|gain|status
//                 --at-step K [--readers R] [--station S] [--field F --value X]
//                 [--timeout SECONDS] [--linger SECONDS] [--run-key KEY] [--before-plant 1]
// Follows the plant's step on dofc/sensor; at the first step >= K at which its writer has
// matched at least R readers (default 0: no wait; a test gives the topic's reader count, so
// that no reader misses the one sample for want of discovery) writes ONE sample of the topic,
// well-formed except that field F is set to X (a double; steps and stations are cast), waits
// for its acknowledgement, prints "wrote TOPIC at step S" and stays (its writer matched) for
// --linger seconds (default 2) before it exits. Defaults: command for
// station 2 (force 1 N, step = the plant's step, in the partition of station 2); measurement of
// station 9; sensor sample of station 2; gain row of station 2 for epoch 999 over stations 2, 9
// (C1 = C2 = identity rows, activation 10 steps ahead; F: c1 sets C1[0], lengths drops the last
// C1 entry, epoch); status "plant" DONE (F: state). Exit 4 if the plant never reached step K
// within the timeout (default 60 s), 5 if fewer than R readers matched within it, 3 on a DDS
// error. --run-key KEY: its writers carry the run's key (an insider, or someone who captured
// the key from discovery traffic), so the nodes judge its samples by content; without it they
// refuse them as foreign_writer.
// --before-plant 1 (sensor only): once R readers matched, writes a sensor sample of the station
// every 2 ms (steps 0, 1, ...; F/X apply) before the plant's first sample and on, until it sees
// the plant's step K from another writer; prints "flooded dofc/sensor: N samples, the first
// before the plant's first" and exits 0, or 6 if the plant's first sample came before its own.
#include <signal.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <map>
#include <stdexcept>
#include <string>
#include <thread>
#include <type_traits>
#include <vector>

#include "transport/endpoint.hpp"
#include "transport/participant.hpp"
#include "transport/security_files.hpp"
#include "transport/topics.hpp"

namespace {
std::atomic<bool> g_stop{false};
void OnSignal(int) { g_stop = true; }
}  // namespace

// The one-sample mode (see the top of the file).
class OneSample {
 public:
  explicit OneSample(std::map<std::string, std::string> flags) : flags_(std::move(flags)) {}

  int Run() {
    dofc::transport::TransportOptions t;
    t.domain_id = static_cast<uint32_t>(std::stoul(Flag("domain", nullptr)));
    t.partition = Flag("partition", nullptr);
    const std::string topic = Flag("topic", "command");
    const int64_t at_step = std::stoll(Flag("at-step", "200"));
    readers_ = static_cast<uint32_t>(std::stoul(Flag("readers", "0")));
    const double timeout_s = std::stod(Flag("timeout", "60"));
    field_ = Flag("field", "");
    value_ = std::stod(Flag("value", "0"));
    t.run_key = Flag("run-key", "");
    dofc::transport::Participant p(t);
    dofc::transport::Reader<dofc_wire_SensorSample> sensors(p);
    if (topic == "command") {
      const uint32_t station = Station(2);
      dofc::transport::Writer<dofc_wire_Command> w(
          p, dofc::transport::StationPartition(p.partition(), static_cast<int>(station)));
      return Attack(w, sensors, at_step, timeout_s, [&](int64_t k) {
        dofc_wire_Command c{};
        c.station = station;
        c.step = k;
        c.sample_step = k;
        c.epoch = 1;
        c.terms_used = 2;
        c.force = 1.0;
        Apply("force", &c.force);
        Apply("step", &c.step);
        Apply("station", &c.station);
        return c;
      });
    }
    if (topic == "measurement") {
      // In the station's partition, where the pairs that listen to it subscribe.
      const uint32_t station = Station(9);
      dofc::transport::Writer<dofc_wire_Measurement> w(
          p, dofc::transport::StationPartition(p.partition(), static_cast<int>(station)));
      return Attack(w, sensors, at_step, timeout_s, [&](int64_t k) {
        dofc_wire_Measurement m{};
        m.station = station;
        m.step = k;
        m.sample_step = k;
        Apply("rate", &m.rate);
        Apply("displacement", &m.displacement);
        Apply("step", &m.step);
        return m;
      });
    }
    if (topic == "sensor") {
      dofc::transport::Writer<dofc_wire_SensorSample> w(p);
      if (Flag("before-plant", "0") == "1") return Flood(w, sensors, at_step, timeout_s);
      return Attack(w, sensors, at_step, timeout_s, [&](int64_t k) {
        dofc_wire_SensorSample s{};
        s.station = Station(2);
        s.step = k;
        Apply("rate", &s.rate);
        Apply("displacement", &s.displacement);
        Apply("step", &s.step);
        return s;
      });
    }
    if (topic == "gain") {
      dofc::transport::Writer<dofc_wire_GainRow> w(p);
      return Attack(w, sensors, at_step, timeout_s, [&](int64_t k) {
        const uint32_t station = Station(2);
        row_stations_ = {2, 9};
        c1_ = {station == 2 ? 1.0 : 0.0, station == 9 ? 1.0 : 0.0};
        c2_ = c1_;
        if (field_ == "c1") c1_[0] = value_;
        if (field_ == "lengths") c1_.pop_back();
        dofc_wire_GainRow g{};
        g.station = station;
        g.epoch = 999;
        Apply("epoch", &g.epoch);
        g.activation_step = k + 10;
        g.stations = {2, 2, row_stations_.data(), false};
        g.rate_gain = {static_cast<uint32_t>(c1_.size()), static_cast<uint32_t>(c1_.size()),
                       c1_.data(), false};
        g.displacement_gain = {2, 2, c2_.data(), false};
        return g;
      });
    }
    if (topic == "status") {
      dofc::transport::Writer<dofc_wire_NodeStatus> w(p);
      return Attack(w, sensors, at_step, timeout_s, [&](int64_t k) {
        dofc_wire_NodeStatus s{};
        const std::string name = Flag("name", "plant");
        std::strncpy(s.name, name.c_str(), sizeof s.name - 1);
        s.state = dofc_wire_NODE_DONE;
        if (field_ == "state") {
          const int state = static_cast<int>(value_);
          std::memcpy(&s.state, &state, sizeof state);  // also values that are no NodeState
        }
        if (field_ == "latency_p50_us") {
          // The forged live figures of a running plant (NodeStatus.progress).
          s.state = dofc_wire_NODE_RUNNING;
          s.progress.steps = 10000;
          s.progress.latency_samples = 1;
        }
        Apply("latency_p50_us", &s.progress.latency_p50_us);
        s.step = k;
        return s;
      });
    }
    std::printf("error: unknown --topic %s\n", topic.c_str());
    return 2;
  }

 private:
  // The value of --name; `fallback` if absent (nullptr: the flag is required).
  std::string Flag(const std::string& name, const char* fallback) const {
    const auto it = flags_.find(name);
    if (it != flags_.end()) return it->second;
    if (fallback == nullptr) throw std::invalid_argument("--" + name + " is required");
    return fallback;
  }
  uint32_t Station(uint32_t fallback) const {
    return static_cast<uint32_t>(std::stoul(Flag("station", std::to_string(fallback).c_str())));
  }
  // Sets *field to --value if --field is `name`.
  template <class F>
  void Apply(const char* name, F* field) const {
    if (field_ != name) return;
    if constexpr (std::is_floating_point_v<F>) {
      *field = value_;
    } else {
      *field = static_cast<F>(value_);
    }
  }
  // Waits for the plant's step `at_step` on dofc/sensor, then writes make(step) once.
  template <class T, class Make>
  int Attack(dofc::transport::Writer<T>& w, dofc::transport::Reader<dofc_wire_SensorSample>& r,
             int64_t at_step, double timeout_s, Make make) {
    const auto deadline = std::chrono::steady_clock::now() +
                          std::chrono::milliseconds(static_cast<int64_t>(timeout_s * 1e3));
    std::printf("waiting for step %lld\n", static_cast<long long>(at_step));
    std::fflush(stdout);
    std::vector<dofc_wire_SensorSample> got;
    int64_t step = -1;
    while (step < at_step && !g_stop) {
      if (std::chrono::steady_clock::now() > deadline) {
        std::printf("error: the plant did not reach step %lld (last seen %lld)\n",
                    static_cast<long long>(at_step), static_cast<long long>(step));
        return 4;
      }
      r.Take(got, 64);
      for (const auto& s : got) {
        if (step < 0) std::printf("first sensor sample: step %lld\n", static_cast<long long>(s.step));
        step = std::max(step, s.step);
      }
      if (got.empty()) std::this_thread::sleep_for(std::chrono::microseconds(200));
    }
    while (w.Matched() < readers_ && !g_stop) {
      if (std::chrono::steady_clock::now() > deadline) {
        std::printf("error: %u of %u readers of %s matched by step %lld\n", w.Matched(), readers_,
                    w.topic_name().c_str(), static_cast<long long>(step));
        return 5;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
      r.Take(got, 64);
      for (const auto& s : got) step = std::max(step, s.step);
    }
    if (g_stop) {
      std::printf("stopped at step %lld before writing\n", static_cast<long long>(step));
      return 130;
    }
    const T sample = make(step);
    const dds_return_t rc = w.Write(sample);
    const dds_return_t acked = w.WaitForAcks(std::chrono::seconds(5));
    std::printf("wrote %s at step %lld (write %s, acks %s, %u readers)\n", w.topic_name().c_str(),
                static_cast<long long>(step), dds_strretcode(rc), dds_strretcode(acked),
                w.Matched());
    std::fflush(stdout);
    // Stay matched a while: a reader takes the sample some ms after acknowledging it, and a
    // writer already gone by then can no longer be looked up (unknown_writer instead of the
    // reason the row tests).
    const auto linger_end =
        std::chrono::steady_clock::now() +
        std::chrono::milliseconds(static_cast<int64_t>(std::stod(Flag("linger", "2")) * 1e3));
    while (!g_stop && std::chrono::steady_clock::now() < linger_end) {
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    return rc == DDS_RETCODE_OK ? 0 : 3;
  }

  // --before-plant: sensor samples every 2 ms from before the plant's first sample until the
  // plant's step `at_step` (samples of other writers than `w` are the plant's).
  int Flood(dofc::transport::Writer<dofc_wire_SensorSample>& w,
            dofc::transport::Reader<dofc_wire_SensorSample>& r, int64_t at_step, double timeout_s) {
    const auto deadline = std::chrono::steady_clock::now() +
                          std::chrono::milliseconds(static_cast<int64_t>(timeout_s * 1e3));
    dds_instance_handle_t self = 0;
    if (dds_get_instance_handle(w.handle(), &self) != DDS_RETCODE_OK) {
      std::printf("error: no instance handle of the sensor writer\n");
      return 3;
    }
    std::vector<std::pair<dofc_wire_SensorSample, dds_sample_info_t>> got;
    int64_t plant_first = -1, plant_step = -1;
    auto take = [&] {
      r.TakeWithInfo(got, 64);
      for (const auto& [s, info] : got) {
        if (!info.valid_data || info.publication_handle == self) continue;
        if (plant_first < 0) plant_first = s.step;
        plant_step = std::max(plant_step, s.step);
      }
    };
    while (w.Matched() < readers_ && !g_stop) {
      if (std::chrono::steady_clock::now() > deadline) {
        std::printf("error: %u of %u readers of %s matched\n", w.Matched(), readers_,
                    w.topic_name().c_str());
        return 5;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
    take();
    if (plant_first >= 0) {
      std::printf("error: the plant wrote step %lld before the first flooded sample\n",
                  static_cast<long long>(plant_first));
      return 6;
    }
    int64_t written = 0;
    while (plant_step < at_step && !g_stop) {
      if (std::chrono::steady_clock::now() > deadline) {
        std::printf("error: the plant did not reach step %lld (last seen %lld, %lld written)\n",
                    static_cast<long long>(at_step), static_cast<long long>(plant_step),
                    static_cast<long long>(written));
        return 4;
      }
      dofc_wire_SensorSample s{};
      s.station = Station(2);
      s.step = written;
      Apply("rate", &s.rate);
      Apply("displacement", &s.displacement);
      if (w.Write(s) == DDS_RETCODE_OK) ++written;
      if (written == 1) {
        std::printf("first flooded sample written\n");
        std::fflush(stdout);
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
      take();
    }
    std::printf(
        "flooded dofc/sensor: %lld samples for station %u, the first before the plant's "
        "first (its step %lld), until its step %lld\n",
        static_cast<long long>(written), Station(2), static_cast<long long>(plant_first),
        static_cast<long long>(plant_step));
    return 0;
  }

  std::map<std::string, std::string> flags_;
  uint32_t readers_ = 0;
  std::string field_;
  double value_ = 0.0;
  std::vector<uint32_t> row_stations_;
  std::vector<double> c1_, c2_;
};

int main(int argc, char** argv) {
  if (argc > 1 && std::strncmp(argv[1], "--", 2) == 0) {
    signal(SIGTERM, OnSignal);
    signal(SIGINT, OnSignal);
    std::map<std::string, std::string> flags;
    for (int i = 1; i + 1 < argc; i += 2) {
      if (std::strncmp(argv[i], "--", 2) != 0) {
        std::fprintf(stderr, "dofc_intruder: expected --FLAG VALUE, got %s\n", argv[i]);
        return 2;
      }
      flags[argv[i] + 2] = argv[i + 1];
    }
    try {
      return OneSample(std::move(flags)).Run();
    } catch (const std::exception& e) {
      std::printf("error: %s\n", e.what());
      return 3;
    }
  }
  if (argc != 5 && argc != 7) {
    std::fprintf(stderr,
                 "usage: dofc_intruder DOMAIN PARTITION STATION PUBLISH_PARTITION "
                 "[SECURE_DIR IDENTITY]\n");
    return 2;
  }
  signal(SIGTERM, OnSignal);
  signal(SIGINT, OnSignal);
  dofc::transport::TransportOptions t;
  t.domain_id = static_cast<uint32_t>(std::strtoul(argv[1], nullptr, 10));
  t.partition = argv[2];
  const auto station = static_cast<uint32_t>(std::strtoul(argv[3], nullptr, 10));
  int64_t written = 0;
  try {
    if (argc == 7) t.security = dofc::transport::SecurityFilesFor(argv[5], argv[6]);
    dofc::transport::Participant p(t);
    dofc::transport::Writer<dofc_wire_Command> w(p, argv[4]);
    std::printf("writing\n");
    std::fflush(stdout);
    for (int64_t step = 0; !g_stop; ++step) {
      dofc_wire_Command c{};
      c.station = station;
      c.step = (int64_t{1} << 40) + step;
      c.sample_step = c.step;
      c.force = 777.0;
      if (w.Write(c) == DDS_RETCODE_OK) ++written;
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
  } catch (const std::exception& e) {
    std::printf("error: %s\n", e.what());
    return 3;
  }
  std::printf("written %lld\n", static_cast<long long>(written));
  return 0;
}
