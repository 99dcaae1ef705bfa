#pragma once

#include <string>

#include <nlohmann/json.hpp>

#include "record/mcap_reader.hpp"

namespace dofc::recorder {

/// `dofc bag info FILE [--json]`: channels, schemas, counts per topic, time range, chunks and
/// compression, and the loss figures (from the file's "dofc.recording" metadata, else the
/// sidecar <stem>.json, else "unknown"). A truncated file is read up to its last complete
/// chunk and said so. Returns 0. @throws record::RecordError for a file that is not MCAP or
/// is corrupt (the CLI prints it and exits 2).
int RunBagInfo(const std::string& file, bool json);

/// The info of `reader` (opened on `file`) as JSON (what `bag info --json` prints).
nlohmann::json BagInfoJson(const std::string& file, const record::McapReader& reader);

/// True when `dofc bag export` decodes the channel: protobuf with a protobuf schema (its
/// FileDescriptorSet), or cdr on a dofc/* topic (the wire types). Others (ros2msg, json, …) are
/// listed by `bag info` but not decoded.
bool ExportDecodes(const record::Channel& channel, const record::Schema* schema);

/// Formats ns since the epoch as "2026-12-13T13:04:55.123456789Z".
std::string IsoTime(uint64_t ns);

}  // namespace dofc::recorder
