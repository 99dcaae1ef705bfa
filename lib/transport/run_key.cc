#include "transport/run_key.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <cstdlib>
#include <random>
#include <stdexcept>

namespace dofc::transport {

std::string NewRunKey() {
  std::random_device device("/dev/urandom");
  std::string key;
  key.reserve(kRunKeyHexDigits);
  for (size_t i = 0; i < kRunKeyHexDigits / 8; ++i) {
    key += fmt::format("{:08x}", static_cast<uint32_t>(device()));
  }
  return key;
}

bool IsRunKey(std::string_view key) noexcept {
  return key.size() == kRunKeyHexDigits && std::all_of(key.begin(), key.end(), [](char c) {
           return std::isxdigit(static_cast<unsigned char>(c)) != 0;
         });
}

std::string RunKeyUserData(std::string_view key) {
  std::string data(kRunKeyUserDataPrefix);
  data += key;
  return data;
}

std::optional<std::string> RunKeyFromEnvironment() {
  const char* value = std::getenv(kRunKeyVariable);
  if (value == nullptr || *value == '\0') return std::nullopt;
  std::string key(value);
  if (!IsRunKey(key)) {
    throw std::invalid_argument(fmt::format(
        "{} is set but is not a run key ({} characters, expected {} hex digits): use the value "
        "`dofc testbed run` wrote to <run dir>/run.key, or unset it",
        kRunKeyVariable, key.size(), kRunKeyHexDigits));
  }
  std::transform(key.begin(), key.end(), key.begin(), [](char c) {
    return static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  });
  return key;
}

}  // namespace dofc::transport
