// The message of the InputError a piece of code throws, for tests that check what it names.
#pragma once

#include <functional>
#include <string>

#include "offroad/error.h"

namespace offroad::test {

/// The InputError message of `body`, or "" if it did not throw one.
inline std::string input_error_of(const std::function<void()>& body) {
  try {
    body();
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

}  // namespace offroad::test
