#include "record/mcap_recover.hpp"

#include <map>

namespace dofc::record {

RecoverResult RecoverMcap(const Source& input, Sink& output, const WriterOptions& options) {
  ReaderOptions ro;
  ro.use_summary = false;
  ro.skip_bad_chunks = true;
  const McapReader reader(input, ro);
  const RecordingInfo& info = reader.info();
  RecoverResult result;
  result.chunks_read = info.chunk_indexes.size();
  result.bad_chunks = info.bad_chunks;
  result.input_truncated = info.truncated;
  result.truncation = info.truncation;
  result.input_valid_bytes = info.valid_end_offset;

  WriterOptions wo = options;
  wo.profile = info.profile;
  McapWriter writer(output, wo);
  std::map<uint16_t, uint16_t> schema_id;
  for (const auto& [id, s] : info.schemas) schema_id[id] = writer.AddSchema(s.name, s.encoding, s.data);
  std::map<uint16_t, uint16_t> channel_id;
  for (const auto& [id, c] : info.channels) {
    const auto it = schema_id.find(c.schema_id);
    channel_id[id] = writer.AddChannel(c.topic, c.message_encoding,
                                       it == schema_id.end() ? uint16_t{0} : it->second,
                                       c.metadata);
  }
  reader.ReadMessages([&](const MessageView& m, const Channel&) {
    writer.Write(channel_id.at(m.channel_id), m.sequence, m.log_time_ns, m.publish_time_ns, m.data,
                 m.size);
    ++result.messages;
  });
  for (const auto& md : info.metadata) writer.AddMetadata(md);
  writer.Close();
  return result;
}

}  // namespace dofc::record
