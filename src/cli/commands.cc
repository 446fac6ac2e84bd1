#include "cli/commands.h"
#include "cli/dataset_command.h"
#include "cli/numeric_options.h"
#include "cli/python_controllers.h"
#include "cli/train_command.h"

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <map>
#include <memory>
#include <set>
#include <sstream>

#include "core/json_reader.h"
#include "core/paths.h"
#include "core/run_folder.h"
#include "harness/evaluation.h"
#include "harness/plugins.h"
#include "harness/run_files.h"
#include "harness/stop_request.h"
#include "harness/budget.h"
#include "harness/table.h"
#include "harness/figures.h"
#include "pipeline/scaling.h"
#include "pipeline/table_training.h"
#include "harness/video_episode.h"
#include "offroad/error.h"
#include "offroad/registry.h"
#include "scenario/suite.h"
#include "terrain/generator.h"

namespace offroad::cli {

namespace fs = std::filesystem;

namespace {
int g_exit_code = 0;
std::vector<std::string> g_arguments;

/// The command line as a shell would need it typed again (single quotes where needed).
std::string quoted_command_line() {
  std::string line;
  for (const auto& arg : g_arguments) {
    const bool plain = !arg.empty() && arg.find_first_not_of("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ"
                                                             "0123456789-_./=:,+@%") == std::string::npos;
    std::string q = arg;
    if (!plain) {
      q = "'";
      for (char c : arg) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
      q += "'";
    }
    line += (line.empty() ? "" : " ") + q;
  }
  return line;
}

/// One line on stderr after a Ctrl-C: what was kept and the command that continues the run.
void report_interrupted(int done, int expected, const fs::path& folder) {
  if (folder.empty()) {
    std::fprintf(stderr, "offroad: interrupted after %d of %d episodes; nothing was written (no --out), so the run "
                 "cannot be resumed\n", done, expected);
  } else {
    std::string command = quoted_command_line();
    bool has_resume = false;
    for (const auto& arg : g_arguments) has_resume = has_resume || arg == "--resume" || arg.rfind("--resume=", 0) == 0;
    if (!has_resume) command += " --resume " + folder.string();
    std::fprintf(stderr, "offroad: interrupted: %d of %d episodes recorded in %s; resume with: %s\n", done, expected,
                 folder.string().c_str(), command.c_str());
  }
  g_exit_code = kInterruptedExitCode;
}

/// One line on stderr when episodes ended in a fault of the controller or the harness (each is
/// contained in its episode): how many of each outcome, and the first one's message.
void report_controller_faults(const std::vector<EpisodeRecord>& records) {
  std::map<std::string, int> counts;
  const EpisodeRecord* first = nullptr;
  for (const auto& r : records) {
    if (!is_fault_outcome(r.outcome)) continue;
    ++counts[outcome_name(r.outcome)];
    if (!first) first = &r;
  }
  if (!first) return;
  int total = 0;
  std::string kinds;
  for (const auto& [name, n] : counts) {
    total += n;
    kinds += (kinds.empty() ? "" : ", ") + name + " " + std::to_string(n);
  }
  std::fprintf(stderr, "offroad: %d of %zu episodes ended in a fault (%s); first: %s seed %llu: %s\n", total,
               records.size(), kinds.c_str(), first->route.c_str(), static_cast<unsigned long long>(first->seed),
               first->detail.c_str());
}

/// "a,b,,c" -> {"a", "b", "c"}
std::vector<std::string> split_list(const std::string& text) {
  std::vector<std::string> parts;
  std::stringstream in(text);
  for (std::string part; std::getline(in, part, ',');)
    if (!part.empty()) parts.push_back(part);
  return parts;
}

/// --resume DIR continues the run in DIR; --out, if given too, must name the same folder.
fs::path resume_folder(const std::string& resume, const std::string& out) {
  if (!out.empty() && fs::path(out).lexically_normal() != fs::path(resume).lexically_normal())
    throw InputError("--out " + out + " and --resume " + resume + ": a resumed run writes into the folder it continues; "
                     "give only --resume");
  return resume;
}

}  // namespace

std::shared_ptr<std::vector<std::string>> add_plugin_option(CLI::App* cmd) {
  auto plugins = std::make_shared<std::vector<std::string>>();
  cmd->add_option("--plugin", *plugins,
                  "load controllers from a plugin shared library, or a Python controller py:module:Callable "
                  "(repeatable)");
  return plugins;
}

void load_plugins(const std::vector<std::string>& files) {
  static std::vector<std::string> loaded;
  std::vector<std::string> all = plugins_from_environment();
  all.insert(all.end(), files.begin(), files.end());
  for (const auto& f : all) {
    if (is_python_controller(f)) {
      load_python_controller(f, default_registry());
      continue;
    }
    const std::string key = std::filesystem::absolute(f).lexically_normal().string();
    if (std::find(loaded.begin(), loaded.end(), key) != loaded.end()) continue;
    load_plugin(f, default_registry());
    loaded.push_back(key);
  }
}

namespace {

/// --view, --width, --height: how videos are drawn.
std::shared_ptr<VideoStyle> add_video_style_options(CLI::App* cmd) {
  auto style = std::make_shared<VideoStyle>();
  cmd->add_option("--view", style->view, "video view: chase, onboard or top");
  add_integer_option(cmd, "--width", style->width, 64, 1280, "video width, even (of each side with --compare)");
  add_integer_option(cmd, "--height", style->height, 64, 720, "video height, even");
  cmd->add_flag("!--no-plan", style->draw_plan, "do not draw the controller's waypoints and predicted path");
  cmd->add_option("--inset", style->inset,
                  "top-right picture: auto (the controller's camera observation, if any), depth (onboard depth "
                  "for any controller) or none");
  return style;
}

}  // namespace

nlohmann::json parse_config(const std::string& text) {
  if (text.empty()) return nlohmann::json::object();
  const auto first = text.find_first_not_of(" \t\n");
  // any inline JSON value (not only an object) is parsed, so that "[1,2]" is told what --config
  // takes rather than that no file of that name exists
  const bool inline_json = first != std::string::npos && std::string_view("{[\"").find(text[first]) != std::string_view::npos;
  std::error_code ec;
  if (!inline_json && !fs::is_regular_file(text, ec))
    throw InputError("--config " + text + ": expected a JSON object or a file (no such file)");
  const JsonDocument doc = inline_json ? JsonDocument::parse(text, "--config") : JsonDocument::load(text);
  if (!doc.json().is_object())
    throw InputError((inline_json ? std::string("--config") : text) + ": expected a JSON object or a file, got " +
                     doc.json().type_name());
  return doc.json();
}

void add_routes_repeats_seed_jobs(CLI::App* cmd, int& routes, int& repeats, uint64_t& seed, int& jobs,
                                  const std::string& repeats_help) {
  add_integer_option(cmd, "--routes", routes, 1, kMaxSuiteRoutes, "only the first N routes of each suite")->default_str("all");
  add_integer_option(cmd, "--repeats", repeats, 1, 100000, repeats_help);
  add_seed_option(cmd, "--seed", seed, "first seed K (K + repeats - 1 must fit too)");
  add_integer_option(cmd, "--jobs", jobs, 1, 4096, "episodes in parallel");
}

namespace {

void add_decision_limit_option(CLI::App* cmd, double& limit) {
  add_real_option(cmd, "--decision-limit", limit, 0.0, 1e6,
                  "wall-clock seconds a decision may take before its episode ends as controller_timeout (0: none)");
}

/// --route ID or --index N (counting from 0, so --index 2 is the route with id <suite>-03), on render
/// and terrain; `index` is -1 when --index was not given.
void add_route_options(CLI::App* cmd, std::string& id, int& index) {
  auto* by_id = cmd->add_option("--route", id, "route id, e.g. obstacles-03 (the suite file's \"id\")");
  add_integer_option(cmd, "--index", index, 0, kMaxSuiteRoutes - 1,
                     "route position in the suite, counting from 0 (--index 2 is <suite>-03); or give --route")
      ->default_str("")
      ->excludes(by_id);
}

std::string route_ids(const Suite& suite) {
  const auto& r = suite.routes;
  if (r.size() <= 10) {
    std::string ids;
    for (const auto& route : r) ids += (ids.empty() ? "" : ", ") + route.id;
    return ids;
  }
  return r[0].id + ", " + r[1].id + ", ..., " + r.back().id;
}

const Route& route_at(const Suite& suite, const std::string& id, int index) {
  const int n = static_cast<int>(suite.routes.size());
  if (!id.empty()) {
    for (const auto& route : suite.routes)
      if (route.id == id) return route;
    throw InputError("--route " + id + ": suite \"" + suite.name + "\" has no such route (ids: " + route_ids(suite) + ")");
  }
  if (index < 0) throw InputError("give --route ID or --index N (suite \"" + suite.name + "\" ids: " + route_ids(suite) + ")");
  if (index >= n)
    throw InputError("--index " + std::to_string(index) + ": suite \"" + suite.name + "\" has " + std::to_string(n) +
                     " routes, --index 0.." + std::to_string(n - 1) + " (counting from 0: --index 0 is " +
                     suite.routes[0].id + ")");
  return suite.routes[index];
}

void add_list(CLI::App& app) {
  auto* cmd = app.add_subcommand("list", "List controllers, suites and terrain presets, or one controller's parameters");
  auto plugins = add_plugin_option(cmd);
  auto controller = std::make_shared<std::string>();
  cmd->add_option("--controller", *controller,
                  "instead, list this controller's parameters: name, type, default, allowed values, description");
  cmd->callback([=] {
    load_plugins(*plugins);
    if (!controller->empty()) {
      const ControllerFactory& f = default_registry().factory(*controller);
      const auto declared = default_registry().create(f.name)->parameters().declared();
      std::printf("%s: %s%s\n", f.name.c_str(), f.description.c_str(),
                  f.origin == "built-in" ? "" : ("  [" + f.origin + "]").c_str());
      if (declared.empty()) {
        std::printf("no parameters\n");
      } else {
        std::printf("parameters (set with --config '{\"name\": value, ...}'):\n%s",
                    describe_parameters(declared).c_str());
      }
      return;
    }
    std::printf("controllers (offroad list --controller NAME shows one's parameters):\n");
    for (const auto& f : default_registry().factories())
      std::printf("  %-16s %s%s\n", f.name.c_str(), f.description.c_str(),
                  f.origin == "built-in" ? "" : ("  [" + f.origin + "]").c_str());
    std::printf("suites:\n");
    for (const auto& name : suite_names()) {
      const Suite s = load_suite(name);
      std::printf("  %-16s %zu routes (%s)\n", name.c_str(), s.routes.size(), s.category.c_str());
    }
    std::printf("terrain presets:\n");
    for (const auto& name : terrain_preset_names()) std::printf("  %s\n", name.c_str());
  });
}

void add_eval(CLI::App& app) {
  auto* cmd = app.add_subcommand("eval", "Evaluate one controller on a suite");
  auto cfg = std::make_shared<EvalConfig>();
  auto config_text = std::make_shared<std::string>();
  auto out = std::make_shared<std::string>();
  auto seed = std::make_shared<uint64_t>(0);
  cmd->add_option("--controller", cfg->controller, "controller name (see `offroad list`)")->required();
  cmd->add_option("--suite", cfg->suite, "suite name or suite file")->required();
  cmd->add_option("--config", *config_text, "controller parameters: inline JSON or a JSON file");
  add_routes_repeats_seed_jobs(cmd, cfg->routes, cfg->repeats, *seed, cfg->jobs, "episodes per route (seeds K, K+1, ...)");
  add_decision_limit_option(cmd, cfg->episode.decision_time_limit_s);
  auto depth_source = std::make_shared<std::string>("raycast");
  cmd->add_option("--depth-source", *depth_source,
                  "where camera depth observations come from: raycast (CPU, the default) or opengl (the OSMesa "
                  "reference)")
      ->check(CLI::IsMember({"raycast", "opengl"}))
      ->each([cfg](const std::string& v) {
        cfg->episode.world.depth_source = v == "opengl" ? DepthSource::opengl : DepthSource::raycast;
      })
      ->capture_default_str();
  cmd->add_option("--out", *out, "output folder for run.json, episodes.jsonl and summary.json");
  cmd->add_flag("--overwrite", cfg->overwrite, "replace the run the --out folder holds (without it, such a folder is refused)");
  auto resume = std::make_shared<std::string>();
  auto shard = std::make_shared<std::string>();
  cmd->add_option("--resume", *resume,
                  "continue the interrupted run in DIR, skipping its recorded episodes (same settings; --out may be "
                  "left out)");
  cmd->add_option("--shard", *shard,
                  "run only shard i of N (i/N): episode k belongs to shard k mod N; combine the shards with "
                  "`offroad merge`");
  auto videos = std::make_shared<std::string>();
  auto videos_of = std::make_shared<std::string>("all");
  auto style = add_video_style_options(cmd);
  cmd->add_option("--videos", *videos, "also render the episodes to DIR/<route>-seed<k>.mp4 (and DIR/videos.json)");
  cmd->add_option("--videos-of", *videos_of, "which episodes --videos renders: all or failures");
  auto plugins = add_plugin_option(cmd);
  cmd->callback([=] {
    load_plugins(*plugins);
    if (is_python_controller(cfg->controller)) load_python_controller(cfg->controller, default_registry());
    cfg->controller_config = parse_config(*config_text);
    check_seed_span("--seed", *seed, cfg->repeats, "--repeats");
    cfg->seed = *seed;
    cfg->out_dir = *out;
    if (!resume->empty()) {
      cfg->out_dir = resume_folder(*resume, *out);
      cfg->resume = true;
    }
    if (!shard->empty()) cfg->shard = parse_shard(*shard);
    // video options are bad input too: checked before the evaluation runs
    const VideoSelection selection = video_selection_from_name(*videos_of);
    if (!videos->empty()) check_video_style(*style);
    install_interrupt_handlers();
    cfg->stop = &process_stop_request();
    const EvalResult result = run_evaluation(*cfg, default_registry());
    if (result.secondary_rank) return;
    if (result.partial) {
      report_interrupted(static_cast<int>(result.records.size()), result.episodes_expected, cfg->out_dir);
      return;
    }
    std::printf("%s on %s: %d episodes\n", cfg->controller.c_str(), result.summary["suite"].get<std::string>().c_str(),
                result.metrics.episodes);
    std::printf("%s", format_metrics_table({{cfg->controller, result.metrics}}).c_str());
    std::printf("outcomes:");
    for (const auto& [k, v] : result.metrics.outcomes) std::printf(" %s=%d", k.c_str(), v);
    std::printf("\n");
    report_controller_faults(result.records);
    if (!cfg->out_dir.empty())
      std::printf("wrote %s/episodes.jsonl and %s/summary.json\n", cfg->out_dir.c_str(), cfg->out_dir.c_str());
    if (!videos->empty()) {
      const auto files = render_evaluation_videos(*cfg, result, *videos, selection, *style, default_registry());
      std::printf("wrote %zu video(s) and %s/videos.json\n", files.size(), videos->c_str());
    }
  });
}

/// The end of a table-like run (TableResult, BudgetResult): the resume line after a Ctrl-C, else its
/// markdown and the files written; exit code 1 when a row failed.
template <class Result>
void report_table_like(const Result& result, const fs::path& folder) {
  if (result.partial) {
    report_interrupted(result.episodes_done, result.episodes_expected, folder);
    return;
  }
  std::printf("%s", result.markdown.c_str());
  std::printf("wrote %s\n", result.files_written.c_str());
  if (result.failed_rows > 0) g_exit_code = 1;
}

void add_table(CLI::App& app) {
  auto* cmd = app.add_subcommand("table", "Evaluate the comparison table's rows on its test suites");
  auto cfg = std::make_shared<TableConfig>();
  auto seed = std::make_shared<uint64_t>(0);
  auto suites = std::make_shared<std::string>("default");
  cmd->add_option("--rows", cfg->rows, "row set or comma-separated row names (default: all)");
  cmd->add_option("--suites", *suites,
                  "default: the paper view (slopes, obstacles, hybrid: 8 / 8 / 15 routes) for every row and the large "
                  "held-out view (slopes-test, obstacles-test, hybrid-test: 100 routes each) for the rows " +
                      std::string(kDefaultLargeRows) +
                      "; large, paper: one view for every row; all: both for every row; or comma-separated suite "
                      "names or files")
      ->capture_default_str();
  cmd->add_option("--rows-file", cfg->rows_file, "extra rows (format of baselines/rows.json), e.g. for plugin controllers");
  add_routes_repeats_seed_jobs(cmd, cfg->routes, cfg->repeats, *seed, cfg->jobs, "episodes per route");
  add_decision_limit_option(cmd, cfg->decision_time_limit_s);
  cmd->add_option("--out", cfg->out_dir, "output folder (default out/table/; --out results/ refreshes the committed table)");
  cmd->add_flag("--overwrite", cfg->overwrite, "replace the table the --out folder holds (without it, such a folder is refused)");
  cmd->add_option("--name", cfg->name, "base name of the table files (default: table, or the row set, e.g. model_based)");
  auto resume = std::make_shared<std::string>();
  auto shard = std::make_shared<std::string>();
  auto* out = cmd->get_option("--out");
  cmd->add_option("--resume", *resume, "continue the interrupted table in DIR (same settings; --out may be left out)");
  cmd->add_option("--shard", *shard,
                  "run only shard i of N (i/N) of the table's episodes (rows x suites x routes x repeats); combine "
                  "the shards with `offroad merge`");
  auto retrain = std::make_shared<std::string>();
  auto profile = std::make_shared<std::string>("full");
  cmd->add_option("--retrain", *retrain,
                  "first train the learned rows' checkpoints that are missing (`--retrain`, `--retrain missing`) or "
                  "all of them (`--retrain all`), with `offroad train` and the --profile")
      ->expected(0, 1)
      ->default_str("missing");
  cmd->add_option("--profile", *profile,
                  "full: the bundled checkpoints (baselines/) and every route; quick: a tiny version of the whole "
                  "pipeline - every learned row trained with the quick profile into OUT/baselines/, then one route per "
                  "suite")
      ->check(CLI::IsMember({"quick", "full"}))
      ->capture_default_str();
  cmd->add_option("--baselines", cfg->baselines_dir,
                  "folder of the learned rows' checkpoints <method>/seed<S>/policy.ckpt (default: the bundled "
                  "baselines/; with --profile quick: OUT/baselines/)");
  auto* retrain_option = cmd->get_option("--retrain");
  auto* routes_option = cmd->get_option("--routes");
  auto plugins = add_plugin_option(cmd);
  cmd->callback([=] {
    load_plugins(*plugins);
    check_seed_span("--seed", *seed, cfg->repeats, "--repeats");
    cfg->seed = *seed;
    const TableSuiteSelection selection = select_table_suites(*suites);
    cfg->suites = selection.suites;
    cfg->large_rows = selection.large_rows;
    if (!resume->empty()) {
      cfg->out_dir = resume_folder(*resume, out->count() ? cfg->out_dir.string() : "");
      cfg->resume = true;
    }
    if (!shard->empty()) cfg->shard = parse_shard(*shard);
    Retrain mode = Retrain::none;
    if (retrain_option->count()) mode = parse_retrain(retrain->empty() ? "missing" : *retrain);
    apply_table_profile(*profile, routes_option->count() > 0, *cfg, mode);
    // Ctrl-C during a training ends the process: the runs that finished are kept and a second
    // `--retrain` (missing) trains only the rest
    const TableTrainingResult trained = train_table_rows(*cfg, mode, *profile, std::cerr);
    for (const auto& failure : trained.failures) std::fprintf(stderr, "offroad: training failed: %s\n", failure.c_str());
    if (!trained.failures.empty()) g_exit_code = 1;
    install_interrupt_handlers();
    cfg->stop = &process_stop_request();
    const TableResult result = run_table(*cfg, default_registry());
    if (result.secondary_rank) return;
    report_table_like(result, cfg->out_dir);
  });
}

/// A study over generated rows (budget, scaling): its files' prefix from --out, or --resume P
/// (with --out naming the same prefix, if given), run until done or Ctrl-C, then reported.
template <class Config, class Run>
void run_generated_study(Config& cfg, const std::string& out, bool out_given, const std::string& resume, const Run& run) {
  cfg.out = out;
  if (!resume.empty()) {
    cfg.out = resume_folder(resume, out_given ? out : "");
    cfg.resume = true;
  }
  install_interrupt_handlers();
  cfg.stop = &process_stop_request();
  report_table_like(run(cfg, default_registry()), cfg.out);
}

void add_budget(CLI::App& app) {
  auto* cmd = app.add_subcommand("budget", "Success against compute: the dense planners at fractions of their budget "
                                           "and the learned students on one suite (docs/metrics.md)");
  auto cfg = std::make_shared<BudgetConfig>();
  auto out = std::make_shared<std::string>(cfg->out.string());
  auto resume = std::make_shared<std::string>();
  cmd->add_option("--suite", cfg->suite, "suite name or file")->capture_default_str();
  cmd->add_option("--out", *out,
                  "files prefix: <out>.md, <out>.csv, <out>.png; the evaluations go to <out>-runs/")
      ->capture_default_str();
  cmd->add_option("--resume", *resume, "continue the interrupted budget run of prefix P (--out may be left out)");
  cmd->add_flag("--overwrite", cfg->overwrite, "replace the evaluations in <out>-runs/ (without it, they are refused)");
  auto planners = std::make_shared<std::string>("mppi-d+pid,cem-d+pid,rlmppi-d+pid");
  auto students = std::make_shared<std::string>("tadpo,dagger,ppo");
  auto fractions = std::make_shared<std::string>("-8,-6,-4,-2,0");
  cmd->add_option("--planners", *planners, "rows of baselines/rows.json with a dense planner")->capture_default_str();
  cmd->add_option("--students", *students, "learned rows of baselines/rows.json (empty: none)")->capture_default_str();
  cmd->add_option("--fractions", *fractions, "log2 of the budget fractions, each in [-20, 0]")->capture_default_str();
  add_seed_option(cmd, "--student-seed", cfg->student_seed, "the students' checkpoint seed");
  add_integer_option(cmd, "--routes", cfg->routes, 1, 100000, "only the first N routes of the suite (default: all)");
  add_integer_option(cmd, "--jobs", cfg->jobs, 1, 4096, "episodes in parallel");
  add_decision_limit_option(cmd, cfg->decision_time_limit_s);
  auto* out_option = cmd->get_option("--out");
  cmd->callback([=] {
    cfg->planners = split_list(*planners);
    cfg->students = split_list(*students);
    cfg->log2_fractions.clear();
    for (const auto& f : split_list(*fractions))
      cfg->log2_fractions.push_back(static_cast<int>(parse_integer("--fractions", f, -20, 0)));
    run_generated_study(*cfg, *out, out_option->count() > 0, *resume, run_budget);
  });
}

void add_scaling(CLI::App& app) {
  auto* cmd = app.add_subcommand("scaling", "Success against training length: every kept checkpoint of training runs on "
                                            "the validation and test suites, the checkpoint chosen on validation "
                                            "(docs/learning.md)");
  auto cfg = std::make_shared<ScalingConfig>();
  auto out = std::make_shared<std::string>(cfg->out.string());
  auto resume = std::make_shared<std::string>();
  auto runs = std::make_shared<std::vector<std::string>>();
  auto suites = std::make_shared<std::string>("slopes-test,obstacles-test,hybrid-test");
  auto references = std::make_shared<std::string>("teacher");
  cmd->add_option("--runs", *runs,
                  "ROW=DIR: a training run folder and the row of baselines/rows.json it trains, e.g. "
                  "tadpo=results/training/tadpo-seed0 (repeatable; the seed is read from the checkpoints)")
      ->required();
  cmd->add_option("--validation", cfg->validation_suite, "the suite checkpoints are chosen on (never a test suite)")
      ->capture_default_str();
  cmd->add_option("--suites", *suites, "the test suites the curves are drawn for")->capture_default_str();
  cmd->add_option("--references", *references, "rows of baselines/rows.json drawn as lines (empty: none)")
      ->capture_default_str();
  add_real_option(cmd, "--plateau-gain", cfg->plateau_gain, 0.0, 1.0,
                  "a run has plateaued when its last third of steps gains at most this validation success")
      ->capture_default_str();
  cmd->add_option("--out", *out,
                  "files prefix: <out>.md, <out>.csv, <out>.png, <out>-hours.png; the evaluations go to <out>-runs/")
      ->capture_default_str();
  cmd->add_option("--resume", *resume, "continue the interrupted scaling run of prefix P (--out may be left out)");
  cmd->add_flag("--overwrite", cfg->overwrite, "replace the evaluations in <out>-runs/ (without it, they are refused)");
  add_integer_option(cmd, "--routes", cfg->routes, 1, 100000, "only the first N routes of each suite (default: all)");
  add_integer_option(cmd, "--jobs", cfg->jobs, 1, 4096, "episodes in parallel");
  add_decision_limit_option(cmd, cfg->decision_time_limit_s);
  auto* out_option = cmd->get_option("--out");
  cmd->callback([=] {
    cfg->runs.clear();
    for (const std::string& item : *runs) {
      const size_t eq = item.find('=');
      if (eq == std::string::npos || eq == 0 || eq + 1 == item.size())
        throw InputError("--runs " + item + ": expected ROW=DIR, e.g. tadpo=results/training/tadpo-seed0");
      cfg->runs.push_back({item.substr(0, eq), item.substr(eq + 1)});
    }
    cfg->test_suites = split_list(*suites);
    cfg->references = split_list(*references);
    run_generated_study(*cfg, *out, out_option->count() > 0, *resume, run_scaling);
  });
}

void add_merge(CLI::App& app) {
  auto* cmd = app.add_subcommand("merge", "Combine the output folders of a run's shards (--shard i/N) into one");
  auto out = std::make_shared<std::string>();
  auto dirs = std::make_shared<std::vector<std::string>>();
  cmd->add_option("OUT", *out, "output folder of the merged run")->required();
  cmd->add_option("DIR", *dirs, "the shards' output folders (an eval's --out, or a table's --out)")->required();
  auto overwrite = std::make_shared<bool>(false);
  cmd->add_flag("--overwrite", *overwrite, "replace the run OUT holds (without it, such a folder is refused)");
  cmd->callback([=] {
    std::vector<fs::path> folders(dirs->begin(), dirs->end());
    for (const auto& dir : folders)
      if (fs::path(*out).lexically_normal() == dir.lexically_normal())
        throw InputError("merge: OUT " + *out + " is also one of the shards' folders; merge into a new folder");
    if (!*overwrite) refuse_to_replace_run(*out, /*resumable=*/false);
    std::error_code ec;
    if (fs::exists(folders[0] / "table_run.json", ec)) {
      const TableResult result = merge_tables(*out, folders);
      std::printf("%s", result.markdown.c_str());
      std::printf("merged %zu shard(s), %d episodes; wrote %s\n", folders.size(), result.episodes_done,
                  result.files_written.c_str());
      if (result.failed_rows > 0) g_exit_code = 1;
      return;
    }
    if (!fs::exists(folders[0] / "run.json", ec))
      throw InputError("merge: " + folders[0].string() + " has neither run.json (offroad eval --out) nor table_run.json "
                       "(offroad table --out)");
    const EvalResult result = merge_evaluations(*out, folders);
    std::printf("%s", format_metrics_table({{result.summary["controller"].get<std::string>(), result.metrics}}).c_str());
    std::printf("merged %zu shard(s), %d episodes; wrote %s/episodes.jsonl and %s/summary.json\n", folders.size(),
                result.metrics.episodes, out->c_str(), out->c_str());
  });
}

void add_render(CLI::App& app) {
  auto* cmd = app.add_subcommand("render", "Render an episode (or two controllers side by side) to an H.264 MP4");
  auto cfg = std::make_shared<VideoConfig>();
  auto suite = std::make_shared<std::string>();
  auto index = std::make_shared<int>(-1);
  auto route_id = std::make_shared<std::string>();
  auto config_text = std::make_shared<std::string>();
  auto compare = std::make_shared<std::string>();
  auto compare_configs = std::make_shared<std::vector<std::string>>();
  auto seed = std::make_shared<uint64_t>(0);
  auto max_seconds = std::make_shared<double>(0.0);
  cmd->add_option("--suite", *suite, "suite name or file")->required();
  add_route_options(cmd, *route_id, *index);
  auto* controller = cmd->add_option("--controller", cfg->controller, "controller name");
  cmd->add_option("--config", *config_text, "controller parameters: inline JSON or a JSON file");
  auto* both = cmd->add_option("--compare", *compare, "A,B: two controllers on the same route, side by side");
  cmd->add_option("--compare-config", *compare_configs, "parameters of A and of B (give both; inline JSON or files)")
      ->expected(2);
  controller->excludes(both);
  cmd->add_option("--out", cfg->out, "output .mp4 file")->required();
  add_seed_option(cmd, "--seed", *seed, "episode seed");
  add_real_option(cmd, "--max-seconds", *max_seconds, 0.0, kMaxRouteTimeLimit,
                  "end the episode (as a timeout) after this many simulated seconds (0: the route's time limit)");
  auto style = add_video_style_options(cmd);
  auto plugins = add_plugin_option(cmd);
  cmd->callback([=] {
    load_plugins(*plugins);
    if (cfg->controller.empty() && compare->empty()) throw InputError("render: give --controller NAME or --compare A,B");
    if (*max_seconds < 0) throw InputError("--max-seconds " + std::to_string(*max_seconds) + " must be >= 0");
    cfg->seed = *seed;
    cfg->style = *style;
    const Suite s = load_suite(*suite);
    cfg->route = route_at(s, *route_id, *index);
    if (*max_seconds > 0) cfg->route.time_limit_s = std::min(cfg->route.time_limit_s, *max_seconds);
    cfg->suite = s.name;
    if (compare->empty()) {
      cfg->controller_config = parse_config(*config_text);
      if (is_python_controller(cfg->controller) && !default_registry().contains(cfg->controller))
        load_python_controller(cfg->controller, default_registry());
      const EpisodeRecord record = render_episode_video(*cfg, default_registry());
      std::printf("%s on %s: %s (completion %.2f, %.1f m/s); wrote %s\n", cfg->controller.c_str(),
                  record.route.c_str(), outcome_name(record.outcome), record.completion, record.mean_speed,
                  cfg->out.string().c_str());
      return;
    }
    const auto comma = compare->find(',');
    if (comma == std::string::npos || comma == 0 || comma + 1 == compare->size() ||
        compare->find(',', comma + 1) != std::string::npos)
      throw InputError("--compare \"" + *compare + "\": expected two controller names, A,B");
    if (!config_text->empty()) throw InputError("render: --config is for --controller; use --compare-config with --compare");
    ComparedController a{compare->substr(0, comma)}, b{compare->substr(comma + 1)};
    if (!compare_configs->empty()) {
      a.config = parse_config((*compare_configs)[0]);
      b.config = parse_config((*compare_configs)[1]);
    }
    for (const ComparedController* side : {&a, &b})
      if (is_python_controller(side->name) && !default_registry().contains(side->name))
        load_python_controller(side->name, default_registry());
    const auto records = render_comparison_video(*cfg, a, b, default_registry());
    for (const auto& record : records)
      std::printf("%s on %s: %s (completion %.2f, %.1f m/s)\n", record.controller.c_str(), record.route.c_str(),
                  outcome_name(record.outcome), record.completion, record.mean_speed);
    std::printf("wrote %s\n", cfg->out.string().c_str());
  });
}

void add_terrain(CLI::App& app) {
  auto* cmd = app.add_subcommand("terrain",
                                 "Write a top-down picture of a route's terrain, or with --runs a map of the driven paths");
  auto suite = std::make_shared<std::string>();
  auto index = std::make_shared<int>(-1);
  auto route_id = std::make_shared<std::string>();
  auto png = std::make_shared<std::string>();
  auto scale = std::make_shared<double>(3.0);
  auto runs = std::make_shared<std::vector<std::string>>();
  auto failures = std::make_shared<bool>(false);
  cmd->add_option("--suite", *suite, "suite name or file")->required();
  add_route_options(cmd, *route_id, *index);
  cmd->add_option("--png", *png, "output PNG file")->required();
  add_real_option(cmd, "--scale", *scale, 0.25, 20.0, "pixels per metre (without --runs)");
  cmd->add_option("--runs", *runs,
                  "run folders (offroad eval --out) whose episodes.jsonl paths to draw over the routes' terrain, one "
                  "colour each: a panel per route (--route/--index: that one; --failures: the routes some run failed)");
  cmd->add_flag("--failures", *failures, "with --runs: only the routes where some run's episode failed");
  cmd->callback([=] {
    const Suite s = load_suite(*suite);
    if (runs->empty()) {
      if (*failures) throw InputError("--failures needs --runs");
      const Route& route = route_at(s, *route_id, *index);
      const Terrain terrain = generate_terrain(route.terrain);
      write_terrain_png(terrain, &route, *png, *scale);
      std::printf("wrote %s (%s, preset %s, seed %llu, %zu obstacles, route %.0f m)\n", png->c_str(), route.id.c_str(),
                  route.terrain.preset.c_str(), static_cast<unsigned long long>(route.terrain.seed),
                  terrain.obstacles.size(), route.length());
      return;
    }
    std::vector<std::string> labels;
    std::vector<std::vector<EpisodeRecord>> records;
    std::set<std::string> failed;
    for (const auto& dir : *runs) {
      const fs::path file = fs::path(dir) / "episodes.jsonl";
      if (!fs::exists(file)) throw InputError("--runs " + dir + ": no episodes.jsonl there (an offroad eval --out folder)");
      EpisodeLog log = read_episode_log(file);
      if (log.records.empty()) throw InputError(file.string() + ": no episodes");
      for (const auto& r : log.records) {
        if (r.suite != s.name)
          throw InputError(file.string() + ": episodes of suite \"" + r.suite + "\", not of --suite " + s.name);
        if (r.outcome != Outcome::success) failed.insert(r.route);
      }
      labels.push_back(log.records.front().controller + " (" + fs::path(dir).filename().string() + ")");
      records.push_back(std::move(log.records));
    }
    Suite shown = s;
    if (!route_id->empty() || *index >= 0) {
      shown.routes = {route_at(s, *route_id, *index)};
    } else if (*failures) {
      shown.routes.clear();
      for (const auto& route : s.routes)
        if (failed.count(route.id)) shown.routes.push_back(route);
      if (shown.routes.empty()) {
        std::printf("no failed episodes in %zu run(s): nothing to draw, %s not written\n", runs->size(), png->c_str());
        return;
      }
    }
    write_route_maps(shown, labels, records, *png);
    std::printf("wrote %s (%zu route(s), %zu run(s))\n", png->c_str(), shown.routes.size(), runs->size());
  });
}

void add_scenarios(CLI::App& app) {
  auto* cmd = app.add_subcommand("scenarios", "Route suites");
  cmd->require_subcommand(1);
  auto* gen = cmd->add_subcommand("generate",
                                   "Write one new suite (--category, --routes, --first-seed), or every suite of a "
                                   "generator spec (scenarios/generator.json, or --spec FILE)");
  auto out = std::make_shared<std::string>();
  auto in_place = std::make_shared<bool>(false);
  auto spec = std::make_shared<std::string>();
  auto request = std::make_shared<SuiteRequest>();
  auto* out_option = gen->add_option("--out", *out, "output folder of the suite files");
  gen->add_flag("--in-place", *in_place, "rewrite the bundled suites in the data folder's scenarios/ instead of --out")
      ->excludes(out_option);
  auto* spec_option = gen->add_option("--spec", *spec, "generator spec file in the format of scenarios/generator.json (default: that file)");
  auto* category = gen->add_option("--category", request->category,
                                   "write one new suite of this category: slopes, obstacles, hybrid or train (the "
                                   "route options and terrains of the bundled suite of that category)")
                       ->excludes(spec_option);
  auto* count = add_integer_option(gen, "--routes", request->count, 1, kMaxSuiteRoutes, "with --category: how many routes")
                    ->default_str("")
                    ->needs(category);
  auto* first_seed = add_seed_option(gen, "--first-seed", request->first_seed,
                                     "with --category: the first terrain seed (later routes count up from it)")
                         ->default_str("")
                         ->needs(category);
  gen->add_option("--name", request->name, "with --category: suite name and file name (default: <category>-<first seed>)")
      ->needs(category);
  gen->callback([=] {
    // regenerating into the bundled folder by accident would overwrite the benchmark's suites
    if (out->empty() && !*in_place)
      throw InputError("scenarios generate: give --out DIR (or --in-place to rewrite the bundled " +
                       data_path("scenarios").string() + ")");
    if (category->count() == 0) {
      const fs::path dir = *in_place ? data_path("scenarios") : fs::path(*out);
      for (const auto& f : generate_suites(dir, *spec)) std::printf("wrote %s\n", f.string().c_str());
      return;
    }
    if (*in_place) throw InputError("scenarios generate --category writes a new suite: give --out DIR, not --in-place");
    if (count->count() == 0 || first_seed->count() == 0)
      throw InputError("scenarios generate --category " + request->category + ": give --routes N and --first-seed S too");
    if (request->name.empty()) request->name = request->category + "-" + std::to_string(request->first_seed);
    const Suite suite = generate_custom_suite(*request);
    const fs::path file = fs::path(*out) / (suite.name + ".json");
    write_file_atomic(file, suite_to_json(suite, "offroad scenarios generate --category " + request->category +
                                                     " --routes " + std::to_string(request->count) + " --first-seed " +
                                                     std::to_string(request->first_seed)));
    std::printf("wrote %s (%zu %s routes; use it with --suite %s)\n", file.string().c_str(), suite.routes.size(),
                suite.category.c_str(), file.string().c_str());
  });
}
}  // namespace

void add_commands(CLI::App& app) {
  add_list(app);
  add_eval(app);
  add_table(app);
  add_merge(app);
  add_budget(app);
  add_scaling(app);
  add_render(app);
  add_terrain(app);
  add_scenarios(app);
  add_train_command(app);
  add_dataset_command(app);
}

int exit_code() { return g_exit_code; }

void remember_arguments(int argc, char** argv) { g_arguments.assign(argv, argv + argc); }

}  // namespace offroad::cli
