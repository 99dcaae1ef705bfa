#include "scenario/scenario_loader.hpp"

#include <fmt/format.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <stdlib.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <initializer_list>
#include <map>
#include <string>
#include <vector>

#include "model/input_error.hpp"
#include "model/matrix_market.hpp"

namespace dofc::scenario {
namespace {

using ::testing::HasSubstr;
using ::testing::Not;
using ::testing::StartsWith;
using Kind = model::DampingModel::Kind;

constexpr char kName[] = "s.pbtxt";

// Scenario text from lines; line k of the text is element k - 1, so the line numbers the tests
// expect can be read off the list.
std::string Lines(std::initializer_list<const char*> lines) {
  std::string text;
  for (const char* line : lines) {
    text += line;
    text += '\n';
  }
  return text;
}

// The message of the InputError that parsing and converting `text` throws, or a marker.
std::string ErrorOf(const std::string& text, const std::string& directory = ".",
                    bool require_targets = true) {
  try {
    ToDesignProblem(ParseScenario(text, kName, directory), require_targets);
  } catch (const model::InputError& e) {
    return e.what();
  }
  return "<no InputError thrown>";
}

// A chain structure and pairs that are valid, for tests that break one other entry.
constexpr char kChain10[] =
    "structure { chain { dof: 10 masses: [1] springs: [10] boundary: FIXED_FIXED } }";

// ----------------------------------------------------------------------------------------------
// Shipped scenarios.

struct Expected {
  Eigen::Index dof;
  std::vector<int> stations;
  Eigen::Index place;
  Kind damping;
  size_t added_damping;  // Entries; 0 when rate_diag is given.
  size_t rate_diag;
  double pair_mass;
};

TEST(ShippedScenarios, EveryFileLoadsAndConverts) {
  const std::map<std::string, Expected> expected = {
      {"ex21", {10, {2, 9}, 0, Kind::kModal, 2, 0, 0.0}},
      {"ex22_m01", {10, {2, 9}, 0, Kind::kModal, 2, 0, 0.1}},
      {"ex22_m1", {10, {2, 9}, 0, Kind::kModal, 2, 0, 1.0}},
      {"ex23_four_pairs", {10, {1, 4, 9, 10}, 0, Kind::kNone, 0, 4, 0.0}},
      {"ex23_two_pairs", {10, {1, 10}, 0, Kind::kNone, 0, 2, 0.0}},
      {"ex31", {10, {}, 2, Kind::kModal, 2, 0, 0.0}},
      {"ex32", {10, {}, 2, Kind::kModal, 2, 0, 0.0}},
  };
  const std::filesystem::path dir = std::filesystem::path(DOFC_SOURCE_DIR) / "deploy/scenarios";
  std::vector<std::string> seen;
  for (const auto& entry : std::filesystem::directory_iterator(dir)) {
    if (entry.path().extension() != ".pbtxt") continue;
    const std::string stem = entry.path().stem().string();
    SCOPED_TRACE(entry.path().string());
    seen.push_back(stem);
    design::DesignProblem p;
    ASSERT_NO_THROW(p = ToDesignProblem(LoadScenario(entry.path().string())));
    EXPECT_NO_THROW(design::ValidateProblem(p));
    EXPECT_NO_THROW(model::ValidateStructure(p.structure, p.validation));
    const auto it = expected.find(stem);
    if (it == expected.end()) continue;  // A new scenario: loading it is all we know.
    const Expected& e = it->second;
    EXPECT_EQ(p.structure.dof(), e.dof);
    EXPECT_EQ(p.stations, e.stations);
    EXPECT_EQ(p.place, e.place);
    EXPECT_EQ(p.structure.damping_model.kind, e.damping);
    EXPECT_EQ(p.added_damping.size(), e.added_damping);
    EXPECT_EQ(p.rate_diag.size(), e.rate_diag);
    EXPECT_DOUBLE_EQ(p.closed_loop.pair_mass_kg, e.pair_mass);
    EXPECT_EQ(p.structure.name, stem);
  }
  for (const auto& [stem, unused] : expected) {
    EXPECT_NE(std::find(seen.begin(), seen.end(), stem), seen.end()) << stem << ".pbtxt is gone";
  }
}

TEST(ShippedScenarios, Example32ListsEveryMassAndInfersTheDof) {
  const auto p =
      ToDesignProblem(LoadScenario(std::string(DOFC_SOURCE_DIR) + "/deploy/scenarios/ex32.pbtxt"));
  ASSERT_EQ(p.structure.dof(), 10);
  EXPECT_DOUBLE_EQ(p.structure.mass.coeff(0, 0), 2.0);
  EXPECT_DOUBLE_EQ(p.structure.mass.coeff(9, 9), 1.1);
  // Cantilever: ground spring on mass 1 only, so K(1,1) = 20 and K(10,10) = 10.
  EXPECT_DOUBLE_EQ(p.structure.stiffness.coeff(0, 0), 20.0);
  EXPECT_DOUBLE_EQ(p.structure.stiffness.coeff(9, 9), 10.0);
  EXPECT_EQ(p.criterion, design::Criterion::kThesis);
  EXPECT_THAT(p.added_damping, ::testing::ElementsAre(0.05, 0.0178));
}

TEST(ShippedScenarios, DefaultTextIsExample21) {
  const auto p = ToDesignProblem(ParseScenario(DefaultScenarioText(), "default", "."));
  EXPECT_EQ(p.structure.dof(), 10);
  EXPECT_EQ(p.stations, (std::vector<int>{2, 9}));
  EXPECT_EQ(p.structure.damping_model.kind, Kind::kModal);
  EXPECT_THAT(p.structure.damping_model.ratios, ::testing::ElementsAre(0.005));
  EXPECT_THAT(p.added_damping, ::testing::ElementsAre(0.05, 0.025));
}

// ----------------------------------------------------------------------------------------------
// Syntax.

TEST(ScenarioSyntax, ErrorReportsNameLineAndColumn) {
  const std::string text = Lines({
      "name: \"x\"",                // 1
      kChain10,                     // 2
      "pairs { stations: [2, 9 }",  // 3: '}' at column 25 where ',' or ']' belongs
  });
  const std::string message = ErrorOf(text);
  EXPECT_THAT(message, StartsWith("s.pbtxt:3:25: "));
  EXPECT_THAT(message, HasSubstr("Expected \",\""));
  EXPECT_THAT(message, HasSubstr("idl/scenario.proto"));
}

TEST(ScenarioSyntax, UnterminatedStringReportsItsLine) {
  const std::string message = ErrorOf(Lines({"# comment", "name: \"x"}));
  EXPECT_THAT(message, StartsWith("s.pbtxt:2:"));
  EXPECT_THAT(message, HasSubstr("String literals cannot cross line boundaries"));
}

TEST(ScenarioSyntax, UnknownFieldIsRefusedWithItsLine) {
  const std::string text = Lines({
      "name: \"x\"",                  // 1
      kChain10,                       // 2
      "pairs {",                      // 3
      "  stations: [2, 9] bogus: 3",  // 4
      "}",                            // 5
  });
  const std::string message = ErrorOf(text);
  EXPECT_THAT(message, StartsWith("s.pbtxt:4:"));
  EXPECT_THAT(message, HasSubstr("no field named \"bogus\""));
  EXPECT_THAT(message, HasSubstr("dofc.scenario.Pairs"));
}

TEST(ScenarioSyntax, UnknownEnumValueIsRefusedWithItsLine) {
  const std::string text = Lines({
      "structure {",                                // 1
      "  chain { dof: 3 masses: [1] springs: [1]",  // 2
      "          boundary: FIXED_FOO }",            // 3
      "}",                                          // 4
  });
  const std::string message = ErrorOf(text);
  EXPECT_THAT(message, StartsWith("s.pbtxt:3:"));
  EXPECT_THAT(message, HasSubstr("FIXED_FOO"));
  EXPECT_THAT(message, HasSubstr("boundary"));
}

TEST(ScenarioSyntax, UnknownTopLevelEnumValue) {
  const std::string message = ErrorOf(Lines({kChain10, "pairs { place: 2 criterion: BEST }"}));
  EXPECT_THAT(message, StartsWith("s.pbtxt:2:"));
  EXPECT_THAT(message, HasSubstr("\"BEST\""));
}

TEST(ScenarioSyntax, NegativeStationIsASyntaxError) {
  const std::string message = ErrorOf(Lines({kChain10, "pairs { stations: [-1] }"}));
  EXPECT_THAT(message, StartsWith("s.pbtxt:2:"));
  EXPECT_THAT(message, HasSubstr("Expected integer"));
}

TEST(ScenarioFile, MissingFileIsNamed) {
  try {
    LoadScenario("/nonexistent-dofc-dir/none.pbtxt");
    FAIL() << "no InputError";
  } catch (const model::InputError& e) {
    EXPECT_THAT(std::string(e.what()), HasSubstr("cannot open '/nonexistent-dofc-dir/none.pbtxt'"));
    EXPECT_THAT(std::string(e.what()), HasSubstr("No such file"));
  }
}

// ----------------------------------------------------------------------------------------------
// Structure.

TEST(ScenarioStructure, MissingStructureSaysWhatToAdd) {
  const std::string message = ErrorOf(Lines({"name: \"x\"", "pairs { stations: [1] }"}));
  EXPECT_THAT(message, StartsWith("s.pbtxt: structure is missing"));
  EXPECT_THAT(message, HasSubstr("chain"));
  EXPECT_THAT(message, HasSubstr("matrix_market"));
  // A structure block with only damping has no source either.
  EXPECT_THAT(ErrorOf(Lines({"structure { modal_damping: 0.01 }", "pairs { stations: [1] }"})),
              HasSubstr("structure is missing"));
}

TEST(ScenarioStructure, MissingBoundaryNamesTheChain) {
  const std::string text = Lines({
      "name: \"x\"",                                    // 1
      "structure {",                                    // 2
      "  chain { dof: 10 masses: [1] springs: [10] }",  // 3
      "}",                                              // 4
      "pairs { stations: [1] }",                        // 5
  });
  const std::string message = ErrorOf(text);
  EXPECT_THAT(message, StartsWith("s.pbtxt:3: structure.chain.boundary is missing"));
  EXPECT_THAT(message, HasSubstr("FIXED_FIXED, FIXED_FREE or FREE_FREE"));
}

TEST(ScenarioStructure, ChainSpringsCountWrongNamesItsLine) {
  const std::string text = Lines({
      "structure {",                              // 1
      "  chain {",                                // 2
      "    dof: 10",                              // 3
      "    masses: [1]",                          // 4
      "    springs: [10, 10, 10]",                // 5
      "    boundary: FIXED_FIXED",                // 6
      "  }",                                      // 7
      "}",                                        // 8
      "pairs { stations: [2, 9] }",               // 9
      "design { added_damping: [0.05, 0.025] }",  // 10
  });
  const std::string message = ErrorOf(text);
  EXPECT_THAT(message, StartsWith("s.pbtxt:5: structure.chain.springs: "));
  EXPECT_THAT(message, HasSubstr("got 3 springs, expected 11"));
  EXPECT_THAT(message, HasSubstr("10 masses FIXED_FIXED"));
  EXPECT_THAT(message, HasSubstr("single value for all"));
}

TEST(ScenarioStructure, ChainSpringCountsFollowTheBoundary) {
  // FIXED_FREE needs N springs, FREE_FREE N - 1.
  EXPECT_THAT(ErrorOf(Lines({"structure { chain { dof: 4 masses: [1] springs: [1, 1, 1] "
                             "boundary: FIXED_FREE } }",
                             "pairs { stations: [1] }"})),
              HasSubstr("got 3 springs, expected 4 for 4 masses FIXED_FREE"));
  EXPECT_THAT(ErrorOf(Lines({"structure { chain { dof: 4 masses: [1] springs: [1, 1, 1, 1] "
                             "boundary: FREE_FREE } }",
                             "pairs { stations: [1] }"})),
              HasSubstr("got 4 springs, expected 3 for 4 masses FREE_FREE"));
}

TEST(ScenarioStructure, ChainMassesCountWrongNamesItsLine) {
  const std::string text = Lines({
      "structure {",                                          // 1
      "  chain { dof: 4 springs: [1] boundary: FIXED_FIXED",  // 2
      "          masses: [1, 2, 3] }",                        // 3
      "}",                                                    // 4
      "pairs { stations: [1] }",                              // 5
  });
  const std::string message = ErrorOf(text);
  EXPECT_THAT(message, StartsWith("s.pbtxt:3: structure.chain.masses: "));
  EXPECT_THAT(message, HasSubstr("got 3 masses, expected 4"));
}

TEST(ScenarioStructure, NonPositiveChainSpringIsRefused) {
  const std::string message =
      ErrorOf(Lines({"structure { chain { dof: 2 masses: [1] springs: [1, -1, 1] "
                     "boundary: FIXED_FIXED } }",
                     "pairs { stations: [1] }"}));
  EXPECT_THAT(message, StartsWith("s.pbtxt:1: structure.chain: "));
  EXPECT_THAT(message, HasSubstr("springs[2] = -1 must be positive"));
}

TEST(ScenarioStructure, InlineMatricesWithWrongEntryCountNameTheField) {
  const std::string text = Lines({
      "structure {",                       // 1
      "  matrices {",                      // 2
      "    dof: 2",                        // 3
      "    mass: [1, 0, 0, 1]",            // 4
      "    stiffness: [2, -1, -1]",        // 5
      "  }",                               // 6
      "}",                                 // 7
      "pairs { stations: [1] }",           // 8
      "design { added_damping: [0.05] }",  // 9
  });
  const std::string message = ErrorOf(text);
  EXPECT_THAT(message, StartsWith("s.pbtxt:5: structure.matrices.stiffness: "));
  EXPECT_THAT(message, HasSubstr("got 3 entries, expected 4 (2x2, row-major)"));
}

TEST(ScenarioStructure, InlineMatricesWithoutDof) {
  EXPECT_THAT(ErrorOf(Lines({"structure { matrices { mass: [1] stiffness: [1] } }",
                             "pairs { stations: [1] }"})),
              HasSubstr("structure.matrices.dof is missing or 0"));
}

TEST(ScenarioStructure, InlineMatricesConvertRowMajorWithExplicitDamping) {
  const std::string text = Lines({
      "structure {",
      "  matrices { dof: 2 mass: [1, 0, 0, 2] stiffness: [2, -1, -1, 3]",
      "             damping: [0.1, 0, 0, 0.2] }",
      "}",
      "pairs { stations: [2] }",
      "design { rate_diag: [0.5] }",
  });
  const auto p = ToDesignProblem(ParseScenario(text, kName, "."));
  ASSERT_EQ(p.structure.dof(), 2);
  EXPECT_DOUBLE_EQ(p.structure.mass.coeff(1, 1), 2.0);
  EXPECT_DOUBLE_EQ(p.structure.stiffness.coeff(0, 1), -1.0);
  EXPECT_DOUBLE_EQ(p.structure.stiffness.coeff(1, 1), 3.0);
  ASSERT_TRUE(p.structure.damping.has_value());
  EXPECT_DOUBLE_EQ(p.structure.damping->coeff(1, 1), 0.2);
  EXPECT_EQ(p.structure.damping_model.kind, Kind::kExplicit);
  EXPECT_EQ(p.stations, std::vector<int>{2});
}

TEST(ScenarioStructure, TwoDampingModelsAreListedWithTheirLines) {
  const std::string text = Lines({
      "structure {",                                                          // 1
      "  chain { dof: 10 masses: [1] springs: [10] boundary: FIXED_FIXED }",  // 2
      "  modal_damping: 0.005",                                               // 3
      "  rayleigh { alpha: 0.1 }",                                            // 4
      "}",                                                                    // 5
      "pairs { stations: [2, 9] }",                                           // 6
      "design { added_damping: [0.05, 0.025] }",                              // 7
  });
  const std::string message = ErrorOf(text);
  EXPECT_THAT(message, StartsWith("s.pbtxt:4: structure: more than one damping model"));
  EXPECT_THAT(message, HasSubstr("modal_damping (s.pbtxt:3)"));
  EXPECT_THAT(message, HasSubstr("rayleigh (s.pbtxt:4)"));
  EXPECT_THAT(message, HasSubstr("keep one"));
}

TEST(ScenarioStructure, InlineDampingMatrixAndModalDampingConflict) {
  const std::string text = Lines({
      "structure {",                                                    // 1
      "  modal_damping_ratios: [0.01, 0.02]",                           // 2
      "  matrices { dof: 1 mass: [1] stiffness: [1] damping: [0.1] }",  // 3
      "}",                                                              // 4
      "pairs { stations: [1] }",                                        // 5
  });
  const std::string message = ErrorOf(text);
  EXPECT_THAT(message, HasSubstr("modal_damping_ratios (s.pbtxt:2)"));
  EXPECT_THAT(message, HasSubstr("matrices.damping (s.pbtxt:3)"));
}

TEST(ScenarioStructure, DampingModelKinds) {
  auto kind_of = [](const char* damping) {
    const std::string text = fmt::format(
        "structure {{ chain {{ dof: 3 masses: [1] springs: [1] boundary: FIXED_FIXED }} {} }}\n"
        "pairs {{ stations: [2] }}\ndesign {{ rate_diag: [0.1] }}\n",
        damping);
    return ToDesignProblem(ParseScenario(text, kName, ".")).structure.damping_model;
  };
  EXPECT_EQ(kind_of("").kind, Kind::kNone);
  EXPECT_EQ(kind_of("modal_damping: 0").kind, Kind::kModal);  // optional: 0 counts as given.
  const auto ratios = kind_of("modal_damping_ratios: [0.01, 0.02]");
  EXPECT_EQ(ratios.kind, Kind::kModal);
  EXPECT_THAT(ratios.ratios, ::testing::ElementsAre(0.01, 0.02));
  const auto rayleigh = kind_of("rayleigh { alpha: 0.1 beta: 0.002 }");
  EXPECT_EQ(rayleigh.kind, Kind::kRayleigh);
  EXPECT_DOUBLE_EQ(rayleigh.alpha_per_s, 0.1);
  EXPECT_DOUBLE_EQ(rayleigh.beta_s, 0.002);
}

// ----------------------------------------------------------------------------------------------
// Pairs and design targets.

TEST(ScenarioPairs, MissingPairsSaysWhatToAdd) {
  const std::string message = ErrorOf(Lines({kChain10, "design { added_damping: [0.05] }"}));
  EXPECT_THAT(message, StartsWith("s.pbtxt: pairs are missing"));
  EXPECT_THAT(message, HasSubstr("pairs { stations: [2, 9] }"));
  EXPECT_THAT(message, HasSubstr("pairs { place: 2 }"));
}

TEST(ScenarioPairs, StationOutOfRangeNamesTheEntryAndItsLine) {
  const std::string text = Lines({
      "name: \"range\"",                                                      // 1
      "structure {",                                                          // 2
      "  chain { dof: 10 masses: [1] springs: [10] boundary: FIXED_FIXED }",  // 3
      "}",                                                                    // 4
      "pairs {",                                                              // 5
      "  stations: [",                                                        // 6
      "    2,  # a comment, with [brackets], on the entry's line",            // 7
      "    12",                                                               // 8
      "  ]",                                                                  // 9
      "}",                                                                    // 10
      "design { added_damping: [0.05, 0.025] }",                              // 11
  });
  const std::string message = ErrorOf(text);
  EXPECT_THAT(message, StartsWith("s.pbtxt:8: pairs.stations[2] = 12 is out of range 1..10"));
  EXPECT_THAT(message, HasSubstr("1-based"));
}

TEST(ScenarioPairs, FirstStationOutOfRangeOnLine7) {
  const std::string text = Lines({
      "# Stations on line 7.",                                                // 1
      "structure {",                                                          // 2
      "  chain { dof: 10 masses: [1] springs: [10] boundary: FIXED_FIXED }",  // 3
      "}",                                                                    // 4
      "pairs {",                                                              // 5
      "  mass: 0.1",                                                          // 6
      "  stations: [0, 9]",                                                   // 7
      "}",                                                                    // 8
      "design { added_damping: [0.05, 0.025] }",                              // 9
  });
  EXPECT_THAT(ErrorOf(text), StartsWith("s.pbtxt:7: pairs.stations[1] = 0 is out of range 1..10"));
}

TEST(ScenarioPairs, RepeatedStationNamesTheRepeatAndItsLine) {
  const std::string text = Lines({
      kChain10,                                 // 1
      "pairs {",                                // 2
      "  stations: [1, 2]",                     // 3
      "  stations: 3",                          // 4
      "  stations: [4,",                        // 5
      "             2]",                        // 6
      "}",                                      // 7
      "design { rate_diag: [1, 1, 1, 1, 1] }",  // 8
  });
  const std::string message = ErrorOf(text);
  EXPECT_THAT(message, StartsWith("s.pbtxt:6: pairs.stations[5] = 2 is repeated"));
  EXPECT_THAT(message, HasSubstr("one S/A pair per station"));
}

TEST(ScenarioPairs, WhereFindsEveryEntryOfMixedListSyntax) {
  const std::string text = Lines({
      kChain10,              // 1
      "pairs {",             // 2
      "  stations: [1, 2]",  // 3
      "  stations: 3",       // 4
      "  stations: [",       // 5
      "    4,",              // 6
      "    5",               // 7
      "  ]",                 // 8
      "}",                   // 9
  });
  const LoadedScenario s = ParseScenario(text, kName, ".");
  EXPECT_EQ(s.Where("pairs.stations", 0), "s.pbtxt:3");
  EXPECT_EQ(s.Where("pairs.stations", 1), "s.pbtxt:3");
  EXPECT_EQ(s.Where("pairs.stations", 2), "s.pbtxt:4");
  EXPECT_EQ(s.Where("pairs.stations", 3), "s.pbtxt:6");
  EXPECT_EQ(s.Where("pairs.stations", 4), "s.pbtxt:7");
  EXPECT_EQ(s.Where("pairs.stations"), "s.pbtxt:3");
  EXPECT_EQ(s.Where("pairs"), "s.pbtxt:2");
  EXPECT_EQ(s.Where("design.rate_diag", 0), "s.pbtxt");  // Not in the text.
}

TEST(ScenarioPairs, StationsAndPlaceTogether) {
  const std::string text = Lines({
      kChain10,                                   // 1
      "",                                         // 2
      "pairs { stations: [2, 9] place: 2 }",      // 3
      "design { added_damping: [0.05, 0.025] }",  // 4
  });
  const std::string message = ErrorOf(text);
  EXPECT_THAT(message, StartsWith("s.pbtxt:3: pairs: give stations or place, not both"));
}

TEST(ScenarioPairs, PlaceMoreThanDof) {
  const std::string text = Lines({
      "structure { chain { dof: 3 masses: [1] springs: [1] boundary: FIXED_FIXED } }",  // 1
      "pairs {",                                                                        // 2
      "  place: 5",                                                                     // 3
      "}",                                                                              // 4
  });
  const std::string message = ErrorOf(text, ".", /*require_targets=*/false);
  EXPECT_THAT(message, StartsWith("s.pbtxt:3: pairs.place = 5 but the structure has 3 DOF"));
  EXPECT_THAT(message, HasSubstr("at most 3"));
}

TEST(ScenarioDesign, AddedDampingCountMismatchNamesItsLine) {
  const std::string text = Lines({
      kChain10,                      // 1
      "pairs { stations: [2, 9] }",  // 2
      "",                            // 3
      "design {",                    // 4
      "  rate_diag: []",             // 5
      "  added_damping: [0.05]",     // 6
      "}",                           // 7
  });
  const std::string message = ErrorOf(text);
  EXPECT_THAT(message, StartsWith("s.pbtxt:6: design.added_damping: got 1 entries, expected 2"));
  EXPECT_THAT(message, HasSubstr("one per pair"));
}

TEST(ScenarioDesign, DisplacementDiagCountMismatchWithPlace) {
  const std::string text = Lines({
      kChain10,                                                         // 1
      "pairs { place: 3 }",                                             // 2
      "design { rate_diag: [1, 1, 1] displacement_diag: [0.2, 0.2] }",  // 3
  });
  EXPECT_THAT(ErrorOf(text),
              StartsWith("s.pbtxt:3: design.displacement_diag: got 2 entries, expected 3"));
}

TEST(ScenarioDesign, TargetsAreRequiredOnlyForADesign) {
  const std::string text = Lines({kChain10, "pairs { place: 2 }"});
  EXPECT_THAT(ErrorOf(text), HasSubstr("design needs exactly one of added_damping"));
  EXPECT_EQ(ErrorOf(text, ".", /*require_targets=*/false), "<no InputError thrown>");
  EXPECT_THAT(ErrorOf(Lines({kChain10, "pairs { place: 2 }",
                             "design { added_damping: [0.1, 0.1] rate_diag: [1, 1] }"})),
              StartsWith("s.pbtxt:3: design needs exactly one of"));
}

TEST(ScenarioDesign, NonPositiveTargetIsRefusedNamingTheScenario) {
  const std::string message = ErrorOf(
      Lines({kChain10, "pairs { stations: [2, 9] }", "design { added_damping: [0.05, 0] }"}));
  EXPECT_THAT(message, StartsWith("s.pbtxt:3: design.added_damping[2] = 0: expected a finite value in (0, "
                                "1000000000]"));
}

// ----------------------------------------------------------------------------------------------
// Matrix Market files, relative to the scenario.

class ScenarioFilesTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string pattern =
        (std::filesystem::temp_directory_path() / "dofc_scenario_XXXXXX").string();
    ASSERT_NE(mkdtemp(pattern.data()), nullptr) << "mkdtemp " << pattern;
    dir_ = pattern;
  }
  void TearDown() override {
    std::error_code ignored;
    std::filesystem::remove_all(dir_, ignored);
  }

  // Writes a 3-DOF FIXED_FIXED chain (masses 1, 2, 3; unit springs) under `sub`.
  void WriteChain(const std::filesystem::path& sub) {
    std::filesystem::create_directories(dir_ / sub);
    model::SparseMatrix m(3, 3);
    m.insert(0, 0) = 1.0;
    m.insert(1, 1) = 2.0;
    m.insert(2, 2) = 3.0;
    const Eigen::MatrixXd k{{2.0, -1.0, 0.0}, {-1.0, 2.0, -1.0}, {0.0, -1.0, 2.0}};
    model::WriteMatrixMarket((dir_ / sub / "M.mtx").string(), m, /*symmetric=*/true);
    model::WriteMatrixMarket((dir_ / sub / "K.mtx").string(), k.sparseView(), true);
  }

  void WriteText(const std::filesystem::path& name, const std::string& text) {
    std::ofstream out(dir_ / name, std::ios::binary);
    out << text;
    ASSERT_TRUE(out.good()) << (dir_ / name);
  }

  std::filesystem::path dir_;
};

TEST_F(ScenarioFilesTest, RelativePathsResolveAgainstTheScenarioDirectory) {
  WriteChain("mats");
  const std::string text = Lines({
      "name: \"files\"",
      "structure {",
      "  matrix_market { mass: \"mats/M.mtx\" stiffness: \"mats/K.mtx\" }",
      "  modal_damping: 0.01",
      "}",
      "pairs { stations: [1, 3] }",
      "design { added_damping: [0.05, 0.05] }",
  });
  WriteText("s.pbtxt", text);
  // LoadScenario from another working directory: the base is the file's directory.
  const auto p = ToDesignProblem(LoadScenario((dir_ / "s.pbtxt").string()));
  ASSERT_EQ(p.structure.dof(), 3);
  EXPECT_DOUBLE_EQ(p.structure.mass.coeff(2, 2), 3.0);
  EXPECT_DOUBLE_EQ(p.structure.stiffness.coeff(1, 0), -1.0);  // Mirrored from the lower triangle.
  EXPECT_DOUBLE_EQ(p.structure.stiffness.coeff(0, 1), -1.0);
  EXPECT_EQ(p.structure.damping_model.kind, Kind::kModal);
  EXPECT_EQ(p.stations, (std::vector<int>{1, 3}));
  EXPECT_THAT(p.structure.source, HasSubstr("mats/M.mtx"));
  EXPECT_NO_THROW(model::ValidateStructure(p.structure));
  // ParseScenario takes the directory explicitly.
  EXPECT_EQ(ToDesignProblem(ParseScenario(text, "inline", dir_.string())).structure.dof(), 3);
  // Absolute paths are used as they are.
  const std::string absolute = fmt::format(
      "structure {{ matrix_market {{ mass: \"{}\" stiffness: \"{}\" }} }}\n"
      "pairs {{ stations: [2] }}\ndesign {{ rate_diag: [1] }}\n",
      (dir_ / "mats/M.mtx").string(), (dir_ / "mats/K.mtx").string());
  EXPECT_EQ(ToDesignProblem(ParseScenario(absolute, "abs", "/nonexistent")).structure.dof(), 3);
}

TEST_F(ScenarioFilesTest, MissingMatrixFileNamesThePathAndTheEntry) {
  WriteChain(".");
  const std::string text = Lines({
      "structure {",                       // 1
      "  matrix_market {",                 // 2
      "    mass: \"M.mtx\"",               // 3
      "    stiffness: \"missing/K.mtx\"",  // 4
      "  }",                               // 5
      "}",                                 // 6
      "pairs { stations: [1] }",           // 7
      "design { rate_diag: [1] }",         // 8
  });
  const std::string message = ErrorOf(text, dir_.string());
  EXPECT_THAT(message, StartsWith("s.pbtxt:4: structure.matrix_market.stiffness: "));
  EXPECT_THAT(message, HasSubstr((dir_ / "missing/K.mtx").string()));
  EXPECT_THAT(message, HasSubstr("does not exist"));
  EXPECT_THAT(message, HasSubstr("scenario's directory"));
}

TEST_F(ScenarioFilesTest, MatrixFileErrorsNameTheFileLineAndTheEntry) {
  WriteChain(".");
  WriteText("D.mtx", "%%MatrixMarket matrix coordinate real general\n3 3 2\n1 1 0.1\n2 2 nan\n");
  const std::string text = Lines({
      "structure {",                                                                  // 1
      "  matrix_market { mass: \"M.mtx\" stiffness: \"K.mtx\" damping: \"D.mtx\" }",  // 2
      "}",                                                                            // 3
      "pairs { stations: [1] }",                                                      // 4
      "design { rate_diag: [1] }",                                                    // 5
  });
  const std::string message = ErrorOf(text, dir_.string());
  EXPECT_THAT(message, StartsWith("s.pbtxt:2: structure.matrix_market.damping: "));
  EXPECT_THAT(message, HasSubstr((dir_ / "D.mtx").string() + ":4:"));
  EXPECT_THAT(message, HasSubstr("'nan' is not finite"));
}

TEST_F(ScenarioFilesTest, MatrixMarketNeedsMassAndStiffness) {
  const std::string message = ErrorOf(
      Lines({"structure {", "  matrix_market { mass: \"M.mtx\" }", "}", "pairs { stations: [1] }"}),
      dir_.string());
  EXPECT_THAT(message, StartsWith("s.pbtxt:2: structure.matrix_market needs both mass and "
                                  "stiffness"));
}

TEST_F(ScenarioFilesTest, ExplicitDampingFileGivesAnExplicitModel) {
  WriteChain(".");
  WriteText("D.mtx", "%%MatrixMarket matrix coordinate real symmetric\n3 3 1\n2 2 0.5\n");
  const auto p = ToDesignProblem(ParseScenario(
      Lines({"structure { matrix_market { mass: \"M.mtx\" stiffness: \"K.mtx\" damping: "
             "\"D.mtx\" } }",
             "pairs { stations: [2] }", "design { rate_diag: [1] }"}),
      kName, dir_.string()));
  ASSERT_TRUE(p.structure.damping.has_value());
  EXPECT_DOUBLE_EQ(p.structure.damping->coeff(1, 1), 0.5);
  EXPECT_EQ(p.structure.damping_model.kind, Kind::kExplicit);
}

// ----------------------------------------------------------------------------------------------
// Values: every refusal names file:line, with the checks the command-line flags share
// (model/input_checks.hpp).

TEST(ScenarioValues, ASingleNonPositiveMassNamesTheScenarioLine) {
  // Was "Structure 'chain-10-FIXED_FIXED': M is not positive definite" with no file.
  EXPECT_EQ(ErrorOf(Lines({"structure {",
                           "  chain { dof: 10 masses: [-1] springs: [10] boundary: FIXED_FIXED }",
                           "}", "pairs { stations: [2, 9] }", "design { added_damping: [0.05, 0.05] }"})),
            "s.pbtxt:2: structure.chain: Chain: masses[1] = -1 must be positive and finite");
}

TEST(ScenarioValues, PairMassMustBeFiniteAndPhysical) {
  const char* design = "design { added_damping: [0.05, 0.05] }";
  EXPECT_EQ(ErrorOf(Lines({kChain10, "pairs { stations: [2, 9]", "  mass: -1 }", design})),
            "s.pbtxt:3: pairs.mass = -1: expected a finite value >= 0 kg");
  // 1e300 kg made the trajectory subnormal; ten unit masses weigh 10 kg.
  EXPECT_THAT(ErrorOf(Lines({kChain10, "pairs { stations: [2, 9] mass: 1e300 }", design})),
              HasSubstr("s.pbtxt:2: pairs.mass = 1e+300: expected at most 1000 x the "
                        "structure's total mass 10 kg"));
}

TEST(ScenarioValues, DesignEntriesNameTheirLine) {
  EXPECT_EQ(ErrorOf(Lines({kChain10, "pairs { stations: [2, 9] }",
                           "design { added_damping: [0.05,", "  nan] }"})),
            "s.pbtxt:4: design.added_damping[2] = nan: expected a finite value in (0, 1000000000]");
  EXPECT_EQ(ErrorOf(Lines({kChain10, "pairs { stations: [2, 9] }",
                           "design { added_damping: [0.05, 0.05]", "  sensor_lag_beta: inf }"})),
            "s.pbtxt:4: design.sensor_lag_beta = inf: expected a finite value in [0, 1000000000] "
            "1/s");
}

TEST(ScenarioValues, RecordingLimitsMustBeFinite) {
  EXPECT_EQ(ErrorOf(Lines({kChain10, "pairs { stations: [2, 9] }",
                           "design { added_damping: [0.05, 0.05] }",
                           "recording { split_duration_s: nan }"})),
            "s.pbtxt:4: recording.split_duration_s = nan: expected a finite value >= 0 s");
}

// matrices { dof: 2 mass: [1,0,0,1] stiffness: [0,0,0,0] } was a SIGSEGV in the validator: the
// scenario converts; the design then explains the rigid-body modes (tests/cli).
TEST(ScenarioValues, AllZeroStiffnessConverts) {
  EXPECT_EQ(ErrorOf(Lines({"structure { matrices { dof: 2 mass: [1, 0, 0, 1] stiffness: [0, 0, 0, "
                           "0] } }",
                           "pairs { stations: [1] }", "design { rate_diag: [0.1] }"})),
            "<no InputError thrown>");
}

}  // namespace
}  // namespace dofc::scenario
