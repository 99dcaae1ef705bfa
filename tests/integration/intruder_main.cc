// dofc_intruder: a participant that tries to command an actuator, for the security tests.
//   dofc_intruder DOMAIN PARTITION STATION PUBLISH_PARTITION [SECURE_DIR IDENTITY]
// Publishes dofc/command samples for STATION in PUBLISH_PARTITION every 2 ms with force 777 N,
// stamped far ahead of any plant step (a run that accepted one would hold it), until SIGTERM or
// SIGINT; then prints "written N" and exits 0. If it cannot create its participant or writer
// (e.g. refused by DDS Security) it prints "error: WHAT" and exits 3.
#include <signal.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <string>
#include <thread>

#include "transport/endpoint.hpp"
#include "transport/participant.hpp"
#include "transport/security_files.hpp"
#include "transport/topics.hpp"

namespace {
std::atomic<bool> g_stop{false};
void OnSignal(int) { g_stop = true; }
}  // namespace

int main(int argc, char** argv) {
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
