// Scenario suite files (scenarios/<name>.json, or any path given to --suite).
#include "fuzz_target.h"

#include <stdexcept>

#include "offroad/error.h"
#include "scenario/suite.h"

namespace offroad::fuzz::suite {

int fuzz_one(const uint8_t* data, size_t size) {
  Suite suite;
  try {
    suite = parse_suite(text_of(data, size), "fuzz-suite.json");
  } catch (const InputError&) {
    return 0;
  }
  // Whatever the reader accepts, the writer must write in a form that reads back the same: the
  // canonical text is a fixed point. (Its rounding may push a borderline route out of tolerance,
  // so the re-read may fail with an InputError; it must not fail any other way.)
  const std::string canonical = suite_to_json(suite);
  try {
    const Suite again = parse_suite(canonical, "fuzz-suite.canonical.json");
    if (suite_to_json(again) != canonical) throw std::logic_error("suite_to_json is not a fixed point:\n" + canonical);
  } catch (const InputError&) {
  }
  return 0;
}

}  // namespace offroad::fuzz::suite

OFFROAD_FUZZ_ENTRY(suite)
