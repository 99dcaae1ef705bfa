#pragma once

#include <stdexcept>
#include <string>

namespace dofc::model {

/// Bad input from a user: a file, a scenario entry, a command-line flag or a matrix that does
/// not satisfy a precondition. The message names the operation, the object (file:line where
/// there is one) and what to do; `main` prints it on one line and exits with status 2.
class InputError : public std::runtime_error {
 public:
  explicit InputError(const std::string& message) : std::runtime_error(message) {}
};

/// `error` with `origin` (a file, "file:line" or the flags a model came from) in front, unless
/// its message names it already: for checks deep inside a computation (modes, gains) that
/// know the numbers but not the input they came from.
inline InputError NamingOrigin(const InputError& error, const std::string& origin) {
  const std::string what = error.what();
  if (origin.empty() || what.find(origin) != std::string::npos) return error;
  return InputError(origin + ": " + what);
}

}  // namespace dofc::model
