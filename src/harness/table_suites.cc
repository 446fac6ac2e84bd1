#include "harness/table_suites.h"

#include <algorithm>
#include <filesystem>

#include "offroad/error.h"

namespace offroad {

const std::vector<TableSuiteView>& table_suite_views() {
  static const std::vector<TableSuiteView> views = {
      {"large", "Headline: the large held-out test suites (100 routes each, unless --routes cut them)",
       {"slopes-test", "obstacles-test", "hybrid-test"}},
      {"paper", "Paper view: the paper-sized suites (8 / 8 / 15 routes, unless --routes cut them), the paper's numbers in "
                "parentheses",
       {"slopes", "obstacles", "hybrid"}}};
  return views;
}

std::string table_suite_view(const std::string& suite) {
  for (const TableSuiteView& view : table_suite_views())
    if (std::find(view.suites.begin(), view.suites.end(), suite) != view.suites.end()) return view.name;
  return "";
}

TableSuiteSelection select_table_suites(const std::string& selector) {
  const auto& views = table_suite_views();
  const auto view_suites = [&](const std::string& name) {
    for (const TableSuiteView& view : views)
      if (view.name == name) return view.suites;
    return std::vector<std::string>{};
  };
  TableSuiteSelection selection;
  if (selector == "default" || selector == "all") {
    for (const TableSuiteView& view : views) selection.suites.insert(selection.suites.end(), view.suites.begin(), view.suites.end());
    if (selector == "default") selection.large_rows = kDefaultLargeRows;
    return selection;
  }
  if (selector == "large" || selector == "paper") return {view_suites(selector), ""};
  size_t begin = 0;
  while (begin <= selector.size()) {
    const size_t end = std::min(selector.find(',', begin), selector.size());
    const std::string suite = selector.substr(begin, end - begin);
    if (suite.empty())
      throw InputError("--suites \"" + selector + "\": an empty suite name (expected default, large, paper, all or "
                       "a comma-separated list of suites)");
    if (std::find(selection.suites.begin(), selection.suites.end(), suite) != selection.suites.end())
      throw InputError("--suites \"" + selector + "\": suite \"" + suite + "\" given twice");
    if (std::filesystem::path(suite).stem() == "validation")
      throw InputError("--suites \"" + selector + "\": \"" + suite + "\" is the validation suite, for choosing "
                       "checkpoints (offroad eval --suite validation), never for the table");
    selection.suites.push_back(suite);
    begin = end + 1;
  }
  return selection;
}

}  // namespace offroad
