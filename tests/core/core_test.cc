#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <set>
#include <thread>

#include "core/json_reader.h"
#include "core/random.h"
#include "core/thread_pool.h"
#include "offroad/error.h"
#include "offroad/geometry.h"
#include "offroad/parameters.h"
#include "offroad/terrain.h"

namespace offroad {

TEST(Random, SameSeedSameStreamAndDerivedSeedsDiffer) {
  Rng a(42), b(42), c(43);
  for (int i = 0; i < 100; ++i) EXPECT_EQ(a.next_u64(), b.next_u64());
  EXPECT_NE(Rng(42).next_u64(), c.next_u64());
  std::set<uint64_t> seeds;
  for (uint64_t i = 0; i < 1000; ++i) seeds.insert(derive_seed(7, {i}));
  EXPECT_EQ(seeds.size(), 1000u);
}

TEST(Random, NormalHasUnitMomentsAndUniformStaysInRange) {
  Rng r(1);
  double sum = 0, sum2 = 0;
  const int n = 200000;
  for (int i = 0; i < n; ++i) {
    const double x = r.normal();
    sum += x;
    sum2 += x * x;
    const double u = r.uniform();
    ASSERT_GE(u, 0.0);
    ASSERT_LT(u, 1.0);
  }
  EXPECT_NEAR(sum / n, 0.0, 0.01);
  EXPECT_NEAR(sum2 / n, 1.0, 0.01);
}

TEST(ThreadPool, RunsEveryIndexOnceAndRethrows) {
  ThreadPool pool(3);
  std::vector<int> hits(1000, 0);
  pool.parallel_for(hits.size(), [&](size_t i, int w) {
    ASSERT_GE(w, 0);
    ASSERT_LT(w, 3);
    hits[i]++;
  });
  for (int h : hits) EXPECT_EQ(h, 1);
  EXPECT_THROW(pool.parallel_for(10, [](size_t i, int) { if (i == 5) throw std::runtime_error("x"); }),
               std::runtime_error);
  int count = 0;
  std::mutex m;
  pool.parallel_for(7, [&](size_t, int) { std::lock_guard l(m); ++count; });
  EXPECT_EQ(count, 7);
}

// Back-to-back small jobs race a worker still leaving one job against the next job's start (the
// spinning hand-off): every index of every job must run exactly once, with the job's own body.
TEST(ThreadPool, BackToBackJobsRunEachIndexOnceInBothCallerModes) {
  for (auto mode : {ThreadPool::Caller::waits, ThreadPool::Caller::works}) {
    ThreadPool pool(3, mode);
    ASSERT_EQ(pool.size(), 3);
    const auto caller = std::this_thread::get_id();
    std::vector<std::atomic<int>> hits(5);
    std::atomic<int> bad_worker{0}, caller_as_other{0}, caller_work{0};
    for (int job = 0; job < 20000; ++job) {
      const size_t n = 1 + job % 5;
      for (size_t i = 0; i < n; ++i) hits[i].store(0);
      pool.parallel_for(n, [&, job](size_t i, int w) {
        if (w < 0 || w >= 3) bad_worker++;
        const bool on_caller = std::this_thread::get_id() == caller;
        if (on_caller) caller_work++;
        if (on_caller && w != 0) caller_as_other++;
        hits[i].fetch_add(1 + job);
      });
      for (size_t i = 0; i < n; ++i) ASSERT_EQ(hits[i].load(), 1 + job) << "job " << job << " index " << i;
    }
    EXPECT_EQ(bad_worker.load(), 0);
    EXPECT_EQ(caller_as_other.load(), 0);
    if (mode == ThreadPool::Caller::waits) EXPECT_EQ(caller_work.load(), 0);
    else EXPECT_GT(caller_work.load(), 0);
    EXPECT_THROW(pool.parallel_for(4, [](size_t i, int) { if (i == 2) throw std::runtime_error("x"); }),
                 std::runtime_error);
    std::atomic<int> after{0};
    pool.parallel_for(4, [&](size_t, int) { after++; });
    EXPECT_EQ(after.load(), 4);
  }
}

TEST(JsonReader, ErrorsNameFileAndField) {
  auto doc = JsonDocument::parse(R"({"routes":[{"goal":{"x":"abc"}}]})", "suite.json");
  try {
    doc.root()["routes"].at(0)["goal"]["x"].number();
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("suite.json: routes[0].goal.x: expected a number"), std::string::npos)
        << e.what();
  }
  EXPECT_THROW(doc.root()["missing"], InputError);
  EXPECT_THROW(JsonDocument::parse("{ bad", "broken.json"), InputError);
  auto num = JsonDocument::parse(R"({"v": 5})", "f.json");
  EXPECT_THROW(num.root()["v"].number(0, 1), InputError);
  EXPECT_THROW(num.root().expect_only({"w"}), InputError);
}

// nlohmann::json alone keeps the last of two equal keys, so a pasted copy of a field would win silently.
TEST(JsonReader, RejectsDuplicateKeysNamingKeyPathAndLines) {
  const auto error_of = [](const std::string& text) {
    try {
      JsonDocument::parse(text, "dup.json");
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string("(no InputError)");
  };
  EXPECT_EQ(error_of("{\"a\": 1,\n \"a\": 2}"), "dup.json: duplicate key \"a\" on line 2 (first on line 1)");
  EXPECT_EQ(error_of(R"({"routes": [{"goal": {}}, {"goal": {"x": 1, "y": 2, "x": 3}}]})"),
            "dup.json: routes[1].goal: duplicate key \"x\" on line 1 (first on line 1)");
  // an escaped spelling is the same key once decoded
  EXPECT_EQ(error_of(R"({"ab": 1, "a\u0062": 2})"), "dup.json: duplicate key \"ab\" on line 1 (first on line 1)");
  // nlohmann's lexer ends the input at a NUL byte; what follows it is not looked at (found by test_fuzz)
  const char after_nul[] = "{\"a\": 1}\0]]}, \"a\": 2}";
  EXPECT_EQ(JsonDocument::parse(std::string(after_nul, sizeof after_nul - 1), "nul.json").json(),
            nlohmann::json({{"a", 1}}));
  // equal keys in different objects, and keys that only appear as string values, are fine
  EXPECT_NO_THROW(JsonDocument::parse(R"({"a": {"x": 1}, "b": {"x": "a"}, "c": ["a", "a"], "d": "{\"a\": 1, \"a\": 2}"})", "ok.json"));
}

TEST(Parameters, RejectsUnknownWrongTypeAndOutOfRange) {
  Parameters p;
  p.number("gain", 1.0, 0.0, 10.0, "a gain").integer("samples", 64, 1, 100000, "n").boolean("flag", false, "f");
  p.configure({{"gain", 2.5}, {"samples", 128}}, "ctrl");
  EXPECT_DOUBLE_EQ(p.get_number("gain"), 2.5);
  EXPECT_EQ(p.get_integer("samples"), 128);
  EXPECT_THROW(p.configure({{"gian", 1.0}}, "ctrl"), InputError);
  EXPECT_THROW(p.configure({{"gain", -1.0}}, "ctrl"), InputError);
  EXPECT_THROW(p.configure({{"samples", 1.5}}, "ctrl"), InputError);
  EXPECT_THROW(p.configure({{"flag", 1}}, "ctrl"), InputError);
}

TEST(Polyline, ProjectsAndInterpolates) {
  Polyline line({{0, 0}, {10, 0}, {10, 10}});
  EXPECT_DOUBLE_EQ(line.length(), 20.0);
  EXPECT_NEAR(line.project({5, 1}), 5.0, 1e-12);
  EXPECT_NEAR(line.project({11, 5}), 15.0, 1e-12);
  EXPECT_NEAR(line.point_at(15).x, 10.0, 1e-12);
  EXPECT_NEAR(line.point_at(15).y, 5.0, 1e-12);
  EXPECT_NEAR(line.lateral_offset({5, 2}), 2.0, 1e-12);
  EXPECT_NEAR(line.project({5, 1}, 12.0, 20.0), 12.0, 1e-12);
}

TEST(Pose2, LocalAndWorldAreInverse) {
  Pose2 pose{3, -2, 0.7};
  Vec2 w{10, 4};
  Vec2 l = pose.to_local(w);
  Vec2 back = pose.to_world(l);
  EXPECT_NEAR(back.x, w.x, 1e-12);
  EXPECT_NEAR(back.y, w.y, 1e-12);
  const Pose2 north{0, 0, M_PI / 2};
  EXPECT_NEAR(north.to_local(Vec2{0, 1}).x, 1.0, 1e-12);
}

TEST(Heightmap, BilinearHeightAndGradientOfAPlane) {
  Heightmap h;
  h.nx = 11;
  h.ny = 11;
  h.cell = 1.0;
  h.x0 = -5;
  h.y0 = -5;
  h.z.resize(121);
  for (int iy = 0; iy < 11; ++iy)
    for (int ix = 0; ix < 11; ++ix) h.at(ix, iy) = static_cast<float>(0.3 * (h.x0 + ix) - 0.1 * (h.y0 + iy));
  EXPECT_NEAR(h.height(1.25, 2.5), 0.3 * 1.25 - 0.25, 1e-6);
  EXPECT_NEAR(h.gradient(1.25, 2.5).x, 0.3, 1e-6);
  EXPECT_NEAR(h.gradient(1.25, 2.5).y, -0.1, 1e-6);
  EXPECT_NEAR(h.height(100, 0), h.height(5, 0), 1e-9);
}

TEST(Obstacle, FootprintDistanceIsSigned) {
  Obstacle box;
  box.shape = Obstacle::Shape::box;
  box.yaw = M_PI / 2;
  box.size[0] = 2;
  box.size[1] = 0.5;
  box.size[2] = 1;
  EXPECT_NEAR(box.footprint_distance(0, 0), -0.5, 1e-12);
  EXPECT_NEAR(box.footprint_distance(0, 3), 1.0, 1e-12);
  EXPECT_NEAR(box.footprint_distance(1.5, 0), 1.0, 1e-12);
  Obstacle rock;
  rock.size[0] = 1.0;
  rock.x = 5;
  EXPECT_NEAR(rock.footprint_distance(8, 0), 2.0, 1e-12);
}

}  // namespace offroad
