// One DDS hop on the testbed's own measurement topic, pair -> pair (issue 8, line 1). Not a
// test. Two processes, the way ddsperf measures its ping/pong:
//   hop_bench pong --domain D --partition P [--seconds S]
//   hop_bench ping --domain D --partition P [--rate HZ] [--count N] [--warmup W] [--seconds S]
// Both use dofc::transport exactly as the S/A pair nodes do: a Participant on loopback (127.0.0.1,
// no multicast), Writer/Reader<dofc_wire_Measurement> on dofc/measurement with MeasurementQos()
// (reliable, keep-last 1 per station, volatile; 48-byte samples, as ddsperf's `size 48`), and a
// WaitSet woken by the reader, the main thread taking and writing. The ping writes station 1 step
// k at RATE (0: the next ping as soon as the pong is back) and waits for station 2 step k, which
// the pong writes as soon as it has taken station 1 step k. Each side ignores its own samples
// (same topic, same partition). The ping prints one JSON object: round-trip percentiles [us]
// (CLOCK_MONOTONIC, write start to take) and one-way = RTT / 2, as ddsperf reports it. The pong
// exits on the ping's sentinel (step -1) or after --seconds.
#include <fmt/core.h>
#include <time.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <iostream>
#include <mutex>
#include <string>
#include <vector>

#include "transport/endpoint.hpp"
#include "transport/participant.hpp"
#include "transport/topics.hpp"
#include "transport/wait_set.hpp"

namespace {

using dofc::transport::Participant;
using dofc::transport::Reader;
using dofc::transport::WaitSet;
using dofc::transport::Writer;
using Measurement = dofc_wire_Measurement;

int64_t MonotonicNs() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

struct Args {
  std::string role;
  uint32_t domain = 0;
  std::string partition;
  double rate_hz = 1000.0;
  long count = 5000;
  long warmup = 200;
  double seconds = 60.0;
  bool ignore_local = false;
  bool listener = false;
};

void AddOptions(CLI::App& app, Args& a) {
  app.add_option("role", a.role, "ping or pong")
      ->required()
      ->check(CLI::IsMember({"ping", "pong"}));
  app.add_option("--domain", a.domain, "DDS domain id")->required();
  app.add_option("--partition", a.partition, "DDS partition")->required();
  app.add_option("--rate", a.rate_hz, "pings per second; 0: next ping when the pong is back");
  app.add_option("--count", a.count, "timed round trips");
  app.add_option("--warmup", a.warmup, "untimed round trips first");
  app.add_option("--seconds", a.seconds, "give up after this long");
  app.add_flag("--listener", a.listener,
               "react in Cyclone's receive thread (on_data_available) instead of a waitset");
  app.add_flag("--ignore-local", a.ignore_local,
               "the reader does not get its own participant's samples (DDS_IGNORELOCAL)");
}

/// Waits until the reader and the writer have matched the other process (deadline `until_ns`).
/// Each endpoint also matches its own participant's unless `ignore_local`.
bool WaitMatched(const Writer<Measurement>& w, const Reader<Measurement>& r, bool ignore_local,
                 int64_t until_ns) {
  const uint32_t want = ignore_local ? 1 : 2;  // (callers pass ignore_local || listener)
  while (MonotonicNs() < until_ns) {
    if (w.Matched() >= want && r.Matched() >= want) return true;
    timespec ts{0, 5'000'000};
    nanosleep(&ts, nullptr);
  }
  return false;
}

double Percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<size_t>(q * static_cast<double>(v.size())))];
}

/// One side of the ping/pong: what an S/A pair node has for dofc/measurement.
struct Side {
  explicit Side(const Args& a)
      : p(Options(a)),
        w(p),
        r(p, dofc::transport::kMeasurementTopic, &dofc_wire_Measurement_desc, ReaderQos(a)),
        ws(p) {
    ws.Attach(r);
  }
  static dofc::transport::TransportOptions Options(const Args& a) {
    dofc::transport::TransportOptions o;  // loopback, as the testbed's nodes
    o.domain_id = a.domain;
    o.partition = a.partition;
    return o;
  }
  static dofc::transport::Qos ReaderQos(const Args& a) {
    dofc::transport::Qos q = dofc::transport::MeasurementQos();
    // A write from a reader's own listener that is delivered locally to that same reader waits
    // for the listener to return: a self-deadlock. So --listener implies --ignore-local.
    if (a.ignore_local || a.listener) dds_qset_ignorelocal(q.get(), DDS_IGNORELOCAL_PARTICIPANT);
    return q;
  }
  Participant p;
  Writer<Measurement> w;
  Reader<Measurement> r;
  WaitSet ws;
};

/// What both sides do with the samples they take: the pong answers station 1 step k with
/// station 2 step k (and notes the sentinel); the ping notes the answer's step and arrival.
struct Reaction {
  Side* side = nullptr;
  bool pong = false;
  std::vector<Measurement> got = std::vector<Measurement>(16);
  Measurement out{2, 0, 0, 0, 0, 0.0, 0.0};
  long answered = 0;
  std::atomic<bool> done{false};
  std::mutex mu;
  std::condition_variable cv;
  int64_t back_step = -2, back_ns = 0;  // guarded by mu

  void TakeAndReact() {
    side->r.Take(got, 16);
    const int64_t now = MonotonicNs();
    for (const Measurement& m : got) {
      if (pong && m.station == 1) {
        if (m.step < 0) {
          done = true;
          continue;
        }
        out.step = m.step;
        out.sample_step = m.step;
        out.source_time_ns = m.source_time_ns;
        if (side->w.Write(out) != DDS_RETCODE_OK) continue;  // not answered: the ping times out
        ++answered;
      } else if (!pong && m.station == 2) {
        {
          const std::lock_guard<std::mutex> lock(mu);
          back_step = m.step;
          back_ns = now;
        }
        cv.notify_one();
      }
    }
  }
};

/// --listener: the reaction runs in Cyclone's receive thread (on_data_available), as in
/// ddsperf's default mode, instead of in the main thread woken through the waitset.
void OnDataAvailable(dds_entity_t /*reader*/, void* arg) {
  static_cast<Reaction*>(arg)->TakeAndReact();
}

void SetListener(Side& side, Reaction* reaction) {
  dds_listener_t* l = reaction ? dds_create_listener(reaction) : nullptr;
  if (l) dds_lset_data_available(l, OnDataAvailable);
  dds_set_listener(side.r.handle(), l);
  if (l) dds_delete_listener(l);
}

int Pong(const Args& a) {
  Side side(a);
  Reaction x;
  x.side = &side;
  x.pong = true;
  const int64_t end = MonotonicNs() + static_cast<int64_t>(a.seconds * 1e9);
  if (a.listener) SetListener(side, &x);
  while (MonotonicNs() < end && !x.done) {
    if (a.listener) {
      timespec ts{0, 10'000'000};
      nanosleep(&ts, nullptr);
    } else {
      side.ws.Wait(std::chrono::milliseconds(100));
      x.TakeAndReact();
    }
  }
  if (a.listener) SetListener(side, nullptr);
  const long answered = x.answered;
  if (x.done) {
    std::fprintf(stderr, "hop_bench pong: %ld answered\n", answered);
    return 0;
  }
  std::fprintf(stderr, "hop_bench pong: no sentinel within %.0f s (%ld answered)\n", a.seconds,
               answered);
  return 1;
}

int Ping(const Args& a) {
  Side side(a);
  auto& [p, w, r, ws] = side;
  Reaction x;
  x.side = &side;
  const int64_t t_begin = MonotonicNs();
  if (!WaitMatched(w, r, a.ignore_local || a.listener, t_begin + 20'000'000'000)) {
    std::fprintf(stderr, "hop_bench ping: the pong did not match within 20 s\n");
    return 1;
  }
  if (a.listener) SetListener(side, &x);
  std::vector<double> rtt_us;
  rtt_us.reserve(static_cast<size_t>(a.count));
  const int64_t period_ns = a.rate_hz > 0 ? static_cast<int64_t>(1e9 / a.rate_hz) : 0;
  const int64_t end = t_begin + static_cast<int64_t>(a.seconds * 1e9);
  timespec next{};
  clock_gettime(CLOCK_MONOTONIC, &next);
  long lost = 0;
  Measurement m{};
  m.station = 1;
  for (long k = 0; k < a.warmup + a.count && MonotonicNs() < end; ++k) {
    if (period_ns > 0) {
      next.tv_nsec += period_ns;
      while (next.tv_nsec >= 1'000'000'000) {
        next.tv_nsec -= 1'000'000'000;
        ++next.tv_sec;
      }
      clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &next, nullptr);
    }
    m.step = k;
    const int64_t t0 = MonotonicNs();
    m.source_time_ns = t0;
    if (w.Write(m) != DDS_RETCODE_OK) {
      ++lost;
      continue;
    }
    bool back = false;
    int64_t t1 = 0;
    const int64_t give_up = t0 + 1'000'000'000;
    if (a.listener) {
      std::unique_lock<std::mutex> lock(x.mu);
      back = x.cv.wait_for(lock, std::chrono::seconds(1), [&] { return x.back_step == k; });
      t1 = x.back_ns;
    } else {
      while (x.back_step != k && MonotonicNs() < give_up) {
        ws.Wait(std::chrono::nanoseconds(give_up - MonotonicNs()));
        x.TakeAndReact();
      }
      back = x.back_step == k;
      t1 = x.back_ns;
    }
    if (!back) {
      ++lost;
      continue;
    }
    if (k >= a.warmup) rtt_us.push_back(static_cast<double>(t1 - t0) / 1e3);
  }
  if (a.listener) SetListener(side, nullptr);
  m.step = -1;
  if (w.Write(m) != DDS_RETCODE_OK) std::cerr << "hop_bench: the end marker was not written\n";
  w.WaitForAcks(std::chrono::seconds(2));
  const double p50 = Percentile(rtt_us, 0.5), p90 = Percentile(rtt_us, 0.9),
               p99 = Percentile(rtt_us, 0.99), mx = Percentile(rtt_us, 1.0);
  double mean = 0.0;
  for (double t : rtt_us) mean += t;
  mean = rtt_us.empty() ? 0.0 : mean / static_cast<double>(rtt_us.size());
  std::printf(
      "{\"rate_hz\": %g, \"roundtrips\": %zu, \"lost\": %ld, \"c_struct_bytes\": %zu, "
      "\"rtt_us\": {\"p50\": %.2f, \"p90\": %.2f, \"p99\": %.2f, \"max\": %.2f, \"mean\": %.2f}, "
      "\"one_way_us\": {\"p50\": %.2f, \"p90\": %.2f, \"p99\": %.2f}}\n",
      a.rate_hz, rtt_us.size(), lost, sizeof(Measurement), p50, p90, p99, mx, mean, p50 / 2,
      p90 / 2, p99 / 2);
  return rtt_us.empty() ? 1 : 0;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    CLI::App app{"One DDS hop on dofc/measurement, ping/pong between two processes"};
    Args a;
    AddOptions(app, a);
    CLI11_PARSE(app, argc, argv);
    return a.role == "ping" ? Ping(a) : Pong(a);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "hop_bench: %s\n", e.what());
    return 2;
  }
}
