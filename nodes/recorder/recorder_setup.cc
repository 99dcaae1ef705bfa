#include "recorder/recorder_setup.hpp"

#include <fmt/format.h>

#include <charconv>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>

#include "model/input_error.hpp"
#include "record/mcap_types.hpp"
#include "transport/transport_options.hpp"

namespace dofc::recorder {

namespace fs = std::filesystem;
using model::InputError;
using nlohmann::json;

std::optional<uint32_t> DomainFromEnvironment() {
  const char* text = std::getenv("DOFC_DOMAIN");
  if (text == nullptr) return std::nullopt;
  const std::string value(text);
  uint64_t domain = 0;
  const auto [end, ec] = std::from_chars(value.data(), value.data() + value.size(), domain);
  if (value.empty() || ec != std::errc() || end != value.data() + value.size() ||
      domain > transport::kMaxDomainId) {
    throw model::InputError(fmt::format(
        "$DOFC_DOMAIN = '{}': expected a DDS domain id, an integer 0..{}; set it to the run's "
        "domain, unset it for domain 0, or pass --domain",
        value, transport::kMaxDomainId));
  }
  return static_cast<uint32_t>(domain);
}

std::string PartitionFromEnvironment() {
  const char* text = std::getenv("DOFC_PARTITION");
  return text != nullptr ? text : "";
}

RecorderRun ResolveRun(const RecorderOptions& o) {
  RecorderRun r;
  if (!o.join_dir.empty()) {
    const fs::path run_json = fs::path(o.join_dir) / "run.json";
    std::ifstream f(run_json);
    if (!f) {
      throw InputError(
          fmt::format("dofc record --join {}: no {} (is this the --out directory of "
                      "a `dofc testbed run`?)",
                      o.join_dir, run_json.string()));
    }
    json j;
    try {
      j = json::parse(f);
      r.domain = j.at("domain").get<uint32_t>();
      r.partition = j.value("partition", "");
      if (j.contains("stations")) r.pairs = static_cast<int>(j["stations"].size());
    } catch (const json::exception& e) {
      throw InputError(
          fmt::format("{}: not a testbed run.json ({}); it needs 'domain' and "
                      "'partition'",
                      run_json.string(), e.what()));
    }
  } else {
    if (const auto domain = DomainFromEnvironment()) r.domain = *domain;
    r.partition = PartitionFromEnvironment();
  }
  if (o.domain_id >= 0) r.domain = static_cast<uint32_t>(o.domain_id);
  if (!o.partition.empty()) r.partition = o.partition;
  if (o.expect_pairs >= 0) r.pairs = o.expect_pairs;
  return r;
}

std::vector<const TopicCodec*> SelectTopics(const RecorderOptions& o) {
  std::vector<const TopicCodec*> topics;
  if (o.topics.empty()) {
    for (const auto& t : AllTopics()) topics.push_back(t.get());
  } else {
    for (const auto& name : o.topics) {
      const TopicCodec* t = FindTopic(name);
      if (t == nullptr) {
        std::string known;
        for (const auto& k : AllTopics()) known += std::string(" ") + k->topic();
        throw InputError(
            fmt::format("dofc record --topics: unknown topic '{}'; known:{}", name, known));
      }
      topics.push_back(t);
    }
  }
  return topics;
}

RecordingFileOptions RecordingFileOptionsFrom(const RecorderOptions& o) {
  RecordingFileOptions fo;
  fo.path = !o.out.empty()        ? o.out
            : !o.join_dir.empty() ? (fs::path(o.join_dir) / "recording.mcap").string()
                                  : std::string("recording.mcap");
  fo.encoding = o.encoding;
  if (o.encoding != "protobuf" && o.encoding != "cdr") {
    throw InputError(fmt::format("dofc record --encoding {}: use protobuf or cdr", o.encoding));
  }
  try {
    fo.mcap.compression = record::ParseCompression(o.compression);
  } catch (const std::invalid_argument& e) {
    throw InputError(fmt::format("dofc record --compression: {}", e.what()));
  }
  fo.mcap.chunk_size_bytes = static_cast<uint64_t>(o.chunk_kb * 1024.0);
  if (!(o.chunk_ms > 0.0) || o.chunk_ms > 3.6e6) {
    throw InputError(
        fmt::format("dofc record --chunk-ms {}: must be > 0 and at most 3600000 "
                    "(one hour)",
                    o.chunk_ms));
  }
  fo.mcap.chunk_duration_ns = static_cast<uint64_t>(o.chunk_ms * 1e6);
  fo.split_size_bytes = static_cast<uint64_t>(o.split_size_mb * 1024.0 * 1024.0);
  fo.split_duration_s = o.split_duration_s;
  fo.snapshot_s = o.snapshot_s;
  fo.buffer_bytes = static_cast<size_t>(o.buffer_mb * 1024.0 * 1024.0);
  return fo;
}

}  // namespace dofc::recorder
