// The table's suites: the `--suites` selectors, the views a suite belongs to, and a table whose
// large view runs only some rows - their cells, the rows' "suites", the sections of table.md.
#include <gtest/gtest.h>

#include <filesystem>

#include "../input_error_of.h"
#include "../temp_dir.h"
#include "core/paths.h"
#include "harness/table.h"
#include "harness/table_suites.h"
#include "scenario/suite.h"
#include "offroad/registry.h"

namespace offroad {
namespace {

namespace fs = std::filesystem;

using Suites = std::vector<std::string>;

TEST(TableSuites, SelectorsPickTheViews) {
  const Suites large = {"slopes-test", "obstacles-test", "hybrid-test"}, paper = {"slopes", "obstacles", "hybrid"};
  const TableSuiteSelection d = select_table_suites("default");
  EXPECT_EQ(d.suites, (Suites{"slopes-test", "obstacles-test", "hybrid-test", "slopes", "obstacles", "hybrid"}));
  EXPECT_EQ(d.large_rows, kDefaultLargeRows);
  const TableSuiteSelection all = select_table_suites("all");
  EXPECT_EQ(all.suites, d.suites);
  EXPECT_EQ(all.large_rows, "");
  EXPECT_EQ(select_table_suites("large").suites, large);
  EXPECT_EQ(select_table_suites("paper").suites, paper);
  const TableSuiteSelection list = select_table_suites("hybrid-test,my/own.json");
  EXPECT_EQ(list.suites, (Suites{"hybrid-test", "my/own.json"}));
  EXPECT_EQ(list.large_rows, "");
  // the default config is the default selection
  const TableConfig config;
  EXPECT_EQ(config.suites, d.suites);
  EXPECT_EQ(config.large_rows, d.large_rows);

  EXPECT_EQ(table_suite_view("hybrid-test"), "large");
  EXPECT_EQ(table_suite_view("obstacles"), "paper");
  EXPECT_EQ(table_suite_view("validation"), "");
  EXPECT_EQ(table_suite_view("my/own.json"), "");
  // every suite of a view is a bundled suite
  for (const TableSuiteView& view : table_suite_views())
    for (const auto& s : view.suites) EXPECT_NO_THROW(load_suite(s)) << s;
}

TEST(TableSuites, BadSelectorsNameWhatIsWrong) {
  EXPECT_NE(test::input_error_of([] { select_table_suites(""); }).find("an empty suite name"), std::string::npos);
  EXPECT_NE(test::input_error_of([] { select_table_suites("slopes,,hybrid"); }).find("an empty suite name"),
            std::string::npos);
  EXPECT_NE(test::input_error_of([] { select_table_suites("hybrid,hybrid"); }).find("suite \"hybrid\" given twice"),
            std::string::npos);
  for (const char* validation : {"validation", "hybrid,validation", "some/where/validation.json"})
    EXPECT_NE(test::input_error_of([&] { select_table_suites(validation); }).find("is the validation suite"),
              std::string::npos)
        << validation;
}

// pid runs the paper and the large suite, straight the paper suite only; the report puts the large
// view first under its heading, with pid alone in it
TEST(TableSuites, TheLargeViewRunsOnlyItsRows) {
  TableConfig config;
  config.rows = "pid,straight";
  config.suites = {"slopes-test", "slopes"};
  config.large_rows = "pid";
  config.routes = 1;
  config.jobs = 2;
  config.name = "t";
  config.out_dir = test::temp_dir("table_suites/large_rows");
  const TableResult result = run_table(config, default_registry());
  ASSERT_EQ(result.failed_rows, 0) << result.markdown;
  EXPECT_EQ(result.episodes_done, 3);
  const auto& rows = result.json["rows"];
  ASSERT_EQ(rows.size(), 2u);
  EXPECT_EQ(rows[0]["name"], "pid");
  EXPECT_EQ(rows[0]["suites"], nlohmann::json(Suites{"slopes-test", "slopes"}));
  EXPECT_TRUE(rows[0]["categories"].contains("slopes-test"));
  EXPECT_EQ(rows[0]["categories"]["slopes-test"]["episodes"], 1);
  EXPECT_EQ(rows[1]["suites"], nlohmann::json(Suites{"slopes"}));
  EXPECT_FALSE(rows[1]["categories"].contains("slopes-test"));
  EXPECT_TRUE(rows[1]["categories"].contains("slopes"));
  EXPECT_FALSE(fs::exists(config.out_dir / "runs" / "straight" / "slopes-test"));
  EXPECT_TRUE(fs::exists(config.out_dir / "runs" / "pid" / "slopes-test" / "episodes.jsonl"));

  const std::string& md = result.markdown;
  const size_t headline = md.find("## Headline"), paper = md.find("## Paper view");
  ASSERT_NE(headline, std::string::npos) << md;
  ASSERT_NE(paper, std::string::npos) << md;
  EXPECT_LT(headline, paper);
  const std::string large_section = md.substr(headline, paper - headline);
  EXPECT_NE(large_section.find("| slopes-test sr |"), std::string::npos) << md;
  EXPECT_NE(large_section.find("| Reference path + PID |"), std::string::npos) << md;
  EXPECT_EQ(large_section.find("Straight"), std::string::npos) << md;
  EXPECT_NE(md.substr(paper).find("Straight"), std::string::npos) << md;
  // the csv has a line per cell: pid twice, straight once
  const std::string csv = read_file(config.out_dir / "t.csv");
  EXPECT_NE(csv.find("\npid,pid,slopes-test,0,1,"), std::string::npos) << csv;
  EXPECT_EQ(csv.find("\nstraight,straight,slopes-test"), std::string::npos) << csv;
  EXPECT_FALSE(fs::exists(config.out_dir / "routes_slopes-test.png"));  // 100 panels: not drawn
  EXPECT_TRUE(fs::exists(config.out_dir / "routes_slopes.png"));
}

}  // namespace
}  // namespace offroad
