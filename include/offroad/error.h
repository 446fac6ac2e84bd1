// The one error type for bad input.
//
// Two kinds of checks exist in offroad-bench, and the code says which:
//  - caller mistakes (a malformed file, an unknown name, an out-of-range parameter) throw InputError
//    with a message that names the file, field or value; the CLI prints it on one line and exits 2;
//  - internal invariants use OFFROAD_CHECK, which throws std::logic_error: a bug in offroad-bench.
#pragma once

#include <stdexcept>
#include <string>

namespace offroad {

/// Bad input from a user: the message names what was wrong (file, field, value).
class InputError : public std::runtime_error {
 public:
  explicit InputError(const std::string& message) : std::runtime_error(message) {}
};

}  // namespace offroad

#define OFFROAD_CHECK(condition, message)                                                       \
  do {                                                                                          \
    if (!(condition))                                                                           \
      throw std::logic_error(std::string("internal error: ") + (message) + " (" #condition ") at " \
                             __FILE__ ":" + std::to_string(__LINE__));                          \
  } while (0)
