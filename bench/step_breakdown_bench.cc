// Where one env step's time goes (issue 16), for the camera TADPO student and the privileged teacher
// of the `full` training profile on its routes (train suite + random hybrid routes, as rl_bench's
// *FullProfileRoutes): physics, the depth frame, observation assembly, the planners, the policy's
// action, episode starts and the share of the PPO / TADPO update, each in CPU ms per env step on one
// core and in % of their sum, then the env steps/s that sum implies against a short real collection
// (so the unexplained remainder shows).
//
// How it measures without timing hooks in the library: a ProbedEnv redoes DrivingEnv's reset() and
// step() (learning/driving_env.cc) from the same public calls - World::step, World::observe,
// the depth frame (what ObservationStage::observe does, split in its two calls: the ray cast, the
// training's source, timed with the OSMesa reference frame of the same state beside it), DrivingObserver::
// assemble - and times each call; the profile's 8 envs are stepped in turn on one thread, as a
// ThreadedVecEnv's worker steps its share. The planners run inside assemble(): a step whose guidance
// changed replanned, and its assemble() time above the median of the steps that did not is the plan.
// Then the real DrivingEnvs on a ThreadedVecEnv run a short collection (PpoTrainer::collect_rollout's
// calls in its order), on one core and on the profile's threads, and the update is timed with the
// real ActorCritic, ppo_loss / tad_loss, clip_grad_norm and Adam on that collection's rollout.
//
// A Google Benchmark program (one benchmark per env, one iteration each; the table on stdout, each
// part also a counter) so it builds and runs like the other benchmarks with bench_main.cc's process
// settings (LP_NUM_THREADS=0, the tuned allocator): the figures are those of a real training run.
// Run: `build/step_breakdown_bench` (under a minute on two loaded cores).
#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "core/random.h"
#include "core/thread_pool.h"
#include "learning/driving_env.h"
#include "learning/policy_checkpoint.h"
#include "learning/training_options.h"
#include "nn/optim.h"
#include "render/depth_raycast.h"
#include "render/renderer.h"
#include "rl/actor_critic.h"
#include "rl/losses.h"
#include "rl/rollout.h"
#include "rl/tadpo.h"

namespace offroad::learning {
namespace {

using Clock = std::chrono::steady_clock;

double ms_since(Clock::time_point t0) { return std::chrono::duration<double, std::milli>(Clock::now() - t0).count(); }

// The parts are timed in CPU time of the calling thread: on a shared machine a wall-clock interval
// also holds the slices other processes ran in, and every part runs on this thread (llvmpipe renders
// in it with LP_NUM_THREADS=0).
struct CpuTimer {
  double start = now();
  static double now() {
    timespec t{};
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
    return 1e3 * t.tv_sec + 1e-6 * t.tv_nsec;
  }
  double ms() const { return now() - start; }
};

double process_cpu_seconds() {
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return t.tv_sec + 1e-9 * t.tv_nsec;
}

struct Samples {
  std::vector<double> ms;
  void add(double value) { ms.push_back(value); }
  size_t count() const { return ms.size(); }
  double median() const {
    if (ms.empty()) return 0.0;
    std::vector<double> v = ms;
    std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
    return v[v.size() / 2];
  }
};

// The full profile's route list, built once (terrains generated once per distinct spec).
std::shared_ptr<const std::vector<DrivingRoute>> full_profile_routes() {
  static auto routes =
      std::make_shared<const std::vector<DrivingRoute>>(profile_routes(train_profile("full").routes));
  return routes;
}

bool same_points(const std::vector<Vec2>& a, const std::vector<Vec2>& b) {
  return a.size() == b.size() && std::equal(a.begin(), a.end(), b.begin(), [](Vec2 p, Vec2 q) {
           return p.x == q.x && p.y == q.y;
         });
}

// DrivingEnv's reset() and step() (driving_env.cc) from the same calls, each timed. The reward is
// not computed (a few arithmetic operations on values the World already holds).
class ProbedEnv {
 public:
  ProbedEnv(std::shared_ptr<const std::vector<DrivingRoute>> routes, const DrivingEnvConfig& config,
            std::shared_ptr<PlanningGridCache> grids)
      : routes_(std::move(routes)),
        config_(config),
        teacher_(config.observation == DrivingObservationKind::teacher),  // else the student's
        observer_(config.inputs, teacher_, !teacher_, std::move(grids)),
        spec_(observer_.spec()) {}

  Samples physics, observe, depth, depth_opengl, assemble_plain, assemble_replan, start_build, start_cold, start_warm;

  rl::EnvObservation reset(uint64_t seed) {
    const CpuTimer t0;
    Rng rng(seed);
    const int index = static_cast<int>(rng.below(routes_->size()));
    std::unique_ptr<World> world;
    bool built = false;
    if (index == route_index_ && core_.started()) {
      world = core_.release_world();
    } else {
      if (core_.started()) pool_.give(route_index_, core_.release_world());
      world = pool_.take(index);
      if (!world) {
        const CpuTimer tb;
        const DrivingRoute& r = (*routes_)[index];
        world = std::make_unique<World>(r.route, r.terrain, config_.world);
        start_build.add(tb.ms());
        built = true;
      }
      route_index_ = index;
    }
    core_.start(std::move(world), seed);
    observer_.reset(core_.context(derive_seed(seed, {hash_name("observer")})));
    rl::EnvObservation out = observe_now(/*timed=*/false);
    (built ? start_cold : start_warm).add(t0.ms());
    return out;
  }

  /// The step's outcome: terminated or truncated end the episode.
  bool step(const std::vector<float>& action, rl::EnvObservation& observation) {
    const Action a = clamp_action({double(action[0]), double(action[1])});
    const CpuTimer t0;
    const StepResult result = core_.step(a);
    physics.add(t0.ms());
    observation = observe_now(/*timed=*/true);
    return result.outcome != Outcome::none;
  }

 private:
  rl::EnvObservation observe_now(bool timed) {
    World& world = core_.world();
    CpuTimer t;
    Observation obs = world.observe(spec_);
    if (timed) observe.add(t.ms());
    if (spec_.depth) {
      // as ObservationStage: a ray caster and a Renderer per World (its GL objects cached per
      // thread), made at the episode's first frame; the observation is the configured source's
      if (!renderer_ || renderer_serial_ != world.serial()) {
        renderer_.reset();
        renderer_ = std::make_unique<Renderer>(world.model(), spec_.camera_width, spec_.camera_height);
        raycaster_ = std::make_unique<DepthRaycaster>(world.model());
        renderer_serial_ = world.serial();
      }
      t = CpuTimer();
      Image opengl = renderer_->depth(world.data(), spec_.camera_width, spec_.camera_height);
      if (timed) depth_opengl.add(t.ms());
      t = CpuTimer();
      Image raycast = raycaster_->depth(world.data(), spec_.camera_width, spec_.camera_height);
      if (timed) depth.add(t.ms());
      obs.depth = std::move(world.options().depth_source == DepthSource::raycast ? raycast : opengl);
    }
    const std::vector<Vec2> before = teacher_ ? observer_.dense_guidance() : observer_.sparse_waypoints();
    t = CpuTimer();
    DrivingObserver::Assembled assembled = observer_.assemble(obs);
    rl::EnvObservation out;
    out.vector = std::move(teacher_ ? assembled.teacher : assembled.student);
    out.image = std::move(assembled.image);
    const double ms = t.ms();
    if (timed) {
      const bool replanned = !same_points(before, teacher_ ? observer_.dense_guidance() : observer_.sparse_waypoints());
      (replanned ? assemble_replan : assemble_plain).add(ms);
    }
    return out;
  }

  std::shared_ptr<const std::vector<DrivingRoute>> routes_;
  DrivingEnvConfig config_;
  bool teacher_;
  DrivingObserver observer_;
  ObservationSpec spec_;
  WorldPool pool_;
  EpisodeCore core_;
  std::unique_ptr<Renderer> renderer_;
  std::unique_ptr<DepthRaycaster> raycaster_;
  uint64_t renderer_serial_ = 0;
  int route_index_ = -1;
};

// What is measured, per env: the profile's env config, network and update sizes.
struct Subject {
  const char* name;
  DrivingEnvConfig env;
  rl::ActorCriticConfig network;
  rl::PpoConfig ppo;
  bool tadpo = false;
  rl::TadpoConfig tadpo_config{};
  int teacher_buffer_steps = 0;  ///< TADPO's teacher buffer (all envs)
  int num_envs = 8, threads = 2;
};

Subject student_subject() {
  const TrainProfile p = train_profile("full");
  Subject s{"student (camera TADPO)", p.env, p.student_network, p.student_ppo};
  s.env.observation = DrivingObservationKind::student;
  s.tadpo = true;
  s.tadpo_config = p.tadpo;
  s.teacher_buffer_steps = p.tadpo.teacher_steps_per_env * p.num_envs;
  s.num_envs = p.num_envs;
  s.threads = p.threads;
  return s;
}

Subject teacher_subject() {
  const TrainProfile p = train_profile("full");
  Subject s{"teacher (privileged, MPPI-d)", p.env, p.teacher_network, p.teacher_ppo};
  s.env.observation = DrivingObservationKind::teacher;
  // as train_teacher: the residual teacher on the PID tracker starts at std 0.37
  if (s.env.inputs.teacher_base == TeacherBase::pid) {
    s.network.base_action_offset = teacher_base_offset(s.env.inputs);
    s.network.initial_log_std = std::min(s.network.initial_log_std, -1.0);
  }
  s.num_envs = p.num_envs;
  s.threads = p.threads;
  return s;
}

// The acting step of PpoTrainer::collect_rollout (trainer.cc): normaliser update, forward, sample.
struct Acted {
  rl::ObservationBatch observations;  ///< normalised as stored in the buffer
  nn::Matrix actions;
  nn::RowVector log_probs, values;
};
Acted act(rl::ActorCritic& policy, const rl::ObservationBatch& raw, Rng& rng) {
  policy.update_normalizer(raw.vector);
  Acted a;
  a.observations = raw;
  a.observations.vector = policy.normalize(raw.vector);
  const rl::ActorCriticOutput out = policy.forward(a.observations.vector, a.observations.image, nullptr, true);
  a.actions = policy.distribution().sample(out.mean, rng);
  a.log_probs = policy.distribution().log_prob(out.mean, a.actions);
  a.values = out.value;
  return a;
}

// A real collection as PpoTrainer::collect_rollout runs it, on the profile's envs and routes;
// `pool` null steps the envs in the calling thread (one core).
struct Collection {
  double wall_ms_per_step = 0, cpu_ms_per_step = 0;
  int episodes = 0;
  long long steps = 0;
};
Collection collect(const Subject& s, rl::ActorCritic& policy, int steps_per_env, ThreadPool* pool,
                   rl::RolloutBuffer* buffer) {
  auto envs = make_driving_envs(full_profile_routes(), s.env, s.num_envs, pool);
  const int n = envs->num_envs();
  Rng rng(11);
  // the first episodes' starts (cold Worlds, Renderers on new threads) are a training's once, not
  // its per-step cost
  rl::ObservationBatch observations = envs->reset_all(5);
  const double cpu0 = process_cpu_seconds();
  const auto t0 = Clock::now();
  Collection c;
  for (int t = 0; t < steps_per_env; ++t) {
    const Acted a = act(policy, observations, rng);
    rl::VecStep step = envs->step(a.actions.cwiseMax(-1.0f).cwiseMin(1.0f));
    nn::RowVector final_values = nn::RowVector::Zero(n);
    if (std::any_of(step.truncated.begin(), step.truncated.end(), [](uint8_t x) { return x != 0; }))
      final_values = policy.forward(policy.normalize(step.final_observations.vector), step.final_observations.image,
                                    nullptr, true)
                         .value;
    if (buffer) buffer->add(t, a.observations, a.actions, a.log_probs, a.values, step, final_values);
    c.episodes += static_cast<int>(step.finished.size());
    observations = std::move(step.observations);
  }
  c.steps = static_cast<long long>(steps_per_env) * n;
  c.wall_ms_per_step = ms_since(t0) / c.steps;
  c.cpu_ms_per_step = 1e3 * (process_cpu_seconds() - cpu0) / c.steps;
  if (buffer)
    buffer->compute_advantages(
        policy.forward(policy.normalize(observations.vector), observations.image, nullptr, true).value, s.ppo.gamma,
        s.ppo.gae_lambda);
  return c;
}

// The minibatches of one full-profile iteration: student ones from the rollout, and (TADPO) the
// expected number of teacher ones tadpo_schedule interleaves, over many seeded draws.
struct UpdateCount {
  int steps_per_iteration = 0;
  double student = 0, teacher = 0;
};
UpdateCount updates_per_iteration(const Subject& s) {
  UpdateCount u;
  u.steps_per_iteration = s.ppo.steps_per_env * s.num_envs;
  const int per_epoch = (u.steps_per_iteration + s.ppo.minibatch_size - 1) / s.ppo.minibatch_size;
  u.student = double(per_epoch) * s.ppo.epochs;
  if (s.tadpo) {
    const int teacher_batches = (s.teacher_buffer_steps + s.ppo.minibatch_size - 1) / s.ppo.minibatch_size;
    Rng rng(1);
    const int draws = 1000;
    long long teachers = 0;
    for (int d = 0; d < draws * s.ppo.epochs; ++d)
      for (rl::MinibatchSource m : rl::tadpo_schedule(per_epoch, teacher_batches, s.tadpo_config.teacher_probability, rng))
        teachers += m == rl::MinibatchSource::teacher;
    u.teacher = double(teachers) / draws;
  }
  return u;
}

// One minibatch update as PpoTrainer::update does it (loss with its backward pass, grad-norm
// clipping, one Adam step), timed `repeats` times on minibatches of the rollout.
Samples time_updates(rl::ActorCritic& policy, const rl::RolloutBuffer& buffer, const Subject& s, bool teacher_loss,
                     int repeats) {
  const rl::PpoConfig& ppo = s.ppo;
  nn::Adam optimizer(policy.parameters(), nn::AdamConfig{ppo.learning_rate});
  const auto normalize = [&policy](const nn::Matrix& raw) { return policy.normalize(raw); };
  Rng rng(3);
  Samples ms;
  while (static_cast<int>(ms.count()) < repeats) {
    for (const std::vector<int>& indices : rl::shuffled_minibatches(buffer.size(), ppo.minibatch_size, rng)) {
      if (static_cast<int>(indices.size()) < ppo.minibatch_size || static_cast<int>(ms.count()) >= repeats) continue;
      const CpuTimer t0;
      optimizer.zero_grad();
      if (teacher_loss) {
        // a teacher minibatch is gathered with the raw vectors normalised (trainer.cc); the rollout's
        // are normalised already, but the cost is the same
        benchmark::DoNotOptimize(rl::tad_loss(policy, buffer.gather(indices, normalize), s.tadpo_config.loss, true));
      } else {
        benchmark::DoNotOptimize(rl::ppo_loss(policy, buffer.gather(indices), ppo.loss, true));
      }
      nn::clip_grad_norm(optimizer.parameters(), ppo.max_grad_norm);
      optimizer.step();
      ms.add(t0.ms());
    }
  }
  return ms;
}

double load_average() {
  double load = 0;
  if (FILE* f = std::fopen("/proc/loadavg", "r")) {
    if (std::fscanf(f, "%lf", &load) != 1) load = 0;
    std::fclose(f);
  }
  return load;
}

// Episodes per env step of the committed full-profile run of `method` (the last line of its
// training.csv), or -1 without one: a fresh policy's episodes (what the probe drives) are no guide
// to how often a training's episodes end.
double committed_episode_rate(const std::string& method) {
  std::ifstream in(default_run_dir(method, 0) / "training.csv");
  std::string header, line, last;
  if (!std::getline(in, header)) return -1;
  while (std::getline(in, line))
    if (!line.empty()) last = line;
  const auto split = [](const std::string& text) {
    std::vector<std::string> fields;
    std::stringstream stream(text);
    for (std::string f; std::getline(stream, f, ',');) fields.push_back(f);
    return fields;
  };
  const std::vector<std::string> names = split(header), values = split(last);
  double steps = 0, episodes = 0;
  for (size_t k = 0; k < names.size() && k < values.size(); ++k) {
    if (names[k] == "env_steps") steps = std::atof(values[k].c_str());
    if (names[k] == "episodes") episodes = std::atof(values[k].c_str());
  }
  return steps > 0 ? episodes / steps : -1;
}

Samples merged(const std::vector<std::unique_ptr<ProbedEnv>>& envs, Samples ProbedEnv::*part) {
  Samples all;
  for (const auto& env : envs) all.ms.insert(all.ms.end(), ((*env).*part).ms.begin(), ((*env).*part).ms.end());
  return all;
}

void breakdown(benchmark::State& state, const Subject& s) {
  // 200 steps: each env passes two of MPPI-s's 10 s periodic replans, so their rate is the training's;
  // the real collection drives as long, so both see the same phases of their episodes
  const int probe_steps_per_env = 200, collection_steps_per_env = probe_steps_per_env;
  for (auto _ : state) {
    const auto routes = full_profile_routes();
    const rl::ObservationLayout layout = driving_layout(s.env);
    rl::ActorCritic policy(layout, 2, s.network, 1);
    const bool student = s.env.observation == DrivingObservationKind::student;

    // 1. the profile's envs, probed, stepped in turn on one core as a ThreadedVecEnv without a pool
    // does (so the 8 envs' Renderers alternate on one GL context, as in training), driven by the
    // freshly initialised policy at the VecEnv batch (the network a training starts with)
    const auto grids = std::make_shared<PlanningGridCache>();
    std::vector<std::unique_ptr<ProbedEnv>> probes;
    rl::ObservationBatch observations = rl::ObservationBatch::zeros(layout, s.num_envs);
    std::vector<uint64_t> episodes_of(s.num_envs, 0);
    for (int e = 0; e < s.num_envs; ++e) {
      probes.push_back(std::make_unique<ProbedEnv>(routes, s.env, grids));
      observations.set(e, probes[e]->reset(derive_seed(99, {uint64_t(e), 0})));
    }
    Rng rng(7);
    Samples act_batch, act_one;
    int probe_episodes = 0;
    for (int t = 0; t < probe_steps_per_env; ++t) {
      CpuTimer ta;
      benchmark::DoNotOptimize(act(policy, observations.select({0}), rng));
      act_one.add(ta.ms());
      ta = CpuTimer();
      const Acted a = act(policy, observations, rng);
      act_batch.add(ta.ms());
      for (int e = 0; e < s.num_envs; ++e) {
        const std::vector<float> action(a.actions.col(e).data(), a.actions.col(e).data() + 2);
        rl::EnvObservation obs;
        if (probes[e]->step(action, obs)) {
          ++probe_episodes;
          obs = probes[e]->reset(derive_seed(99, {uint64_t(e), ++episodes_of[e]}));
        }
        observations.set(e, obs);
      }
    }
    // more starts for their medians: six seeds (mostly new routes: a World build), then the same six
    // again (their Worlds from the pool, as nearly every start of a long training)
    for (int pass = 0; pass < 2; ++pass)
      for (uint64_t k = 0; k < 6; ++k) probes[0]->reset(derive_seed(1234, {k}));

    // env 0's first episode again with the env alone on the thread (its Renderer's GL objects stay
    // bound, its World stays in cache): the difference from env 0 among the 8 is what alternating costs
    ProbedEnv alone(routes, s.env, grids);
    {
      rl::ObservationBatch single = rl::ObservationBatch::zeros(layout, 1);
      single.set(0, alone.reset(derive_seed(99, {0, 0})));
      uint64_t restarts = 0;
      for (int t = 0; t < 2 * probe_steps_per_env; ++t) {
        const Acted a = act(policy, single, rng);
        rl::EnvObservation obs;
        if (alone.step({a.actions(0, 0), a.actions(1, 0)}, obs)) obs = alone.reset(derive_seed(98, {++restarts}));
        single.set(0, obs);
      }
    }

    // 2. the real collection: on one core (comparable to the parts), then on the profile's threads
    rl::RolloutBuffer buffer(collection_steps_per_env, s.num_envs, layout, 2);
    const Collection one_core = collect(s, policy, collection_steps_per_env, nullptr, &buffer);
    ThreadPool pool(s.threads);
    const Collection threaded = collect(s, policy, collection_steps_per_env, &pool, nullptr);

    // 3. the update share
    const UpdateCount updates = updates_per_iteration(s);
    const Samples ppo_update = time_updates(policy, buffer, s, false, 8);
    const Samples tad_update = s.tadpo ? time_updates(policy, buffer, s, true, 8) : Samples{};

    // the table: per-step parts as medians over the probed steps; what happens now and then (plans,
    // starts) as its median cost times how often it happens per env step
    const Samples physics = merged(probes, &ProbedEnv::physics), depth = merged(probes, &ProbedEnv::depth),
                  depth_opengl = merged(probes, &ProbedEnv::depth_opengl),
                  observe = merged(probes, &ProbedEnv::observe), replans = merged(probes, &ProbedEnv::assemble_replan),
                  starts_warm = merged(probes, &ProbedEnv::start_warm), starts_cold = merged(probes, &ProbedEnv::start_cold),
                  builds = merged(probes, &ProbedEnv::start_build);
    const double steps = static_cast<double>(physics.count());
    const double plain = merged(probes, &ProbedEnv::assemble_plain).median();
    double plan_total = 0;
    for (double ms : replans.ms) plan_total += std::max(0.0, ms - plain);
    const double plan_each = replans.count() ? plan_total / replans.count() : 0.0;
    const char* method = student ? "tadpo" : "teacher";
    double episode_rate = committed_episode_rate(method);
    const bool committed = episode_rate > 0;
    if (!committed)
      episode_rate = (probe_episodes + one_core.episodes + threaded.episodes) / (steps + one_core.steps + threaded.steps);
    struct Row {
      std::string name;
      double ms;
      bool env;  ///< runs in the env (on the VecEnv's threads), not in the learner's thread
    };
    char what[200];
    std::vector<Row> rows;
    rows.push_back({"physics (World::step, 20 substeps)", physics.median(), true});
    if (student) rows.push_back({"depth frame (DepthRaycaster::depth, 64x64)", depth.median(), true});
    rows.push_back({student ? "observation: World::observe (state)" : "observation: World::observe (state, height patch)",
                    observe.median(), true});
    rows.push_back({"observation: DrivingObserver::assemble (vectors, frame stack)", plain, true});
    std::snprintf(what, sizeof what, "planners (%s: %zu replans in %.0f steps, %.1f ms each)",
                  student ? "MPPI-s" : "MPPI-d", replans.count(), steps, plan_each);
    rows.push_back({what, plan_total / steps, true});
    std::snprintf(what, sizeof what, "episode starts (%.1f ms from the pool, 1 per %.0f steps%s)",
                  starts_warm.median(), 1.0 / std::max(episode_rate, 1e-12),
                  committed ? (std::string(" as ") + method + " seed0").c_str() : "");
    rows.push_back({what, starts_warm.median() * episode_rate, true});
    std::snprintf(what, sizeof what, "policy action (batch %d: %.2f ms; batch 1: %.2f ms)", s.num_envs,
                  act_batch.median(), act_one.median());
    rows.push_back({what, act_batch.median() / s.num_envs, false});
    if (s.tadpo)
      std::snprintf(what, sizeof what, "update share (%.0f PPO x %.0f ms + %.1f TAD x %.0f ms per %d steps)",
                    updates.student, ppo_update.median(), updates.teacher, tad_update.median(),
                    updates.steps_per_iteration);
    else
      std::snprintf(what, sizeof what, "update share (%.0f PPO x %.1f ms per %d steps)", updates.student,
                    ppo_update.median(), updates.steps_per_iteration);
    const double update_share =
        (updates.student * ppo_update.median() + updates.teacher * tad_update.median()) / updates.steps_per_iteration;
    rows.push_back({what, update_share, false});

    double total = 0, env_total = 0;
    for (const Row& r : rows) {
      total += r.ms;
      if (r.env) env_total += r.ms;
    }
    const double policy_share = act_batch.median() / s.num_envs;
    std::printf("\n%s, full profile (%zu routes), one core: %d envs x %d probed steps; load %.1f\n", s.name,
                routes->size(), s.num_envs, probe_steps_per_env, load_average());
    std::printf("  %-76s %8s %6s\n", "part (CPU time of one core)", "ms/step", "%");
    for (const Row& r : rows) std::printf("  %-76s %8.3f %6.1f\n", r.name.c_str(), r.ms, 100.0 * r.ms / total);
    std::printf("  %-76s %8.3f %6.1f\n", "sum", total, 100.0);
    std::printf("  implied: one core %.0f env steps/s; %d threads (env parts / %d) %.0f env steps/s\n",
                1e3 / total, s.threads, s.threads, 1e3 / (env_total / s.threads + policy_share + update_share));
    const double parts_collection = env_total + policy_share;
    const double unexplained = one_core.cpu_ms_per_step - parts_collection;
    // its envs' WorldPool starts empty, so an episode that ends there mostly builds a World for the
    // next route: a cost a long training, whose pool holds every route, hardly pays
    std::printf("  real collection, %d envs x %d steps, one core: %.2f ms/step CPU (%.2f wall); the parts but the "
                "update %.2f, unexplained %.2f (%.0f%%; %d episodes ended, on a cold World pool)\n",
                s.num_envs, collection_steps_per_env, one_core.cpu_ms_per_step, one_core.wall_ms_per_step,
                parts_collection, unexplained, 100.0 * unexplained / one_core.cpu_ms_per_step, one_core.episodes);
    std::printf("  real collection, %d threads: %.2f ms/step wall (%.0f env steps/s), %.2f CPU; with the update "
                "share: %.0f env steps/s\n",
                s.threads, threaded.wall_ms_per_step, 1e3 / threaded.wall_ms_per_step, threaded.cpu_ms_per_step,
                1e3 / (threaded.wall_ms_per_step + update_share));
    std::printf("  also: env 0 among the %d: physics %.3f ms, depth frame %.3f ms; on its route alone: %.3f, %.3f; "
                "a start on a new route %.0f ms (its World build %.0f ms)\n",
                s.num_envs, probes[0]->physics.median(), probes[0]->depth.median(), alone.physics.median(),
                alone.depth.median(), starts_cold.median(), builds.median());
    if (student)
      std::printf("  the OSMesa reference frame (Renderer::depth) of the same steps: %.3f ms; the ray cast %.3f ms\n",
                  depth_opengl.median(), depth.median());
    std::fflush(stdout);

    state.counters["total_ms"] = total;
    state.counters["physics_ms"] = physics.median();
    state.counters["depth_ms"] = depth.median();
    state.counters["depth_opengl_ms"] = depth_opengl.median();
    state.counters["observation_ms"] = observe.median() + plain;
    state.counters["planner_ms"] = plan_total / steps;
    state.counters["starts_ms"] = starts_warm.median() * episode_rate;
    state.counters["policy_ms"] = policy_share;
    state.counters["update_ms"] = update_share;
    state.counters["collection_1core_cpu_ms"] = one_core.cpu_ms_per_step;
    state.counters["collection_steps_per_s"] = 1e3 / threaded.wall_ms_per_step;
  }
}

void BM_StudentStepBreakdown(benchmark::State& state) { breakdown(state, student_subject()); }
void BM_TeacherStepBreakdown(benchmark::State& state) { breakdown(state, teacher_subject()); }
BENCHMARK(BM_StudentStepBreakdown)->Unit(benchmark::kSecond)->Iterations(1)->UseRealTime();
BENCHMARK(BM_TeacherStepBreakdown)->Unit(benchmark::kSecond)->Iterations(1)->UseRealTime();

}  // namespace
}  // namespace offroad::learning
