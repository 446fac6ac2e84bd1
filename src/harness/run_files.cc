#include "harness/run_files.h"

#include <charconv>
#include <system_error>

#include "core/json_reader.h"
#include "core/paths.h"
#include "offroad/error.h"

namespace offroad {

namespace fs = std::filesystem;

Shard parse_shard(const std::string& text, const std::string& option) {
  const auto bad = [&](const std::string& why) -> Shard {
    throw InputError(option + " \"" + text + "\": " + why);
  };
  const auto slash = text.find('/');
  if (slash == std::string::npos) return bad("expected i/N, e.g. 0/4");
  auto parse = [&](const std::string& part, int& value) {
    const char* end = part.data() + part.size();
    const auto [ptr, ec] = std::from_chars(part.data(), end, value);
    return ec == std::errc() && ptr == end && !part.empty();
  };
  Shard shard;
  if (!parse(text.substr(0, slash), shard.index) || !parse(text.substr(slash + 1), shard.count))
    return bad("expected i/N with whole numbers, e.g. 0/4");
  if (shard.count < 1) return bad("N must be >= 1");
  if (shard.index < 0 || shard.index >= shard.count) return bad("i must be in 0.." + std::to_string(shard.count - 1));
  return shard;
}

EpisodeLog parse_episode_log(const std::string& text, const std::string& name) {
  EpisodeLog log;
  size_t begin = 0;
  for (int line = 1; begin < text.size(); ++line) {
    const size_t newline = text.find('\n', begin);
    if (newline == std::string::npos) {
      // only a kill in the middle of a write leaves a line without its newline
      log.dropped_partial_line = true;
      break;
    }
    const std::string row = text.substr(begin, newline - begin);
    const size_t next = newline + 1;
    if (!row.empty()) {
      const std::string where = name + ":" + std::to_string(line);
      log.records.push_back(record_from_json(JsonDocument::parse(row, where).json(), where));
      log.lines.push_back(line);
    }
    begin = next;
  }
  log.complete_text = text.substr(0, begin);
  return log;
}

EpisodeLog read_episode_log(const fs::path& file) {
  std::error_code ec;
  if (!fs::exists(file, ec)) return {};
  return parse_episode_log(read_file(file), file.string());
}

namespace {
// A step of a path and the path below it: ("a", "[2].b") -> "a[2].b", ("a", "b") -> "a.b", and
// ("a", ".") -> "a" ("." being the value itself). Appended piece by piece: GCC 12 reports a false
// -Wrestrict (GCC bug 105329) in `"[" + std::string&&`, the obvious way to write this.
std::string below(std::string step, const std::string& inner) {
  if (inner == ".") return step;
  if (inner[0] != '[') step += '.';
  step += inner;
  return step;
}

std::string index_step(size_t i) {
  std::string step = "[";
  step += std::to_string(i);
  step += ']';
  return step;
}
}  // namespace

std::string first_difference(const nlohmann::json& a, const nlohmann::json& b) {
  if (a.is_object() && b.is_object()) {
    for (const auto& [key, value] : a.items()) {
      if (!b.contains(key)) return key;
      const std::string inner = first_difference(value, b[key]);
      if (!inner.empty()) return below(key, inner);
    }
    for (const auto& [key, value] : b.items())
      if (!a.contains(key)) return key;
    return "";
  }
  if (a.is_array() && b.is_array()) {
    for (size_t i = 0; i < std::min(a.size(), b.size()); ++i) {
      const std::string inner = first_difference(a[i], b[i]);
      if (!inner.empty()) return below(index_step(i), inner);
    }
    if (a.size() != b.size()) return index_step(std::min(a.size(), b.size()));
    return "";
  }
  return a == b ? "" : ".";
}

namespace {
// The value at a path produced by first_difference, for the error message ("absent" if missing).
std::string value_at(const nlohmann::json& root, const std::string& path) {
  const nlohmann::json* v = &root;
  size_t i = 0;
  while (i < path.size()) {
    if (path[i] == '.') ++i;
    if (path[i] == '[') {
      const size_t close = path.find(']', i);
      const size_t index = std::stoul(path.substr(i + 1, close - i - 1));
      if (!v->is_array() || index >= v->size()) return "absent";
      v = &(*v)[index];
      i = close + 1;
    } else {
      const size_t end = path.find_first_of(".[", i);
      const std::string key = path.substr(i, end == std::string::npos ? std::string::npos : end - i);
      if (!v->is_object() || !v->contains(key)) return "absent";
      v = &(*v)[key];
      i = end == std::string::npos ? path.size() : end;
    }
  }
  std::string s = v->dump();
  if (s.size() > 60) s = s.substr(0, 57) + "...";
  return s;
}
}  // namespace

void check_same_run(const nlohmann::json& recorded, const nlohmann::json& wanted, const std::string& recorded_file) {
  nlohmann::json a = recorded, b = wanted;
  a.erase("run");
  b.erase("run");
  const std::string field = first_difference(a, b);
  if (field.empty()) return;
  const std::string path = field == "." ? "" : field;
  throw InputError(recorded_file + ": recorded run has " + path + " = " + value_at(a, path) + ", this command has " +
                   value_at(b, path) + "; resume with the same settings, or use another output folder");
}

void write_episode_log(const fs::path& file, const std::vector<EpisodeRecord>& records) {
  std::string text;
  for (const auto& r : records) text += to_json(r).dump() + "\n";
  write_file_atomic(file, text);
}

}  // namespace offroad
