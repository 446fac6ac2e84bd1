#include "pipeline/table_training.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <ostream>
#include <map>
#include <set>

#include "core/paths.h"
#include "learning/training_pipeline.h"
#include "offroad/error.h"

namespace offroad {

Retrain parse_retrain(const std::string& value) {
  if (value == "missing") return Retrain::missing;
  if (value == "all") return Retrain::all;
  throw InputError("--retrain: expected missing or all, not \"" + value + "\"");
}

namespace {
// A finished training wrote its checkpoint and, last, its run.json.
bool trained(const std::filesystem::path& dir) {
  std::error_code ec;
  return std::filesystem::exists(dir / "policy.ckpt", ec) && std::filesystem::exists(dir / "run.json", ec);
}
}  // namespace

std::vector<TrainingJob> plan_table_training(const std::vector<TableRow>& rows, const std::filesystem::path& baselines,
                                             Retrain mode) {
  if (mode == Retrain::none) return {};
  const std::vector<std::string>& methods = learning::training_methods();
  struct Wanted {
    const TableRow* row = nullptr;  ///< null: the teacher every student learns from
    std::string method;
  };
  std::map<std::pair<std::string, uint64_t>, Wanted> wanted;  // by (folder, seed)
  for (const TableRow& row : rows) {
    if (row.method.empty()) continue;
    if (std::find(methods.begin(), methods.end(), row.method) == methods.end()) {
      std::string known;
      for (const auto& m : methods) known += (known.empty() ? "" : ", ") + m;
      throw InputError("row \"" + row.name + "\": method \"" + row.method + "\" is not one `offroad train` knows (" +
                       known + "), so --retrain cannot train it");
    }
    for (const uint64_t seed : row.seeds) {
      auto [at, added] = wanted.insert({{table_row_folder(row), seed}, {&row, row.method}});
      const TableRow* other = at->second.row;
      if (!added && !other) at->second.row = &row;  // the teacher a student needs is also a row
      else if (!added &&
          (other->method != row.method || other->student_base != row.student_base ||
           other->student_sensor != row.student_sensor || other->student_guidance != row.student_guidance ||
           other->teacher_base != row.teacher_base))
        throw InputError("rows \"" + other->name + "\" and \"" + row.name + "\" share the checkpoint folder \"" +
                         table_row_folder(row) + "\" but are trained differently; give one its own \"folder\"");
    }
    if (learning::learns_from_teacher(row.method)) wanted.insert({{"teacher", 0}, {nullptr, "teacher"}});
  }
  const std::filesystem::path teacher = table_checkpoint(baselines, "teacher", 0);
  std::vector<TrainingJob> jobs;
  // methods in training order (the teacher first), then folders and seeds
  for (const auto& method : methods)
    for (const auto& [key, w] : wanted) {
      if (w.method != method) continue;
      TrainingJob job{method, key.second, table_checkpoint(baselines, key.first, key.second).parent_path(), {}, {}, {}, {}, {}};
      if (learning::learns_from_teacher(method)) job.teacher = teacher;
      if (w.row) {
        job.student_base = w.row->student_base;
        job.student_sensor = w.row->student_sensor;
        job.student_guidance = w.row->student_guidance;
        job.teacher_base = w.row->teacher_base;
      }
      if (mode == Retrain::all || !trained(job.out)) jobs.push_back(std::move(job));
    }
  return jobs;
}

void apply_table_profile(const std::string& profile, bool routes_given, TableConfig& config, Retrain& mode) {
  if (profile == "full") return;
  if (profile != "quick") throw InputError("--profile: expected quick or full, not \"" + profile + "\"");
  if (config.baselines_dir.empty()) config.baselines_dir = config.out_dir / "baselines";
  if (!routes_given) config.routes = 1;
  if (mode == Retrain::none) mode = Retrain::missing;
}

TableTrainingResult run_table_training(const std::vector<TrainingJob>& jobs, const std::string& profile,
                                       std::ostream& log, StopRequest* stop) {
  learning::train_profile(profile);  // an unknown profile fails before any work
  TableTrainingResult result;
  std::set<std::filesystem::path> failed_teachers;
  for (size_t i = 0; i < jobs.size(); ++i) {
    if (stop && stop->stop.load()) break;
    const TrainingJob& job = jobs[i];
    const std::string name = job.method + " seed " + std::to_string(job.seed);
    char prefix[64];
    std::snprintf(prefix, sizeof prefix, "[train %zu/%zu] ", i + 1, jobs.size());
    if (!job.teacher.empty() && failed_teachers.count(job.teacher)) {
      result.failures.push_back(name + ": not started, its teacher " + job.teacher.string() + " failed to train");
      log << prefix << result.failures.back() << std::endl;
      continue;
    }
    log << prefix << name << " (profile " << profile << ") -> " << job.out.string() << std::endl;
    const auto start = std::chrono::steady_clock::now();
    try {
      // a run.json left by an earlier run would make an interrupted retrain look finished
      std::error_code ec;
      std::filesystem::remove(job.out / "run.json", ec);
      LogFile progress(job.out / "train.log", AppendFile::Mode::truncate);
      learning::TrainOptions options;
      options.method = job.method;
      options.profile = profile;
      options.seed = job.seed;
      options.out = job.out;
      options.teacher = job.teacher;
      options.student_base = job.student_base;
      options.student_sensor = job.student_sensor;
      options.student_guidance = job.student_guidance;
      options.teacher_base = job.teacher_base;
      // --retrain asked for exactly these folders to be trained again
      options.overwrite = true;
      const learning::TrainResult r = learning::run_training(options, &progress);
      progress.close();
      ++result.trained;
      const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      char line[256];
      std::snprintf(line, sizeof line, "%s%s done in %.0f s: %lld env steps, final success %.2f", prefix, name.c_str(),
                    seconds, r.env_steps, r.last.success_rate);
      log << line << std::endl;
    } catch (const std::exception& e) {
      if (job.method == "teacher") failed_teachers.insert(job.out / "policy.ckpt");
      result.failures.push_back(name + ": " + e.what());
      log << prefix << "FAILED: " << result.failures.back() << std::endl;
    }
  }
  return result;
}

TableTrainingResult train_table_rows(const TableConfig& config, Retrain mode, const std::string& profile,
                                     std::ostream& log) {
  const auto jobs = plan_table_training(table_rows(config), table_baselines(config), mode);
  if (jobs.empty()) return {};
  if (!config.shard.whole()) throw InputError("--retrain with --shard: train first (without --shard), then run the shards");
  return run_table_training(jobs, profile, log);
}

}  // namespace offroad
