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

}  // namespace dofc::model
