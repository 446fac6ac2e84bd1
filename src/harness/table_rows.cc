#include "harness/table_rows.h"

#include <algorithm>
#include <sstream>

#include "core/json_reader.h"
#include "core/paths.h"
#include "offroad/error.h"

namespace offroad {

std::vector<TableRow> load_table_rows() { return load_table_rows(data_path("baselines/rows.json")); }

std::vector<TableRow> load_table_rows(const std::filesystem::path& file) {
  const JsonDocument doc = JsonDocument::load(file);
  const JsonField rows = doc.root()["rows"];
  std::vector<TableRow> out;
  for (size_t i = 0; i < rows.size(); ++i) {
    const JsonField r = rows.at(i);
    r.expect_only({"name", "label", "controller", "config", "sets", "paper", "method", "seeds", "checkpoint_key", "folder", "train",
                    "checkpoints"});
    TableRow row;
    row.name = r["name"].string();
    row.label = r.string_or("label", row.name);
    row.controller = r["controller"].string();
    if (auto c = r.find("config")) {
      if (!c->is_object()) c->fail("expected an object");
      row.config = c->raw();
    }
    if (auto s = r.find("sets"))
      for (size_t k = 0; k < s->size(); ++k) row.sets.push_back(s->at(k).string());
    if (auto p = r.find("paper")) row.paper = p->raw();
    row.method = r.string_or("method", "");
    row.checkpoint_key = r.string_or("checkpoint_key", "checkpoint");
    row.folder = r.string_or("folder", row.method);
    if (!row.method.empty() && (row.folder.empty() || row.folder.find('/') != std::string::npos || row.folder[0] == '.'))
      r["folder"].fail("expected a folder name under baselines/ (no '/', not starting with '.')");
    if (auto t = r.find("train")) {
      if (row.method.empty()) t->fail("train options without a method");
      t->expect_only({"student_base", "student_sensor", "student_guidance", "teacher_base"});
      row.student_base = t->string_or("student_base", "");
      row.student_sensor = t->string_or("student_sensor", "");
      row.student_guidance = t->string_or("student_guidance", "");
      const std::string guidance = t->string_or("student_guidance", "sparse");
      if (guidance != "sparse" && guidance != "dense") (*t)["student_guidance"].fail("must be \"sparse\" or \"dense\"");
      row.teacher_base = t->string_or("teacher_base", "");
      for (const char* key : {"student_base", "teacher_base"}) {
        const std::string v = t->string_or(key, "none");
        if (v != "none" && v != "pid") (*t)[key].fail("must be \"none\" or \"pid\"");
      }
      const std::string sensor = t->string_or("student_sensor", "depth");
      if (sensor != "depth" && sensor != "height_patch") (*t)["student_sensor"].fail("must be \"depth\" or \"height_patch\"");
    }
    if (auto s = r.find("seeds")) {
      if (row.method.empty()) (*s).fail("seeds without a method: only a learned row has checkpoints per seed");
      if (s->size() == 0) (*s).fail("expected at least one seed");
      for (size_t k = 0; k < s->size(); ++k) {
        const uint64_t seed = s->at(k).unsigned_integer();
        if (std::find(row.seeds.begin(), row.seeds.end(), seed) != row.seeds.end())
          s->at(k).fail("seed " + std::to_string(seed) + " is listed twice");
        row.seeds.push_back(seed);
      }
    } else if (!row.method.empty()) {
      row.seeds = {0};
    }
    if (auto c = r.find("checkpoints")) {
      if (row.method.empty()) c->fail("checkpoints without a method: only a learned row has checkpoints per seed");
      if (r.has("seeds")) c->fail("give the seeds either as \"seeds\" or as the keys of \"checkpoints\", not both");
      if (!c->is_object() || c->raw().empty()) c->fail("expected an object {\"<seed>\": \"file\"} with at least one seed");
      for (const auto& [key, value] : c->raw().items()) {
        const JsonField entry = (*c)[key];
        if (key.empty() || key.size() > 20 || key.find_first_not_of("0123456789") != std::string::npos)
          entry.fail("the key \"" + key + "\" is no seed (a non-negative integer)");
        uint64_t seed = 0;
        try {
          seed = std::stoull(key);
        } catch (const std::exception&) {
          entry.fail("the key \"" + key + "\" is no seed (a non-negative integer)");
        }
        const std::filesystem::path given = entry.string();
        if (given.empty()) entry.fail("expected a checkpoint file");
        row.checkpoints[seed] = given.is_absolute() ? given : file.parent_path() / given;
      }
      row.seeds.clear();
      for (const auto& [seed, file] : row.checkpoints) row.seeds.push_back(seed);
    }
    if (!row.method.empty() && row.config.contains(row.checkpoint_key))
      r["config"].fail("sets \"" + row.checkpoint_key + "\", which the table sets for the row's method \"" + row.method +
                       "\" (<baselines>/" + row.method + "/seed<S>/policy.ckpt)");
    for (const auto& existing : out)
      if (existing.name == row.name) r["name"].fail("duplicate row \"" + row.name + "\"");
    out.push_back(std::move(row));
  }
  return out;
}

std::filesystem::path table_checkpoint(const std::filesystem::path& baselines, const std::string& folder, uint64_t seed) {
  return baselines / folder / ("seed" + std::to_string(seed)) / "policy.ckpt";
}

std::string table_row_folder(const TableRow& row) { return row.folder.empty() ? row.method : row.folder; }

std::vector<TableRowRun> table_row_runs(const TableRow& row, const std::filesystem::path& baselines) {
  if (row.method.empty()) return {{"", row.config, std::nullopt}};
  std::vector<TableRowRun> runs;
  for (const uint64_t seed : row.seeds) {
    TableRowRun run{"seed" + std::to_string(seed), row.config, seed};
    const auto explicit_file = row.checkpoints.find(seed);
    run.config[row.checkpoint_key] = explicit_file != row.checkpoints.end()
                                         ? explicit_file->second.string()
                                         : table_checkpoint(baselines, table_row_folder(row), seed).string();
    runs.push_back(std::move(run));
  }
  return runs;
}

std::vector<TableRow> select_rows(const std::vector<TableRow>& rows, const std::string& selector) {
  if (selector.empty() || selector == "all") return rows;
  std::vector<TableRow> out;
  for (const auto& r : rows)
    for (const auto& s : r.sets)
      if (s == selector) out.push_back(r);
  if (!out.empty()) return out;
  std::stringstream ss(selector);
  std::string name;
  while (std::getline(ss, name, ',')) {
    bool found = false;
    for (const auto& r : rows)
      if (r.name == name) {
        out.push_back(r);
        found = true;
      }
    if (!found) {
      std::string known;
      for (const auto& r : rows) known += (known.empty() ? "" : ", ") + r.name;
      throw InputError("--rows: unknown row or row set \"" + name + "\" (rows: " + known + ")");
    }
  }
  return out;
}

std::vector<TableRow> all_table_rows(const std::filesystem::path& rows_file) {
  std::vector<TableRow> all_rows = load_table_rows();
  if (!rows_file.empty()) {
    for (auto& extra : load_table_rows(rows_file)) {
      for (const auto& r : all_rows)
        if (r.name == extra.name)
          throw InputError(rows_file.string() + ": row \"" + extra.name +
                           "\" is already a row of baselines/rows.json; choose another name");
      all_rows.push_back(std::move(extra));
    }
  }
  return all_rows;
}

nlohmann::json table_row_identity(const TableRow& row) {
  nlohmann::json j = {{"name", row.name}, {"controller", row.controller}, {"config", row.config}};
  if (!row.method.empty()) {
    j["method"] = row.method, j["seeds"] = row.seeds, j["checkpoint_key"] = row.checkpoint_key, j["folder"] = table_row_folder(row);
    if (!row.student_base.empty()) j["student_base"] = row.student_base;
    if (!row.student_sensor.empty()) j["student_sensor"] = row.student_sensor;
    if (!row.student_guidance.empty()) j["student_guidance"] = row.student_guidance;
    if (!row.teacher_base.empty()) j["teacher_base"] = row.teacher_base;
    if (!row.checkpoints.empty()) {
      nlohmann::json files = nlohmann::json::object();
      for (const auto& [seed, file] : row.checkpoints) files[std::to_string(seed)] = file.generic_string();
      j["checkpoints"] = files;
    }
  }
  return j;
}

std::string default_table_name(const std::vector<TableRow>& all_rows, const std::string& selector) {
  bool is_set = false;
  for (const auto& r : all_rows)
    for (const auto& s : r.sets) is_set = is_set || s == selector;
  std::string name = selector.empty() || selector == "all" ? "table" : is_set ? selector : "table_custom";
  for (auto& c : name)
    if (c == '-') c = '_';
  return name;
}

}  // namespace offroad
