#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "model/input_error.hpp"
#include "testbed/sa_node.hpp"

namespace dofc::nodes {
namespace {

using ::testing::HasSubstr;

TEST(ListenTo, ParsesAllNoneAndStationLists) {
  EXPECT_FALSE(ParseListenTo("all", 5).has_value());
  ASSERT_TRUE(ParseListenTo("none", 5).has_value());
  EXPECT_TRUE(ParseListenTo("none", 5)->empty());
  EXPECT_EQ(ParseListenTo("9,2,14", 5), (std::vector<int>{2, 9, 14}));
}

TEST(ListenTo, BadEntriesNameTheEntryAndWhatIsExpected) {
  auto message = [](const std::string& text) {
    try {
      ParseListenTo(text, 5);
    } catch (const model::InputError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_THAT(message("2,x"), HasSubstr("dofc sa --listen-to '2,x': not a station number: got "
                                        "'x', expected 'all', 'none' or comma-separated"));
  EXPECT_THAT(message("2,,3"), HasSubstr("not a station number: got ''"));
  EXPECT_THAT(message("0"), HasSubstr("not a station number: got '0'"));
  EXPECT_THAT(message("2,5"), HasSubstr("a pair does not listen to its own station: got '5'"));
  EXPECT_THAT(message("3,3"), HasSubstr("listed twice: got '3'"));
  EXPECT_THAT(message(""), HasSubstr("not a station number: got ''"));
}

}  // namespace
}  // namespace dofc::nodes
