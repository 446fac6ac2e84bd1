// Result files given to --resume and `offroad merge`: episodes.jsonl, one EpisodeRecord (to_json)
// per line, read by parse_episode_log (harness/run_files.h).
#include "fuzz_target.h"

#include <stdexcept>

#include "core/json_reader.h"
#include "harness/episode.h"
#include "harness/run_files.h"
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
  // the whole-file reader: an unterminated last line is dropped, any other bad line refuses the file
  EpisodeLog log;
  try {
    log = parse_episode_log(text, "episodes.jsonl");
  } catch (const InputError&) {
    return 0;
  }
  const bool unterminated = !text.empty() && text.back() != '\n';
  if (log.dropped_partial_line != unterminated) throw std::logic_error("partial last line misjudged");
  if (text.compare(0, log.complete_text.size(), log.complete_text) != 0 ||
      (!log.complete_text.empty() && log.complete_text.back() != '\n'))
    throw std::logic_error("complete_text is not the file's complete lines");
  if (log.records.size() != log.lines.size()) throw std::logic_error("one line number per record");
  // what resume rewrites reads back to the same records
  const EpisodeLog again = parse_episode_log(log.complete_text, "episodes.jsonl (rewritten)");
  if (again.dropped_partial_line || again.records.size() != log.records.size())
    throw std::logic_error("the rewritten file does not read back to the same records");
  return 0;
}

}  // namespace offroad::fuzz::episode_records

OFFROAD_FUZZ_ENTRY(episode_records)
