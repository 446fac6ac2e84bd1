#include "cli/dataset_command.h"

#include <cstdio>
#include <memory>

#include "cli/commands.h"
#include "cli/numeric_options.h"
#include "cli/python_controllers.h"
#include "pipeline/dataset.h"
#include "scenario/suite.h"

namespace offroad::cli {

void add_dataset_command(CLI::App& app) {
  auto* cmd = app.add_subcommand("dataset",
                                 "Record a controller's transitions on a suite (.npz shards and index.json, read "
                                 "with numpy; docs/python.md)");
  auto cfg = std::make_shared<DatasetConfig>();
  auto suite = std::make_shared<std::string>();
  auto observation = std::make_shared<std::string>("teacher");
  auto config_text = std::make_shared<std::string>();
  auto out = std::make_shared<std::string>();
  cmd->add_option("--controller", cfg->controller, "the controller that drives (see `offroad list`)")
      ->default_str("teacher");
  cmd->add_option("--suite", *suite, "suite name or suite file")->required();
  cmd->add_option("--observation", *observation, "what is recorded: teacher, student or state")
      ->default_str("teacher");
  cmd->add_option("--config", *config_text, "controller parameters: inline JSON or a JSON file");
  add_routes_repeats_seed_jobs(cmd, cfg->routes, cfg->repeats, cfg->seed, cfg->jobs,
                               "episodes per route (seeds K, K+1, ...)");
  cmd->add_option("--out", *out, "output folder: index.json and shards/<route>-seed<k>.npz")->required();
  cmd->add_flag("--overwrite", cfg->overwrite, "replace the dataset the --out folder holds");
  auto plugins = add_plugin_option(cmd);
  cmd->callback([=] {
    load_plugins(*plugins);
    if (is_python_controller(cfg->controller)) load_python_controller(cfg->controller, default_registry());
    check_seed_span("--seed", cfg->seed, cfg->repeats, "--repeats");
    cfg->observation = parse_observation_kind(*observation);
    cfg->controller_config = parse_config(*config_text);
    cfg->out = *out;
    const Suite s = load_suite(*suite);
    const DatasetSummary summary = record_dataset(*cfg, s, default_registry());
    std::printf("%s on %s: %d episodes (%d successes), %lld transitions; wrote %s/index.json and %d shards\n",
                cfg->controller.c_str(), s.name.c_str(), summary.episodes, summary.successes, summary.transitions,
                out->c_str(), summary.episodes);
  });
}

}  // namespace offroad::cli
