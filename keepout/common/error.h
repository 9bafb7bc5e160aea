#pragma once

#include <stdexcept>
#include <string>

namespace keepout {

/// Thrown for bad user input (a malformed file, a degenerate lasso, an inconsistent calibration).
/// The message names the offending field or value and, where it helps, what to do about it.
/// The command line turns it into a one-line error and exit status 2.
class InputError : public std::runtime_error {
 public:
  explicit InputError(const std::string& what) : std::runtime_error(what) {}
};

}  // namespace keepout
