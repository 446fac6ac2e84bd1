// The `offroad` command line: list, eval, table, merge, render, terrain, scenarios, train.
//
// Every command validates its input first; bad input prints one line "offroad: error: ..." and exits 2.
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iostream>

#include <CLI/CLI.hpp>

#include "cli/commands.h"
#include "core/allocator.h"
#include "harness/decision_watchdog.h"
#include "harness/run_info.h"
#include "offroad/error.h"
#include "offroad/version.h"

namespace {
// A controller decision abandoned by the watchdog may still be running on a detached thread; the
// normal exit would destroy globals under it, so leave without running destructors (all files are
// written and closed by now).
int leave(int code) {
  if (offroad::stuck_decision_threads() > 0) {
    std::fflush(nullptr);
    std::_Exit(code);
  }
  return code;
}
}  // namespace

int main(int argc, char** argv) {
  offroad::tune_allocator();
  offroad::set_command_line(argc, argv);
  offroad::cli::remember_arguments(argc, argv);
  // llvmpipe would otherwise start rendering threads for every context; the harness already runs
  // one episode per thread (docs/rendering.md). A user's own setting wins.
  setenv("LP_NUM_THREADS", "0", 0);
  CLI::App app{"offroad-bench: off-road autonomous driving benchmark on MuJoCo"};
  app.require_subcommand(1);
  app.set_version_flag("--version", offroad::kVersion);
  offroad::cli::add_commands(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::fprintf(stderr, "offroad: error: %s (see --help)\n", e.what());
    return 2;
  } catch (const offroad::InputError& e) {
    std::fprintf(stderr, "offroad: error: %s\n", e.what());
    return 2;
  } catch (const std::filesystem::filesystem_error& e) {
    // the system refused a file operation (a full disk, a read-only folder): not a bug
    std::fprintf(stderr, "offroad: error: %s: %s\n", e.path1().string().c_str(), e.code().message().c_str());
    return leave(2);
  } catch (const offroad::TooManyStuckDecisions& e) {
    std::fprintf(stderr, "offroad: error: %s\n", e.what());
    return leave(1);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "offroad: internal error: %s\n", e.what());
    return leave(1);
  }
  return leave(offroad::cli::exit_code());
}
