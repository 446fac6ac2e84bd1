// Output folders that already hold a run: an eval's, a table's or a training's. A new run never
// silently replaces one; it is continued with --resume or replaced with an explicit --overwrite.
#pragma once

#include <filesystem>
#include <string>

namespace offroad {

/// What `folder` holds of an earlier run, in words ("an unfinished eval of pid on hybrid (3 of 15
/// episodes recorded)", "a finished table \"table\" of 21 rows", "a training of tadpo seed 0"), or
/// "" when it holds none: an eval (run.json, episodes.jsonl), a table (table_run.json) or a training
/// (its run.json, policy.ckpt or training.csv).
std::string describe_run_folder(const std::filesystem::path& folder);

/// Refuses to start a new run in `folder` over the run it holds (describe_run_folder): throws
/// InputError "<folder> holds <run>; continue it with --resume <folder>, or replace it with
/// --overwrite" (`resumable` false: the command has no --resume, so only --overwrite is offered).
void refuse_to_replace_run(const std::filesystem::path& folder, bool resumable);

}  // namespace offroad
