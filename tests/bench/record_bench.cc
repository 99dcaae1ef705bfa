// Recording benchmark (not a test): sustained `dofc record` rate on loopback for 100 B and
// 64 kB samples (messages/s, MB/s, and what was lost), and the MCAP writer alone against `dd`
// writing the same number of bytes to the same file system, in the same run.
//
//   record_bench --dofc PATH [--dir DIR] [--seconds S] [--mb M] > results.json
//
// Also the cost of time-bounded chunks: the recorder's rate with `--chunk-ms` 250 (the default)
// and 3600000 (chunks closed by size only, as before), and a realtime testbed recording rewritten
// with chunk windows of 50 ms … off: file size, chunk count and zstd ratio per window.
//
// The publisher is a reliable KEEP_ALL dofc/plant_state writer (flow-controlled by the
// recorder's acknowledgements, so "as fast as the recorder keeps up" and nothing is dropped by
// the writer's history); the step numbers let the recorder count gaps. The recorder is the real
// `dofc record` process with default options (protobuf, zstd, 1 MiB / 250 ms chunks).
#include <fcntl.h>
#include <fmt/format.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <nlohmann/json.hpp>
#include <random>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "record/byte_io.hpp"
#include "record/mcap_reader.hpp"
#include "record/mcap_writer.hpp"
#include "transport/endpoint.hpp"
#include "transport/participant.hpp"
#include "transport/topics.hpp"

namespace {

namespace fs = std::filesystem;
using json = nlohmann::ordered_json;
using Clock = std::chrono::steady_clock;

double Seconds(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double>(b - a).count();
}

pid_t Spawn(const std::vector<std::string>& args, const std::string& log) {
  std::vector<std::string> a = args;
  std::vector<char*> argv;
  for (auto& s : a) argv.push_back(s.data());
  argv.push_back(nullptr);
  const pid_t pid = fork();
  if (pid == 0) {
    const int fd = open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    dup2(fd, 1);
    dup2(fd, 2);
    execv(argv[0], argv.data());
    _exit(127);
  }
  return pid;
}

std::string Slurp(const std::string& p) {
  std::stringstream ss;
  ss << std::ifstream(p).rdbuf();
  return ss.str();
}

int WaitExit(pid_t pid, std::chrono::seconds deadline) {
  const auto end = Clock::now() + deadline;
  int status = 0;
  while (Clock::now() < end) {
    if (waitpid(pid, &status, WNOHANG) == pid) return WIFEXITED(status) ? WEXITSTATUS(status) : 128;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  kill(pid, SIGKILL);
  waitpid(pid, &status, 0);
  return -1;
}

// modal_displacement length giving a PlantState of `bytes` serialized bytes (XCDR1: 4-byte
// header, 4 x 8 scalars, three sequences: 4 + pad 4 + 8k, 4, 4).
uint32_t DoublesFor(size_t bytes) { return static_cast<uint32_t>((bytes - 4 - 32 - 8 - 8) / 8); }

json RecordCase(const std::string& dofc, const fs::path& dir, size_t bytes, double seconds,
                bool write_batch, double chunk_ms) {
  std::random_device rd;
  const uint32_t domain = 1 + rd() % 200;
  const std::string partition = fmt::format("dofc-bench-{}-{}", getpid(), rd());
  const fs::path file = dir / fmt::format("bench-{}.mcap", bytes);
  const std::string log = (dir / fmt::format("bench-{}.log", bytes)).string();
  const pid_t rec =
      Spawn({dofc, "record", "--domain", std::to_string(domain), "--partition", partition,
             "--topics", "dofc/plant_state", "--expect-pairs", "0", "--out", file.string(),
             "--max-duration", "600", "--chunk-ms", fmt::format("{}", chunk_ms)},
            log);
  dofc::transport::TransportOptions to;
  to.domain_id = domain;
  to.partition = partition;
  // Cyclone's WriteBatch packs several samples into one packet on the publisher's side.
  if (write_batch) {
    to.config_xml =
        "<CycloneDDS><Domain id=\"any\"><Internal><WriteBatch>true</WriteBatch>"
        "</Internal></Domain></CycloneDDS>";
  }
  dofc::transport::Participant p(to);
  dofc::transport::Qos qos;
  dds_qset_reliability(qos.get(), DDS_RELIABILITY_RELIABLE, DDS_SECS(10));
  dds_qset_durability(qos.get(), DDS_DURABILITY_VOLATILE);
  dds_qset_history(qos.get(), DDS_HISTORY_KEEP_ALL, 0);
  dofc::transport::Writer<dofc_wire_PlantState> w(p, dofc::transport::kPlantStateTopic,
                                                  &dofc_wire_PlantState_desc, qos);
  dofc::transport::Writer<dofc_wire_NodeStatus> status(p);
  const auto ready_by = Clock::now() + std::chrono::seconds(60);
  while (Slurp(log).find("ready (matched)") == std::string::npos && Clock::now() < ready_by) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  std::vector<double> x(DoublesFor(bytes), 0.5);
  dofc_wire_PlantState s{};
  s.modal_displacement = {static_cast<uint32_t>(x.size()), static_cast<uint32_t>(x.size()),
                          x.data(), false};
  int64_t n = 0, errors = 0;
  const auto t0 = Clock::now();
  const auto until =
      t0 + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(seconds));
  while (Clock::now() < until) {
    for (int i = 0; i < 64; ++i) {
      s.step = n++;
      if (w.Write(s) != DDS_RETCODE_OK) ++errors;
    }
  }
  const auto t1 = Clock::now();
  dds_write_flush(w.handle());  // the last partial batch (WriteBatch) goes out now
  const dds_return_t acked = w.WaitForAcks(std::chrono::seconds(60));
  const auto t2 = Clock::now();
  dofc_wire_NodeStatus done{};
  std::snprintf(done.name, sizeof done.name, "plant");
  done.state = dofc_wire_NODE_DONE;
  if (status.Write(done) != DDS_RETCODE_OK) ++errors;
  const int rc = WaitExit(rec, std::chrono::seconds(120));
  const json side = json::parse(std::ifstream(fs::path(file).replace_extension(".json")));
  const auto& t = side["topics"]["dofc/plant_state"];
  // Rate at the recorder: messages over the span of their receive times.
  const dofc::record::FileSource src(file.string());
  const dofc::record::McapReader reader(src);
  const auto& st = reader.info().statistics;
  const double span_s =
      static_cast<double>(st.message_end_time_ns - st.message_start_time_ns) / 1e9;
  const double received = t["received"].get<double>();
  uint64_t compressed = 0, uncompressed = 0;
  for (const auto& c : reader.info().chunk_indexes) {
    compressed += c.compressed_size;
    uncompressed += c.uncompressed_size;
  }
  json j = {{"sample_bytes", bytes},
            {"publisher_write_batch", write_batch},
            {"chunk_ms", chunk_ms},
            {"chunks", reader.info().chunk_indexes.size()},
            {"zstd_ratio", static_cast<double>(uncompressed) / static_cast<double>(compressed)},
            {"published", n},
            {"write_errors", errors},
            {"publish_s", Seconds(t0, t1)},
            {"acked_after_s", Seconds(t1, t2)},
            {"all_acked", acked == DDS_RETCODE_OK},
            {"recorded", st.message_count},
            {"received", t["received"]},
            {"lost_in_dds", t["lost_in_dds"]},
            {"step_gaps", t["step_gaps"]},
            {"dropped_by_recorder", t["dropped_by_recorder"]},
            {"recorder_exit", rc},
            {"span_s", span_s},
            {"msgs_per_s", received / span_s},
            {"mb_per_s", received * static_cast<double>(bytes) / span_s / 1e6},
            {"file_bytes", fs::file_size(file)}};
  fs::remove(file);
  return j;
}

// What smaller chunks cost in file size: a realtime testbed recording (Ex. 2.1, 100 Hz, every
// topic) rewritten with McapWriter (zstd level 1, 1 MiB, the recorder's defaults) closing
// chunks after `window_ms` of log time (0: by size only).
json ChunkWindowCost(const std::string& dofc, const fs::path& dir) {
  const fs::path scenario = dir / "chunk-cost.pbtxt";
  std::ofstream(scenario) << "name: \"ex21\"\n"
                          << "structure { chain { dof: 10 masses: [1] springs: [10] boundary: "
                             "FIXED_FIXED } modal_damping: 0.005 }\n"
                          << "pairs { stations: [2, 9] }\n"
                          << "design { added_damping: [0.05, 0.025] }\n"
                          << "initial { thesis_step: true }\n"
                          << "run { mode: REALTIME rate_hz: 100 duration_s: 10 }\n";
  const fs::path out = dir / "chunk-cost";
  const pid_t run =
      Spawn({dofc, "testbed", "run", scenario.string(), "--out", out.string(), "--quiet"},
            (dir / "chunk-cost.log").string());
  const int rc = WaitExit(run, std::chrono::seconds(300));
  json result = {{"testbed_exit", rc}, {"windows", json::array()}};
  const fs::path file = out / "recording.mcap";
  if (!fs::exists(file)) return result;
  const dofc::record::FileSource src(file.string());
  const dofc::record::McapReader reader(src);
  const auto& info = reader.info();
  result["messages"] = info.statistics.message_count;
  result["duration_s"] = static_cast<double>(info.statistics.message_end_time_ns -
                                             info.statistics.message_start_time_ns) /
                         1e9;
  for (double window_ms : {0.0, 1000.0, 500.0, 250.0, 100.0, 50.0}) {
    dofc::record::MemorySink sink;
    dofc::record::WriterOptions o;
    o.chunk_duration_ns = static_cast<uint64_t>(window_ms * 1e6);
    dofc::record::McapWriter w(sink, o);
    std::map<uint16_t, uint16_t> sid, cid;
    for (const auto& [id, sc] : info.schemas) sid[id] = w.AddSchema(sc.name, sc.encoding, sc.data);
    for (const auto& [id, c] : info.channels) {
      cid[id] = w.AddChannel(c.topic, c.message_encoding, sid[c.schema_id], c.metadata);
    }
    uint64_t payload = 0;
    reader.ReadMessages([&](const dofc::record::MessageView& m, const dofc::record::Channel&) {
      w.Write(cid[m.channel_id], m.sequence, m.log_time_ns, m.publish_time_ns, m.data, m.size);
      payload += m.size;
    });
    w.Close();
    const dofc::record::MemorySource again(sink.bytes(), "rewritten");
    const dofc::record::McapReader r2(again);
    uint64_t compressed = 0, uncompressed = 0;
    for (const auto& c : r2.info().chunk_indexes) {
      compressed += c.compressed_size;
      uncompressed += c.uncompressed_size;
    }
    result["windows"].push_back(
        {{"chunk_ms", window_ms == 0.0 ? json(nullptr) : json(window_ms)},
         {"chunks", r2.info().chunk_indexes.size()},
         {"file_bytes", sink.bytes().size()},
         {"payload_bytes", payload},
         {"zstd_ratio", static_cast<double>(uncompressed) / static_cast<double>(compressed)},
         {"file_over_payload",
          static_cast<double>(sink.bytes().size()) / static_cast<double>(payload)}});
    std::cerr << result["windows"].back().dump() << '\n';
  }
  fs::remove_all(out);
  return result;
}

// The MCAP writer alone (no DDS) vs dd, both writing `mb` MB to `dir` (page cache, then
// fsync'd: each timing includes its fsync).
json WriterVsDd(const fs::path& dir, size_t bytes, double mb, dofc::record::Compression c) {
  const fs::path file = dir / "writer.mcap";
  const auto count = static_cast<uint64_t>(mb * 1e6 / static_cast<double>(bytes));
  std::vector<uint8_t> payload(bytes);
  std::mt19937 rng(7);
  for (auto& b : payload) b = static_cast<uint8_t>(rng() & 0x0f);  // compressible-ish noise
  const auto t0 = Clock::now();
  {
    dofc::record::FileSink sink(file.string());
    dofc::record::WriterOptions o;
    o.compression = c;
    dofc::record::McapWriter w(sink, o);
    const uint16_t sid = w.AddSchema("bench", "protobuf", {});
    const uint16_t ch = w.AddChannel("bench", "protobuf", sid);
    for (uint64_t i = 0; i < count; ++i) {
      w.Write(ch, static_cast<uint32_t>(i), 1000 + i, 1000 + i, payload.data(), payload.size());
    }
    w.Close();
    sink.Close(/*sync=*/true);
  }
  const double writer_s = Seconds(t0, Clock::now());
  const auto file_bytes = fs::file_size(file);
  fs::remove(file);
  const fs::path ddf = dir / "dd.bin";
  const auto blocks = (count * bytes + (1 << 20) - 1) >> 20;
  const std::string cmd = fmt::format("dd if=/dev/zero of={} bs=1M count={} conv=fsync status=none",
                                      ddf.string(), blocks);
  const auto d0 = Clock::now();
  const int rc = std::system(cmd.c_str());
  const double dd_s = Seconds(d0, Clock::now());
  fs::remove(ddf);
  const double payload_mb = static_cast<double>(count * bytes) / 1e6;
  return {{"sample_bytes", bytes},
          {"compression", c == dofc::record::Compression::kNone ? "none" : "zstd"},
          {"messages", count},
          {"payload_mb", payload_mb},
          {"file_mb", static_cast<double>(file_bytes) / 1e6},
          {"writer_s", writer_s},
          {"writer_payload_mb_per_s", payload_mb / writer_s},
          {"writer_msgs_per_s", static_cast<double>(count) / writer_s},
          {"dd_s", dd_s},
          {"dd_rc", rc},
          {"dd_mb_per_s", static_cast<double>(blocks << 20) / 1e6 / dd_s},
          {"writer_time_over_dd_time", writer_s / dd_s}};
}

}  // namespace

int main(int argc, char** argv) {
  std::string dofc;
  fs::path dir = fs::temp_directory_path();
  double seconds = 5.0, mb = 256.0;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string a = argv[i];
    if (a == "--dofc") dofc = argv[i + 1];
    if (a == "--dir") dir = argv[i + 1];
    if (a == "--seconds") seconds = std::stod(argv[i + 1]);
    if (a == "--mb") mb = std::stod(argv[i + 1]);
  }
  if (dofc.empty()) {
    std::cerr << "usage: record_bench --dofc PATH [--dir DIR] [--seconds S] [--mb M]\n";
    return 2;
  }
  json out;
  out["machine"] = {{"cpus", std::thread::hardware_concurrency()}};
  out["seconds_per_case"] = seconds;
  out["record"] = json::array();
  // The default 250 ms chunks, and chunks by size only (3600000 ms) for the batched cases.
  for (size_t bytes : {size_t{100}, size_t{65536}}) {
    for (bool batch : {false, true}) {
      for (double chunk_ms : {250.0, 3600000.0}) {
        if (chunk_ms > 250.0 && !batch) continue;
        out["record"].push_back(RecordCase(dofc, dir, bytes, seconds, batch, chunk_ms));
        std::cerr << out["record"].back().dump() << '\n';
      }
    }
  }
  out["chunk_window_cost"] = ChunkWindowCost(dofc, dir);
  out["writer_vs_dd"] = json::array();
  // Three rounds, interleaved, so that page-cache and disk noise hits both alike; the README
  // reports the medians.
  for (int round = 0; round < 3; ++round) {
    for (size_t bytes : {size_t{100}, size_t{65536}}) {
      for (auto c : {dofc::record::Compression::kNone, dofc::record::Compression::kZstd}) {
        json r = WriterVsDd(dir, bytes, mb, c);
        r["round"] = round;
        out["writer_vs_dd"].push_back(r);
        std::cerr << r.dump() << '\n';
      }
    }
  }
  // Medians of the writer/dd time ratio per case.
  json medians = json::array();
  for (size_t bytes : {size_t{100}, size_t{65536}}) {
    for (const char* c : {"none", "zstd"}) {
      std::vector<double> r;
      for (const auto& x : out["writer_vs_dd"]) {
        if (x["sample_bytes"] == bytes && x["compression"] == c) {
          r.push_back(x["writer_time_over_dd_time"].get<double>());
        }
      }
      std::sort(r.begin(), r.end());
      medians.push_back({{"sample_bytes", bytes},
                         {"compression", c},
                         {"median_writer_time_over_dd_time", r[r.size() / 2]}});
    }
  }
  out["writer_vs_dd_medians"] = medians;
  std::cout << out.dump(2) << '\n';
  return 0;
}
