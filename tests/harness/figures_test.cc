// The table's pictures: route maps with each row's driven paths, and learning curves from the
// baselines' training.csv files.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include <opencv2/imgcodecs.hpp>

#include "../temp_dir.h"
#include "harness/figures.h"
#include "harness/plot.h"
#include "harness/run_files.h"
#include "harness/table.h"
#include "offroad/error.h"
#include "offroad/registry.h"
#include "scenario/suite.h"

namespace offroad {
namespace {

namespace fs = std::filesystem;

fs::path temp_dir(const std::string& name) { return test::temp_dir("figures/" + name); }

Route flat_route(const std::string& id, uint64_t seed, Vec2 start, Vec2 goal) {
  Route r;
  r.id = id;
  r.category = "test";
  r.terrain = {"flat", seed, nlohmann::json::object()};
  r.start = {start.x, start.y, std::atan2(goal.y - start.y, goal.x - start.x)};
  r.goal = goal;
  r.reference_path = {start, 0.5 * (start + goal), goal};
  return r;
}

EpisodeRecord record(const Route& route, int index, Outcome outcome, std::vector<Vec2> trajectory) {
  EpisodeRecord r;
  r.suite = "tiny";
  r.route = route.id;
  r.route_index = index;
  r.outcome = outcome;
  r.trajectory = std::move(trajectory);
  return r;
}

int channel_gap(const cv::Vec3b& pixel, const cv::Scalar& colour) {
  int gap = 0;
  for (int c = 0; c < 3; ++c) gap = std::max(gap, std::abs(pixel[c] - static_cast<int>(colour[c])));
  return gap;
}

cv::Vec3b pixel_at(const cv::Mat& image, const MapProjection& projection, Vec2 world) {
  const cv::Point2d p = projection.pixel(world);
  return image.at<cv::Vec3b>(static_cast<int>(std::floor(p.y)), static_cast<int>(std::floor(p.x)));
}

TEST(RouteMaps, EachRowsPathIsDrawnInItsColourOnItsRoutesPanel) {
  Suite suite{"tiny", "test", {flat_route("tiny-01", 1, {-40, -40}, {40, 0}), flat_route("tiny-02", 2, {0, -50}, {0, 50})}};
  const Route& a = suite.routes[0];
  const Route& b = suite.routes[1];
  // row 0 goes north then east and arrives; row 1 goes east then stops short, and also has a record
  // of a route the suite does not hold; row 1 never drove route 2
  const std::vector<std::vector<EpisodeRecord>> records = {
      {record(a, 0, Outcome::success, {{-40, -40}, {-40, -20}, {-40, 0}, {0, 0}, {40, 0}}),
       record(b, 1, Outcome::success, {{0, -50}, {20, -20}, {20, 20}, {0, 50}})},
      {record(a, 0, Outcome::stuck, {{-40, -40}, {0, -40}, {40, -40}, {40, -20}}),
       record(flat_route("elsewhere-08", 3, {0, 0}, {5, 5}), 7, Outcome::timeout, {{0, 0}, {5, 5}})}};
  RouteMapStyle style;
  style.panel_pixels = 200;
  const RouteMapFigure figure = render_route_maps(suite, {"row A", "row B"}, records, style);
  const RouteMapFigure plain = render_route_maps(suite, {"row A", "row B"}, {{}, {}}, style);

  ASSERT_EQ(figure.panels.size(), 2u);
  EXPECT_EQ(figure.panels[1].route, "tiny-02");
  EXPECT_EQ(figure.image.cols, 2 * (200 + 12) + 12);  // two routes: two columns
  EXPECT_EQ(figure.panels[0].area.size(), cv::Size(200, 200));
  EXPECT_GT(figure.image.rows, 200 + 22);

  const fs::path file = temp_dir("routes") / "routes_tiny.png";
  write_route_maps(suite, {"row A", "row B"}, records, file, style);
  const cv::Mat written = cv::imread(file.string(), cv::IMREAD_COLOR);
  ASSERT_FALSE(written.empty());
  ASSERT_EQ(written.size(), figure.image.size());

  struct Probe {
    size_t panel;
    Vec2 world;
    size_t row;
  };
  for (const Probe& probe : {Probe{0, {-40, -20}, 0}, Probe{0, {0, -40}, 1}, Probe{1, {20, 0}, 0}}) {
    const cv::Vec3b drawn = pixel_at(written, figure.panels[probe.panel].projection, probe.world);
    const cv::Vec3b under = pixel_at(plain.image, plain.panels[probe.panel].projection, probe.world);
    EXPECT_LE(channel_gap(drawn, plot::colour(probe.row)), 3) << "panel " << probe.panel << " at " << probe.world.x << "," << probe.world.y;
    EXPECT_GT(channel_gap(under, plot::colour(probe.row)), 40) << "the plain map already had the row's colour there";
  }
  // the unknown route's record drew nothing: route 2's panel has no row-1 colour on its (0, 0)..(5, 5)
  const cv::Vec3b off = pixel_at(written, figure.panels[1].projection, {5, 5});
  EXPECT_GT(channel_gap(off, plot::colour(1)), 40);

  EXPECT_THROW(render_route_maps(Suite{"empty", "test", {}}, {}, {}), InputError);
  EXPECT_THROW(render_route_maps(suite, {"only one label"}, records), InputError);
}

void write_text(const fs::path& file, const std::string& text) {
  fs::create_directories(file.parent_path());
  std::ofstream(file) << text;
}

const char* kHeader = "iteration,env_steps,episodes,episodic_return,episodic_length,success_rate,policy_loss\n";

TEST(LearningCurves, ReadsEverySeedOfEveryMethodAndDrawsThem) {
  const fs::path baselines = temp_dir("baselines");
  write_text(baselines / "tadpo" / "seed0" / "training.csv",
             std::string(kHeader) + "1,1000,0,,,,0.1\n2,2000,3,-5.5,100,0,0.1\n3,3000,8,-1.0,120,0.25,0.1\n"
                                    "4,4000,12,2.0,130,0.5,0.1\n");
  write_text(baselines / "tadpo" / "seed1" / "training.csv",
             std::string(kHeader) + "1,1000,2,-6,90,0,0.1\n2,2000,5,-3,95,0.1,0.1\n3,3000,9,0.5,99,0.4,0.1\n"
                                    "4,4000,13,3.5,101,0.7,0.1\n5,5000,1");  // a write cut short
  write_text(baselines / "rows.json", "{}");
  fs::create_directories(baselines / "notes" / "seed0");  // no training.csv: not a method

  const auto methods = read_learning_curves(baselines);
  ASSERT_EQ(methods.size(), 1u);
  EXPECT_EQ(methods[0].method, "tadpo");
  ASSERT_EQ(methods[0].seeds.size(), 2u);
  EXPECT_EQ(methods[0].seeds[1].seed, 1);
  ASSERT_EQ(methods[0].seeds[0].env_steps.size(), 4u);
  EXPECT_TRUE(std::isnan(methods[0].seeds[0].episodic_return[0]));
  EXPECT_DOUBLE_EQ(methods[0].seeds[0].success_rate[3], 0.5);
  EXPECT_EQ(methods[0].seeds[1].env_steps.size(), 4u);

  const fs::path file = temp_dir("curves") / "learning_curves.png";
  write_learning_curves(baselines, file);
  const cv::Mat image = cv::imread(file.string(), cv::IMREAD_COLOR);
  ASSERT_FALSE(image.empty());
  // two seeds: the mean is drawn in the method's colour, the seeds in a lighter one
  const cv::Scalar colour = plot::colour(0);
  int mean_pixels = 0;
  for (int y = 0; y < image.rows; ++y)
    for (int x = 0; x < image.cols; ++x) mean_pixels += channel_gap(image.at<cv::Vec3b>(y, x), colour) <= 2;
  EXPECT_GT(mean_pixels, 500);
  // a method can be given its table row's colour
  const cv::Mat recoloured = render_learning_curves(methods, {{"tadpo", 3}});
  int row_pixels = 0, default_pixels = 0;
  for (int y = 0; y < recoloured.rows; ++y)
    for (int x = 0; x < recoloured.cols; ++x) {
      row_pixels += channel_gap(recoloured.at<cv::Vec3b>(y, x), plot::colour(3)) <= 2;
      default_pixels += channel_gap(recoloured.at<cv::Vec3b>(y, x), colour) <= 2;
    }
  EXPECT_GT(row_pixels, 500);
  EXPECT_EQ(default_pixels, 0);

  EXPECT_THROW(write_learning_curves(temp_dir("no_baselines"), file), InputError);
}

std::string error_of(const fs::path& file) {
  try {
    read_training_curve(file);
  } catch (const InputError& e) {
    return e.what();
  }
  return "(no InputError)";
}

TEST(LearningCurves, AMalformedCsvNamesItsFileAndLine) {
  const fs::path dir = temp_dir("malformed");
  write_text(dir / "bad_number.csv", std::string(kHeader) + "1,1000,0,,,,0.1\n2,2000,3,minus one,1,0,0.1\n3,3000,4,1,1,0,0.1\n");
  write_text(dir / "bad_count.csv", std::string(kHeader) + "1,1000,0,,,\n");
  write_text(dir / "no_column.csv", "iteration,env_steps,episodic_return\n1,1000,2\n");
  write_text(dir / "backwards.csv", std::string(kHeader) + "1,2000,0,,,,0.1\n2,1000,3,1,1,0,0.1\n");
  EXPECT_NE(error_of(dir / "bad_number.csv").find((dir / "bad_number.csv").string() + ":3"), std::string::npos)
      << error_of(dir / "bad_number.csv");
  EXPECT_NE(error_of(dir / "bad_count.csv").find("bad_count.csv:2"), std::string::npos) << error_of(dir / "bad_count.csv");
  EXPECT_NE(error_of(dir / "no_column.csv").find("success_rate"), std::string::npos) << error_of(dir / "no_column.csv");
  EXPECT_NE(error_of(dir / "backwards.csv").find("backwards.csv:3"), std::string::npos) << error_of(dir / "backwards.csv");

  const fs::path baselines = temp_dir("malformed_baselines");
  fs::create_directories(baselines / "ppo" / "seed0");
  fs::copy_file(dir / "bad_number.csv", baselines / "ppo" / "seed0" / "training.csv");
  EXPECT_THROW(write_learning_curves(baselines, dir / "curves.png"), InputError);
  EXPECT_FALSE(fs::exists(dir / "curves.png"));
}

TEST(TableFigures, ATableRunWritesItsRouteMapsAndLearningCurves) {
  TableConfig config;
  config.rows = "pid";
  config.suites = {"slopes"};
  config.routes = 1;
  config.jobs = 1;
  config.out_dir = temp_dir("table");
  config.name = "t";
  const TableResult result = run_table(config, default_registry());
  ASSERT_EQ(result.failed_rows, 0) << result.markdown;
  for (const char* name : {"routes_slopes.png", "learning_curves.png"}) {
    EXPECT_NE(result.files_written.find((config.out_dir / name).string()), std::string::npos) << result.files_written;
    EXPECT_FALSE(cv::imread((config.out_dir / name).string()).empty()) << name;
  }
  // one route, one column
  EXPECT_EQ(cv::imread((config.out_dir / "routes_slopes.png").string()).cols, 360 + 2 * 12);
}

TEST(TableFigures, ShardsLeaveTheFiguresToTheirMerge) {
  TableConfig config;
  config.rows = "straight";
  config.suites = {"obstacles"};
  config.routes = 2;
  config.jobs = 1;
  config.name = "t";
  const fs::path root = temp_dir("shards");
  std::vector<fs::path> shards;
  for (int i = 0; i < 2; ++i) {
    config.shard = {i, 2};
    config.out_dir = root / std::to_string(i);
    shards.push_back(config.out_dir);
    ASSERT_EQ(run_table(config, default_registry()).failed_rows, 0);
    EXPECT_FALSE(fs::exists(config.out_dir / "routes_obstacles.png"));
  }
  const TableResult merged = merge_tables(root / "merged", shards);
  EXPECT_NE(merged.files_written.find("routes_obstacles.png"), std::string::npos) << merged.files_written;
  const cv::Mat map = cv::imread((root / "merged" / "routes_obstacles.png").string());
  ASSERT_EQ(map.cols, 2 * (360 + 12) + 12);
  // the merge draws every shard's paths: the picture of the table run in one piece, drawn from its
  // episodes.jsonl (which rounds trajectories to centimetres, as the shards' files do)
  config.shard = {};
  config.out_dir = root / "whole";
  ASSERT_EQ(run_table(config, default_registry()).failed_rows, 0);
  Suite suite = load_suite("obstacles");
  suite.routes.resize(2);
  const auto records = read_episode_log(config.out_dir / "runs" / "straight" / "obstacles" / "episodes.jsonl").records;
  ASSERT_EQ(records.size(), 2u);
  const RouteMapFigure whole = render_route_maps(suite, {select_rows(load_table_rows(), "straight")[0].label}, {records});
  ASSERT_EQ(whole.image.size(), map.size());
  EXPECT_EQ(cv::norm(whole.image, map, cv::NORM_INF), 0.0);
}

// Throws at every decision: each episode of its row ends as controller_error.
class AlwaysThrows : public Controller {
 public:
  std::string name() const override { return "always-throws"; }
  ObservationSpec observation_spec() const override { return {}; }
  void reset(const EpisodeContext&) override {}
  Action decide(const Observation&) override { throw std::runtime_error("injected fault"); }
};

// A row whose every episode is a controller_error, and a row that cannot start at all (a learned
// controller given a checkpoint that does not exist): the table reports each as failed with its
// message instead of a row of measured-looking zeros, and the other rows are unaffected.
TEST(TableFigures, ARowWhoseEveryEpisodeIsAControllerErrorIsReportedFailed) {
  const fs::path dir = temp_dir("broken_row");
  const fs::path rows = dir / "rows.json";
  {
    std::ofstream out(rows);
    out << R"({"rows": [{"name": "broken", "label": "Broken", "controller": "tadpo",
                         "config": {"checkpoint": "/nonexistent/policy.ckpt"}, "sets": ["mine"]},
                        {"name": "throwing", "label": "Throwing", "controller": "always-throws", "sets": ["mine"]}]})";
  }
  ControllerRegistry registry = default_registry();
  registry.add({"always-throws", "test", [] { return std::make_unique<AlwaysThrows>(); }, "figures_test"});
  TableConfig config;
  config.rows_file = rows;
  config.rows = "pid,broken,throwing";
  config.suites = {"slopes"};
  config.routes = 1;
  config.jobs = 1;
  config.out_dir = dir / "out";
  config.name = "t";
  const TableResult result = run_table(config, registry);
  EXPECT_EQ(result.failed_rows, 2) << result.markdown;
  const auto& table_rows = result.json["rows"];
  ASSERT_EQ(table_rows.size(), 3u);
  EXPECT_FALSE(table_rows[0].contains("error")) << table_rows[0].dump();
  EXPECT_TRUE(table_rows[0]["categories"].contains("slopes"));
  ASSERT_TRUE(table_rows[1].contains("error")) << table_rows[1].dump();
  const std::string cannot_start = table_rows[1]["error"].get<std::string>();
  EXPECT_NE(cannot_start.find("controller \"tadpo\" cannot start: /nonexistent/policy.ckpt"), std::string::npos)
      << cannot_start;
  EXPECT_FALSE(table_rows[1]["categories"].contains("slopes"));
  ASSERT_TRUE(table_rows[2].contains("error")) << table_rows[2].dump();
  const std::string every = table_rows[2]["error"].get<std::string>();
  EXPECT_NE(every.find("every episode ended as controller_error"), std::string::npos) << every;
  EXPECT_NE(every.find("injected fault"), std::string::npos) << every;
  EXPECT_FALSE(table_rows[2]["categories"].contains("slopes"));
  EXPECT_NE(result.markdown.find("broken failed"), std::string::npos) << result.markdown;
  EXPECT_NE(result.markdown.find("throwing failed"), std::string::npos) << result.markdown;
}

}  // namespace
}  // namespace offroad
