#include "core/run_folder.h"

#include <system_error>

#include <nlohmann/json.hpp>

#include "core/json_reader.h"
#include "core/paths.h"
#include "offroad/error.h"

namespace offroad {

namespace fs = std::filesystem;

namespace {
std::string plural(size_t n, const std::string& word) { return std::to_string(n) + " " + word + (n == 1 ? "" : "s"); }

// An output folder's run.json or table_run.json, or null when it cannot be read (described as such).
nlohmann::json read_run_file(const fs::path& file, std::string& problem) {
  try {
    return JsonDocument::load(file).json();
  } catch (const std::exception& e) {
    problem = e.what();
    return nullptr;
  }
}

size_t count_lines(const fs::path& file) {
  std::error_code ec;
  if (!fs::is_regular_file(file, ec)) return 0;
  size_t lines = 0;
  for (char c : read_file(file)) lines += c == '\n';
  return lines;
}
}  // namespace

std::string describe_run_folder(const fs::path& folder) {
  std::error_code ec;
  const auto has = [&](const char* name) { return fs::exists(folder / name, ec); };
  std::string problem;
  if (has("table_run.json")) {
    const nlohmann::json run = read_run_file(folder / "table_run.json", problem);
    if (!run.is_object()) return "a table run whose table_run.json cannot be read (" + problem + ")";
    const std::string name = run.value("name", std::string("table"));
    const size_t rows = run.contains("rows") && run["rows"].is_array() ? run["rows"].size() : 0;
    const bool finished = has((name + ".json").c_str());
    return std::string(finished ? "a finished" : "an unfinished") + " table \"" + name + "\" of " + plural(rows, "row");
  }
  if (has("run.json")) {
    const nlohmann::json run = read_run_file(folder / "run.json", problem);
    if (!run.is_object()) return "a run whose run.json cannot be read (" + problem + ")";
    if (run.value("kind", std::string()) == "eval") {
      const auto text = [&](const char* key) { return run.contains(key) ? run[key].dump() : std::string("?"); };
      size_t expected = 0;
      if (run.contains("route_ids") && run["route_ids"].is_array() && run.contains("repeats") &&
          run["repeats"].is_number_unsigned())
        expected = run["route_ids"].size() * run["repeats"].get<size_t>();
      const size_t recorded = count_lines(folder / "episodes.jsonl");
      const bool finished = has("summary.json") && recorded >= expected;
      std::string controller = text("controller"), suite = text("suite");
      return std::string(finished ? "a finished" : "an unfinished") + " eval of " + controller + " on " + suite + " (" +
             std::to_string(recorded) + " of " + plural(expected, "episode") + " recorded)";
    }
    if (run.contains("method"))
      return "a training of " + run["method"].dump() + (run.contains("seed") ? " seed " + run["seed"].dump() : "") +
             (run.contains("env_steps") ? " (" + run["env_steps"].dump() + " env steps)" : "");
    return "a run (run.json)";
  }
  if (has("episodes.jsonl")) return "an eval's records (episodes.jsonl, " + plural(count_lines(folder / "episodes.jsonl"), "episode") + ")";
  if (has("policy.ckpt") || has("training.csv")) return "an unfinished training (policy.ckpt or training.csv)";
  return "";
}

void refuse_to_replace_run(const fs::path& folder, bool resumable) {
  const std::string run = describe_run_folder(folder);
  if (run.empty()) return;
  throw InputError(folder.string() + " holds " + run + "; " +
                   (resumable ? "continue it with --resume " + folder.string() + ", or replace" : "replace") +
                   " it with --overwrite (or choose another folder)");
}

}  // namespace offroad
