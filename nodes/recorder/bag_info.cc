#include "recorder/bag_info.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <set>

#include "record/byte_io.hpp"
#include "recorder/topic_codec.hpp"

namespace dofc::recorder {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

// The recorder's summary: from the file's metadata, else the sidecar.
json Losses(const std::string& file, const record::RecordingInfo& info, std::string& source) {
  for (const auto& m : info.metadata) {
    if (m.name != "dofc.recording") continue;
    const auto it = m.values.find("summary");
    if (it == m.values.end()) continue;
    try {
      source = "file metadata (dofc.recording)";
      return json::parse(it->second);
    } catch (const json::exception&) {
    }
  }
  const fs::path sidecar = fs::path(file).replace_extension(".json");
  std::error_code ec;
  if (fs::exists(sidecar, ec)) {
    try {
      source = "sidecar " + sidecar.string();
      return json::parse(std::ifstream(sidecar));
    } catch (const json::exception&) {
    }
  }
  source =
      "unknown: no dofc.recording metadata and no sidecar (not a dofc recording, or the "
      "recorder did not close it)";
  return json();
}

}  // namespace

bool ExportDecodes(const record::Channel& channel, const record::Schema* schema) {
  if (channel.message_encoding == "protobuf") {
    return schema != nullptr && schema->encoding == "protobuf";
  }
  return channel.message_encoding == "cdr" && FindTopic(channel.topic) != nullptr;
}

std::string IsoTime(uint64_t ns) {
  const auto secs = static_cast<time_t>(ns / 1000000000ULL);
  std::tm tm{};
  gmtime_r(&secs, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%S", &tm);
  return fmt::format("{}.{:09d}Z", buf, ns % 1000000000ULL);
}

json BagInfoJson(const std::string& file, const record::McapReader& reader) {
  const record::RecordingInfo& info = reader.info();
  const record::Statistics& s = info.statistics;
  json j;
  j["file"] = file;
  j["file_size"] = info.file_size;
  j["complete"] = info.from_summary || !info.truncated;
  j["truncated"] = info.truncated;
  if (info.truncated) {
    j["readable_bytes"] = info.valid_end_offset;
    j["truncation"] = info.truncation;
  }
  j["read_via"] = info.from_summary ? "summary" : "linear scan";
  if (!info.summary_gaps.empty()) j["summary_gaps"] = info.summary_gaps;
  j["profile"] = info.profile;
  j["library"] = info.library;
  j["messages"] = s.message_count;
  j["chunks"] = std::max<uint64_t>(s.chunk_count, info.chunk_indexes.size());
  if (!info.from_summary) j["unchunked_messages"] = info.unchunked_messages;
  j["unknown_records"] = info.unknown_records;
  std::set<std::string> comps;
  uint64_t compressed = 0, uncompressed = 0;
  for (const auto& c : info.chunk_indexes) {
    comps.insert(c.compression == record::Compression::kNone
                     ? "none"
                     : std::string(record::CompressionName(c.compression)));
    compressed += c.compressed_size;
    uncompressed += c.uncompressed_size;
  }
  j["compression"] = comps;
  j["compressed_bytes"] = compressed;
  j["uncompressed_bytes"] = uncompressed;
  j["start_time_ns"] = s.message_start_time_ns;
  j["end_time_ns"] = s.message_end_time_ns;
  j["start_time"] = IsoTime(s.message_start_time_ns);
  j["end_time"] = IsoTime(s.message_end_time_ns);
  j["duration_s"] = static_cast<double>(s.message_end_time_ns - s.message_start_time_ns) / 1e9;
  json channels = json::array();
  for (const auto& [id, c] : info.channels) {
    const auto sc = info.schemas.find(c.schema_id);
    const auto n = s.channel_message_counts.find(id);
    channels.push_back(
        {{"id", id},
         {"topic", c.topic},
         {"message_encoding", c.message_encoding},
         {"schema", sc == info.schemas.end() ? "" : sc->second.name},
         {"schema_encoding", sc == info.schemas.end() ? "" : sc->second.encoding},
         {"messages", n == s.channel_message_counts.end() ? 0 : n->second},
         {"decodable", ExportDecodes(c, sc == info.schemas.end() ? nullptr : &sc->second)}});
  }
  j["channels"] = channels;
  json schemas = json::array();
  for (const auto& [id, sc] : info.schemas) {
    schemas.push_back(
        {{"id", id}, {"name", sc.name}, {"encoding", sc.encoding}, {"bytes", sc.data.size()}});
  }
  j["schemas"] = schemas;
  json attachments = json::array();
  for (const auto& a : info.attachments) {
    attachments.push_back({{"name", a.name},
                           {"media_type", a.media_type},
                           {"bytes", a.data_size},
                           {"log_time_ns", a.log_time_ns},
                           {"create_time_ns", a.create_time_ns},
                           {"offset", a.offset}});
  }
  j["attachments"] = attachments;
  json metadata = json::array();
  for (const auto& m : info.metadata) {
    json values = json::object();
    for (const auto& [k, v] : m.values) values[k] = v;
    metadata.push_back({{"name", m.name}, {"metadata", values}});
  }
  j["metadata"] = metadata;
  std::string source;
  const json losses = Losses(file, info, source);
  j["loss_source"] = source;
  if (losses.is_object() && losses.contains("topics")) {
    json per = json::object();
    for (const auto& [topic, t] : losses["topics"].items()) {
      per[topic] = {{"received", t.value("received", 0)},
                    {"lost_in_dds", t.value("lost_in_dds", 0)},
                    {"dropped_by_recorder", t.value("dropped_by_recorder", 0)},
                    {"injected", t.value("injected", 0)},
                    {"step_gaps", t.value("step_gaps", 0)}};
    }
    j["losses"] = per;
    j["injected_source"] = losses.value("injected_source", "");
  }
  return j;
}

int RunBagInfo(const std::string& file, bool as_json) {
  const record::FileSource src(file);
  const record::McapReader reader(src);
  const json j = BagInfoJson(file, reader);
  if (as_json) {
    std::cout << j.dump(2) << '\n';
    return 0;
  }
  std::cout << fmt::format("file:      {} ({} bytes, {})\n", file, j["file_size"].get<uint64_t>(),
                           j["read_via"].get<std::string>());
  if (j["truncated"].get<bool>()) {
    std::cout << fmt::format(
        "TRUNCATED: readable up to byte {} ({}); `dofc bag recover {}` "
        "rewrites it with a summary\n",
        j["readable_bytes"].get<uint64_t>(), j["truncation"].get<std::string>(), file);
  }
  std::cout << fmt::format("library:   {}\nmessages:  {}\nchunks:    {} ({}; {} -> {} bytes)\n",
                           j["library"].get<std::string>(), j["messages"].get<uint64_t>(),
                           j["chunks"].get<size_t>(), j["compression"].dump(),
                           j["uncompressed_bytes"].get<uint64_t>(),
                           j["compressed_bytes"].get<uint64_t>());
  std::cout << fmt::format("start:     {}\nend:       {}\nduration:  {:.3f} s\nchannels:\n",
                           j["start_time"].get<std::string>(), j["end_time"].get<std::string>(),
                           j["duration_s"].get<double>());
  for (const auto& c : j["channels"]) {
    std::cout << fmt::format("  {:3d} {:20s} {:9d} msgs  {} / {} ({}){}\n", c["id"].get<int>(),
                             c["topic"].get<std::string>(), c["messages"].get<uint64_t>(),
                             c["message_encoding"].get<std::string>(),
                             c["schema"].get<std::string>(),
                             c["schema_encoding"].get<std::string>(),
                             c["decodable"].get<bool>() ? "" : "  [bag export cannot decode]");
  }
  for (const auto& a : j["attachments"]) {
    std::cout << fmt::format("attachment: {} ({}, {} bytes)\n", a["name"].get<std::string>(),
                             a["media_type"].get<std::string>(), a["bytes"].get<uint64_t>());
  }
  for (const auto& m : j["metadata"]) {
    std::cout << fmt::format("metadata:  {} ({} keys)\n", m["name"].get<std::string>(),
                             m["metadata"].size());
  }
  std::cout << "losses (" << j["loss_source"].get<std::string>() << "):\n";
  if (j.contains("losses")) {
    std::cout << fmt::format("  {:20s} {:>10s} {:>12s} {:>12s} {:>10s} {:>10s}\n", "topic",
                             "received", "lost in DDS", "recorder", "injected", "step gaps");
    for (const auto& [topic, l] : j["losses"].items()) {
      std::cout << fmt::format("  {:20s} {:10d} {:12d} {:12d} {:10d} {:10d}\n", topic,
                               l["received"].get<uint64_t>(), l["lost_in_dds"].get<uint64_t>(),
                               l["dropped_by_recorder"].get<uint64_t>(),
                               l["injected"].get<uint64_t>(), l["step_gaps"].get<uint64_t>());
    }
    std::cout << "  injected: " << j.value("injected_source", "") << '\n';
  }
  return 0;
}

}  // namespace dofc::recorder
