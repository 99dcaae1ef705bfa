#pragma once

#include <string>

namespace dofc::recorder {

/// `dofc bag export FILE --topic T [--csv|--json] [--out F]`: one row per message of topic T.
/// Columns: log_time_ns, publish_time_ns, then every field of the message type in declaration
/// order, named after the field (with its SI unit for dofc's own messages: ExportedName); a
/// repeated field becomes field[0], field[1], … (CSV, as many
/// columns as its longest occurrence, empty cells where a row has fewer) or a JSON array
/// (JSON: an array of objects). A singular message field is flattened into its fields
/// (NodeStatus.progress: CSV columns progress.late, progress.energy_J, ...; in JSON a nested
/// object, null where the message is absent, as in recordings made before it existed; its CSV
/// cells are then empty). Enums are written by name. Doubles are written in the shortest
/// form that reads back to the same bits. protobuf channels are decoded with the file's own
/// FileDescriptorSet; cdr channels with dofc's wire types.
/// Returns 0. @throws model::InputError for an unknown topic (naming the file's topics) and
/// record::RecordError for an unreadable file. With `out` a line on stderr says what was written,
/// unless `quiet` (callers that export to a scratch file of their own, e.g. dofc plot).
int RunBagExport(const std::string& file, const std::string& topic, bool json,
                 const std::string& out, bool quiet = false);

/// The CSV column and JSON key under which `dofc bag export` writes `field` of a dofc.recording
/// message: the field's name with its SI unit appended where it has one (idl/recording.proto:
/// "energy" -> "energy_J", "force" -> "force_N", "modal_displacement" ->
/// "modal_displacement_m_sqrt_kg"); names already ending in _s/_ns and counts as they are.
std::string ExportedName(const std::string& field);

}  // namespace dofc::recorder
