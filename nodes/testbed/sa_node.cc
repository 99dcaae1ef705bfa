#include "testbed/sa_node.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <charconv>
#include <optional>
#include <string>
#include <vector>

#include "model/input_error.hpp"
#include "testbed/pair_endpoints.hpp"
#include "testbed/pair_loop.hpp"

namespace dofc::nodes {

std::optional<std::vector<int>> ParseListenTo(const std::string& text, int own_station) {
  if (text == "all") return std::nullopt;
  std::vector<int> st;
  if (text == "none") return st;
  auto fail = [&](const std::string& item, const std::string& why) {
    throw model::InputError(fmt::format(
        "dofc sa --listen-to '{}': {}: got '{}', expected 'all', 'none' or comma-separated "
        "station numbers of the other pairs (e.g. 3,9)",
        text, why, item));
  };
  size_t at = 0;
  while (at <= text.size()) {
    const size_t comma = std::min(text.find(',', at), text.size());
    const std::string item = text.substr(at, comma - at);
    int v = 0;
    const auto [end, ec] = std::from_chars(item.data(), item.data() + item.size(), v);
    if (item.empty() || ec != std::errc() || end != item.data() + item.size() || v < 1) {
      fail(item, "not a station number");
    }
    if (v == own_station) fail(item, "a pair does not listen to its own station");
    if (std::find(st.begin(), st.end(), v) != st.end()) fail(item, "listed twice");
    st.push_back(v);
    at = comma + 1;
  }
  std::sort(st.begin(), st.end());
  return st;
}

int RunSaNode(const SaNodeOptions& o) {
  InstallStopHandlers();
  PairEndpoints io(o);
  PairLoop pair(o, io);
  if (!pair.WaitForGainRow()) return 1;
  pair.Start();
  pair.Run();
  return pair.Finish();
}

}  // namespace dofc::nodes
