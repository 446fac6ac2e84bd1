// The suites a comparison table evaluates (`offroad table --suites`): its two views - the large
// held-out test suites (100 routes per category) that give the headline cells, and the paper view
// (the paper-sized 8 / 8 / 15 routes) beside the paper's numbers - and the selectors that pick them.
#pragma once

#include <string>
#include <vector>

namespace offroad {

/// A group of the table's suites, reported as one table of its own.
struct TableSuiteView {
  std::string name;                 ///< "large" or "paper"
  std::string title;                ///< the heading of its section in table.md
  std::vector<std::string> suites;  ///< one per category: slopes, obstacles, hybrid
};

/// The large view first (the headline cells), then the paper view.
const std::vector<TableSuiteView>& table_suite_views();

/// The name of the view a suite belongs to ("large", "paper"), or "" for any other suite (a
/// suite file, a suite of the user's).
std::string table_suite_view(const std::string& suite);

/// The rows that `--suites default` evaluates on the large view too (every row gets the paper
/// view): the three students with three seeds each and the reference path, sized so that
/// `./run.sh table` fits its 45-minute budget (docs/metrics.md, "Suites and views").
inline constexpr const char* kDefaultLargeRows = "pid,tadpo,dagger,ppo";

/// What a `--suites` selector asks for: the suites, in table order, and the row selector
/// (table_rows.h) of the rows that run the large view's suites ("": every row).
struct TableSuiteSelection {
  std::vector<std::string> suites;
  std::string large_rows;
};

/// Resolves a `--suites` selector: "default" (both views, the large one for kDefaultLargeRows
/// only), "large", "paper", "all" (both views for every row), or a comma-separated list of suite
/// names or files (every row on each). Throws InputError for an empty or repeated entry, and for
/// the validation suite, which is for choosing checkpoints and never for the table.
TableSuiteSelection select_table_suites(const std::string& selector);

}  // namespace offroad
