// Result files given to --resume: episodes.jsonl, one EpisodeRecord (to_json) per line.
#include "fuzz_target.h"

#include <stdexcept>

#include "core/json_reader.h"
#include "harness/episode.h"
#include "offroad/error.h"

namespace offroad::fuzz::episode_records {

int fuzz_one(const uint8_t* data, size_t size) {
  const std::string text = text_of(data, size);
  size_t begin = 0;
  for (int line = 1; begin < text.size(); ++line) {
    size_t end = text.find('\n', begin);
    if (end == std::string::npos) end = text.size();
    const std::string where = "episodes.jsonl:" + std::to_string(line);
    const std::string row = text.substr(begin, end - begin);
    begin = end + 1;
    if (row.empty()) continue;
    EpisodeRecord record;
    try {
      record = record_from_json(JsonDocument::parse(row, where).json(), where);
    } catch (const InputError&) {
      continue;
    }
    // an accepted record survives the writer: what to_json writes reads back to the same record
    const nlohmann::json written = to_json(record);
    const nlohmann::json again = to_json(record_from_json(nlohmann::json::parse(written.dump()), where + " (rewritten)"));
    if (again != written) throw std::logic_error(where + ": record does not round-trip: " + written.dump());
  }
  return 0;
}

}  // namespace offroad::fuzz::episode_records

OFFROAD_FUZZ_ENTRY(episode_records)
