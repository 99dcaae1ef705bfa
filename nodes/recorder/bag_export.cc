#include "recorder/bag_export.hpp"

#include <fmt/format.h>
#include <google/protobuf/descriptor.pb.h>
#include <google/protobuf/dynamic_message.h>

#include <algorithm>
#include <fstream>
#include <iostream>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <vector>

#include "model/input_error.hpp"
#include "record/byte_io.hpp"
#include "record/mcap_reader.hpp"
#include "record/record_error.hpp"
#include "recorder/topic_codec.hpp"

namespace dofc::recorder {
namespace {

namespace gp = google::protobuf;
using json = nlohmann::ordered_json;

// Decodes the payloads of one channel into protobuf messages.
class ChannelDecoder {
 public:
  ChannelDecoder(const std::string& file, const record::Channel& channel,
                 const record::Schema* schema)
      : channel_(channel) {
    if (channel.message_encoding == "protobuf") {
      if (schema == nullptr || schema->encoding != "protobuf") {
        throw record::RecordError(file, fmt::format("channel {} ({}) is protobuf but has no "
                                                    "protobuf schema",
                                                    channel.id, channel.topic));
      }
      gp::FileDescriptorSet set;
      if (!set.ParseFromArray(schema->data.data(), static_cast<int>(schema->data.size()))) {
        throw record::RecordError(
            file, fmt::format("schema '{}' is not a FileDescriptorSet", schema->name));
      }
      for (const auto& f : set.file()) {
        if (pool_.BuildFile(f) == nullptr) {
          throw record::RecordError(
              file, fmt::format("schema '{}': file {} does not build", schema->name, f.name()));
        }
      }
      type_ = pool_.FindMessageTypeByName(schema->name);
      if (type_ == nullptr) {
        throw record::RecordError(file, fmt::format("schema '{}' is not in its own "
                                                    "FileDescriptorSet",
                                                    schema->name));
      }
      prototype_ = factory_.GetPrototype(type_);
    } else {
      codec_ = channel.message_encoding == "cdr" ? FindTopic(channel.topic) : nullptr;
      if (codec_ == nullptr) {
        throw model::InputError(fmt::format(
            "dofc bag export {}: channel {} ({}) has message encoding '{}' (schema encoding "
            "'{}'), which bag export does not decode; it decodes protobuf channels with a "
            "protobuf schema (any topic) and cdr channels of dofc/* topics. `dofc bag info` "
            "lists every channel",
            file, channel.id, channel.topic, channel.message_encoding,
            schema == nullptr ? "none" : schema->encoding));
      }
      type_ = codec_->proto_descriptor();
    }
  }
  std::unique_ptr<gp::Message> Decode(const record::MessageView& m) const {
    if (codec_ != nullptr) return codec_->ToMessage(channel_.message_encoding, m.data, m.size);
    std::unique_ptr<gp::Message> msg(prototype_->New());
    if (!msg->ParseFromArray(m.data, static_cast<int>(m.size))) {
      throw std::invalid_argument(fmt::format("{}: message {} is not a valid {}", channel_.topic,
                                              m.sequence, type_->full_name()));
    }
    return msg;
  }
  const gp::Descriptor* type() const { return type_; }

 private:
  record::Channel channel_;
  gp::DescriptorPool pool_;
  gp::DynamicMessageFactory factory_;
  const gp::Descriptor* type_ = nullptr;
  const gp::Message* prototype_ = nullptr;
  const TopicCodec* codec_ = nullptr;
};

std::string Scalar(const gp::Message& m, const gp::FieldDescriptor* f, int i) {
  const gp::Reflection* r = m.GetReflection();
  const bool rep = f->is_repeated();
  switch (f->cpp_type()) {
    case gp::FieldDescriptor::CPPTYPE_INT32:
      return fmt::format("{}", rep ? r->GetRepeatedInt32(m, f, i) : r->GetInt32(m, f));
    case gp::FieldDescriptor::CPPTYPE_INT64:
      return fmt::format("{}", rep ? r->GetRepeatedInt64(m, f, i) : r->GetInt64(m, f));
    case gp::FieldDescriptor::CPPTYPE_UINT32:
      return fmt::format("{}", rep ? r->GetRepeatedUInt32(m, f, i) : r->GetUInt32(m, f));
    case gp::FieldDescriptor::CPPTYPE_UINT64:
      return fmt::format("{}", rep ? r->GetRepeatedUInt64(m, f, i) : r->GetUInt64(m, f));
    case gp::FieldDescriptor::CPPTYPE_DOUBLE:
      return fmt::format("{}", rep ? r->GetRepeatedDouble(m, f, i) : r->GetDouble(m, f));
    case gp::FieldDescriptor::CPPTYPE_FLOAT:
      return fmt::format("{}", rep ? r->GetRepeatedFloat(m, f, i) : r->GetFloat(m, f));
    case gp::FieldDescriptor::CPPTYPE_BOOL:
      return (rep ? r->GetRepeatedBool(m, f, i) : r->GetBool(m, f)) ? "true" : "false";
    case gp::FieldDescriptor::CPPTYPE_ENUM:
      return (rep ? r->GetRepeatedEnum(m, f, i) : r->GetEnum(m, f))->name();
    case gp::FieldDescriptor::CPPTYPE_STRING:
      return rep ? r->GetRepeatedString(m, f, i) : r->GetString(m, f);
    case gp::FieldDescriptor::CPPTYPE_MESSAGE:
      break;
  }
  return "";
}

json JsonScalar(const gp::Message& m, const gp::FieldDescriptor* f, int i) {
  const gp::Reflection* r = m.GetReflection();
  const bool rep = f->is_repeated();
  switch (f->cpp_type()) {
    case gp::FieldDescriptor::CPPTYPE_INT32:
      return rep ? r->GetRepeatedInt32(m, f, i) : r->GetInt32(m, f);
    case gp::FieldDescriptor::CPPTYPE_INT64:
      return rep ? r->GetRepeatedInt64(m, f, i) : r->GetInt64(m, f);
    case gp::FieldDescriptor::CPPTYPE_UINT32:
      return rep ? r->GetRepeatedUInt32(m, f, i) : r->GetUInt32(m, f);
    case gp::FieldDescriptor::CPPTYPE_UINT64:
      return rep ? r->GetRepeatedUInt64(m, f, i) : r->GetUInt64(m, f);
    case gp::FieldDescriptor::CPPTYPE_DOUBLE:
      return rep ? r->GetRepeatedDouble(m, f, i) : r->GetDouble(m, f);
    case gp::FieldDescriptor::CPPTYPE_FLOAT:
      return rep ? r->GetRepeatedFloat(m, f, i) : r->GetFloat(m, f);
    case gp::FieldDescriptor::CPPTYPE_BOOL:
      return rep ? r->GetRepeatedBool(m, f, i) : r->GetBool(m, f);
    default:
      return Scalar(m, f, i);
  }
}

std::string CsvCell(const std::string& s) {
  if (s.find_first_of(",\"\n") == std::string::npos) return s;
  std::string q = "\"";
  for (char c : s) q += c == '"' ? std::string("\"\"") : std::string(1, c);
  return q + "\"";
}

// A field of a foreign schema keeps its name: we do not know its unit.
std::string ColumnName(const gp::Descriptor& type, const std::string& field) {
  return type.file()->package() == "dofc.recording" ? ExportedName(field) : field;
}

// A CSV column: a scalar or repeated field of the message, or of a message nested in it through
// singular message fields (NodeStatus.progress.late), the outermost field first.
using FieldPath = std::vector<const gp::FieldDescriptor*>;

// The columns of `type`, nested singular messages flattened; a message type already being
// expanded on the path (a recursive schema) is not expanded again (its column stays empty).
void AddColumns(const gp::Descriptor& type, std::vector<const gp::Descriptor*>& expanding,
                FieldPath& path, std::vector<FieldPath>& out) {
  expanding.push_back(&type);
  for (int i = 0; i < type.field_count(); ++i) {
    const gp::FieldDescriptor* f = type.field(i);
    path.push_back(f);
    if (f->cpp_type() == gp::FieldDescriptor::CPPTYPE_MESSAGE && !f->is_repeated() &&
        std::find(expanding.begin(), expanding.end(), f->message_type()) == expanding.end()) {
      AddColumns(*f->message_type(), expanding, path, out);
    } else {
      out.push_back(path);
    }
    path.pop_back();
  }
  expanding.pop_back();
}

std::vector<FieldPath> Columns(const gp::Descriptor& type) {
  std::vector<const gp::Descriptor*> expanding;
  FieldPath path;
  std::vector<FieldPath> out;
  AddColumns(type, expanding, path, out);
  return out;
}

// "progress.latency_p50_us": the path's names (with their units), joined by '.'.
std::string ColumnName(const FieldPath& path) {
  std::string name;
  for (const gp::FieldDescriptor* f : path) {
    if (!name.empty()) name += '.';
    name += ColumnName(*f->containing_type(), f->name());
  }
  return name;
}

// The message holding the path's last field, or null where a nested message is absent (a
// recording made before the field existed): its cells stay empty.
const gp::Message* Holder(const gp::Message& m, const FieldPath& path) {
  const gp::Message* holder = &m;
  for (size_t i = 0; i + 1 < path.size(); ++i) {
    if (!holder->GetReflection()->HasField(*holder, path[i])) return nullptr;
    holder = &holder->GetReflection()->GetMessage(*holder, path[i]);
  }
  return holder;
}

// `m` as a JSON object: one key per field (ColumnName), repeated fields as arrays, nested
// messages as objects (null when absent).
json MessageJson(const gp::Message& m) {
  const gp::Descriptor& type = *m.GetDescriptor();
  const gp::Reflection* r = m.GetReflection();
  json row = json::object();
  for (int i = 0; i < type.field_count(); ++i) {
    const gp::FieldDescriptor* f = type.field(i);
    const bool message = f->cpp_type() == gp::FieldDescriptor::CPPTYPE_MESSAGE;
    json& v = row[ColumnName(type, f->name())];
    if (f->is_repeated()) {
      v = json::array();
      const int n = r->FieldSize(m, f);
      for (int k = 0; k < n; ++k) {
        v.push_back(message ? MessageJson(r->GetRepeatedMessage(m, f, k)) : JsonScalar(m, f, k));
      }
    } else if (message) {
      v = r->HasField(m, f) ? MessageJson(r->GetMessage(m, f)) : json(nullptr);
    } else {
      v = JsonScalar(m, f, 0);
    }
  }
  return row;
}

}  // namespace

std::string ExportedName(const std::string& field) {
  // idl/recording.proto's comments; pandas / MATLAB / jq readers see the unit in the name.
  static const std::pair<const char*, const char*> kUnits[] = {
      {"rate", "m_per_s"},
      {"displacement", "m"},
      {"force", "N"},
      {"energy", "J"},
      {"rate_gain", "N_s_per_m"},
      {"displacement_gain", "N_per_m"},
      {"modal_displacement", "m_sqrt_kg"},
      {"modal_velocity", "m_sqrt_kg_per_s"}};
  for (const auto& [name, unit] : kUnits) {
    if (field == name) return field + "_" + unit;
  }
  return field;
}

int RunBagExport(const std::string& file, const std::string& topic, bool as_json,
                 const std::string& out, bool quiet) {
  const record::FileSource src(file);
  const record::McapReader reader(src);
  const record::RecordingInfo& info = reader.info();
  const record::Channel* channel = nullptr;
  std::string topics;
  for (const auto& [id, c] : info.channels) {
    topics += " " + c.topic;
    if (c.topic == topic) channel = &c;
  }
  if (channel == nullptr) {
    throw model::InputError(fmt::format("dofc bag export {}: no topic '{}' in the file; it has:{}",
                                        file, topic, topics));
  }
  const auto sc = info.schemas.find(channel->schema_id);
  const ChannelDecoder decoder(file, *channel, sc == info.schemas.end() ? nullptr : &sc->second);
  const gp::Descriptor* type = decoder.type();
  std::ofstream file_out;
  if (!out.empty()) {
    file_out.open(out);
    if (!file_out) throw model::InputError(fmt::format("dofc bag export: cannot write {}", out));
  }
  std::ostream& os = out.empty() ? std::cout : file_out;
  const uint16_t id = channel->id;
  uint64_t rows = 0;
  if (as_json) {
    os << "[";
    reader.ReadMessages([&](const record::MessageView& m, const record::Channel&) {
      if (m.channel_id != id) return;
      const auto msg = decoder.Decode(m);
      json row = {{"log_time_ns", m.log_time_ns}, {"publish_time_ns", m.publish_time_ns}};
      row.update(MessageJson(*msg));
      os << (rows++ == 0 ? "\n" : ",\n") << row.dump();
    });
    os << "\n]\n";
  } else {
    // Pass 1: the longest occurrence of each repeated field, for the header.
    const std::vector<FieldPath> columns = Columns(*type);
    std::vector<int> width(columns.size(), 0);
    reader.ReadMessages([&](const record::MessageView& m, const record::Channel&) {
      if (m.channel_id != id) return;
      const auto msg = decoder.Decode(m);
      for (size_t i = 0; i < columns.size(); ++i) {
        const gp::Message* holder = Holder(*msg, columns[i]);
        if (holder == nullptr || !columns[i].back()->is_repeated()) continue;
        width[i] =
            std::max(width[i], holder->GetReflection()->FieldSize(*holder, columns[i].back()));
      }
    });
    os << "log_time_ns,publish_time_ns";
    for (size_t i = 0; i < columns.size(); ++i) {
      if (!columns[i].back()->is_repeated()) {
        os << ',' << ColumnName(columns[i]);
        continue;
      }
      for (int k = 0; k < width[i]; ++k) os << ',' << ColumnName(columns[i]) << '[' << k << ']';
    }
    os << '\n';
    reader.ReadMessages([&](const record::MessageView& m, const record::Channel&) {
      if (m.channel_id != id) return;
      const auto msg = decoder.Decode(m);
      os << m.log_time_ns << ',' << m.publish_time_ns;
      for (size_t i = 0; i < columns.size(); ++i) {
        const gp::Message* holder = Holder(*msg, columns[i]);
        const gp::FieldDescriptor* f = columns[i].back();
        if (!f->is_repeated()) {
          os << ',';
          if (holder != nullptr) os << CsvCell(Scalar(*holder, f, 0));
          continue;
        }
        const int n = holder == nullptr ? 0 : holder->GetReflection()->FieldSize(*holder, f);
        for (int k = 0; k < width[i]; ++k) {
          os << ',';
          if (k < n) os << CsvCell(Scalar(*holder, f, k));
        }
      }
      os << '\n';
      ++rows;
    });
  }
  os.flush();
  if (!out.empty() && !quiet) {
    std::cerr << fmt::format("dofc bag export: {} rows of {} to {}\n", rows, topic, out);
  }
  return 0;
}

}  // namespace dofc::recorder
