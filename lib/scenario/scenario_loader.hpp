#pragma once

#include <memory>
#include <string>

#include "design/designer.hpp"
#include "scenario.pb.h"

namespace google::protobuf {
class TextFormat;
}

namespace dofc::scenario {

/// A parsed scenario file, with the line of every field for messages.
class LoadedScenario {
 public:
  LoadedScenario();
  ~LoadedScenario();
  LoadedScenario(LoadedScenario&&) noexcept;
  LoadedScenario& operator=(LoadedScenario&&) noexcept;

  const Scenario& proto() const { return proto_; }
  const std::string& path() const { return path_; }        ///< As given ("-" for text).
  const std::string& directory() const { return directory_; }  ///< Base of relative paths.

  /// "file:line" of field `dotted` (e.g. "pairs.stations") entry `index` (-1 for a singular
  /// field), or just "file" when the field is not in the text.
  std::string Where(const std::string& dotted, int index = -1) const;

 private:
  friend LoadedScenario ParseScenario(const std::string&, const std::string&, const std::string&);
  struct Locations;
  Scenario proto_;
  std::string path_;
  std::string directory_;
  std::unique_ptr<Locations> locations_;
};

/// Reads and parses a scenario in protobuf text format (schema idl/scenario.proto).
/// @throws model::InputError "file:line:column: reason" for unreadable files, syntax errors and
///   unknown fields or enum values.
LoadedScenario LoadScenario(const std::string& path);

/// Parses scenario text; `name` is used in messages, `directory` resolves relative paths.
LoadedScenario ParseScenario(const std::string& text, const std::string& name,
                             const std::string& directory);

/// Builds the structure (generator, inline matrices or Matrix Market files) and the design
/// problem the scenario describes, checking every entry against the structure.
/// `require_targets` false skips the design targets (for placement alone).
/// @throws model::InputError "file:line: field: what is wrong; what to do".
design::DesignProblem ToDesignProblem(const LoadedScenario& scenario, bool require_targets = true);

/// Checks the scenario's `recording { … }` section (encoding, compression, topic names, split
/// limits); ToDesignProblem calls it. @throws model::InputError "file:line: recording.…: …".
void ValidateRecording(const LoadedScenario& scenario);

/// The embedded thesis Example 2.1 scenario text (stations 2 and 9, eq. 2.65 initial state).
const char* DefaultScenarioText();

}  // namespace dofc::scenario
