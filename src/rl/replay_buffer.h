// The off-policy learners' experience: a fixed-capacity store of transitions (s, a, r, terminated,
// s'), sampled uniformly.
//
// Memory. A transition keeps both observations: the vector parts as float32 and the image parts
// quantised to uint8 over a fixed range (ReplayImageRange, default [0, 1] - the depth stack is
// already scaled into [0, 1] by 1/max_depth_m, so a step is 1/255 of 30 m = 12 cm, below what a
// policy input needs). Per transition: 2 * image_size bytes + 4 * (2 * vector_size + action_size
// + 1) + 1; for the student observation (2 x 64 x 64 depth, 12 values) that is 16 384 + 109 =
// 16 493 bytes, against 65 645 with float images (bytes_per_transition()). Storing s' separately
// costs a factor 2 over sharing it with the next slot (SB3's optimize_memory_usage), but the shared
// slot gives a wrong s' at an episode end, which matters here because truncated episodes bootstrap.
// The vector observations are stored raw; the learner normalises them when it samples.
//
// Frozen prefix. freeze() makes every transition stored so far permanent: later add()s overwrite,
// first-in first-out, only the slots after them. SAC+teacher uses it to keep its teacher half
// (sac.h).
#pragma once

#include <cstdint>
#include <vector>

#include "core/random.h"
#include "rl/vec_env.h"

namespace offroad::rl {

/// The range the image values are quantised over (values outside are clamped).
struct ReplayImageRange {
  float low = 0.0f;
  float high = 1.0f;
};

/// Sampled transitions, one per column; observations raw (vector not normalised), images
/// dequantised.
struct ReplayBatch {
  ObservationBatch observations;
  nn::Matrix actions;          ///< action_size x n, in [-1, 1] (what the env received)
  nn::RowVector rewards;
  nn::RowVector terminated;    ///< 1 where the episode ended in a true terminal state (no bootstrap)
  ObservationBatch next_observations;  ///< for an ended episode, its final observation
  int frozen_samples = 0;      ///< how many came from the frozen prefix
  int size() const { return static_cast<int>(actions.cols()); }
};

class ReplayBuffer {
 public:
  /// Room for `capacity` transitions (reserved, not touched: memory grows as they arrive). The
  /// privileged part of the layout is not stored. Throws InputError for a non-positive capacity or
  /// an empty image range.
  ReplayBuffer(long capacity, const ObservationLayout& layout, int action_size, ReplayImageRange range = {});

  /// Stores column e of every argument as one transition (n columns: e.g. one per env of a VecEnv
  /// step). `terminated[e]` != 0 marks a true terminal state; `next_observations` column e is the
  /// state after the action (the episode's final observation where it ended, not the reset one).
  void add(const ObservationBatch& observations, const nn::Matrix& actions, const std::vector<double>& rewards,
           const std::vector<uint8_t>& terminated, const ObservationBatch& next_observations);
  /// One transition from single-column pieces (same meaning as add()).
  void add_one(const ObservationBatch& observations, int column, const float* action, double reward, bool terminated,
               const ObservationBatch& next_observations, int next_column);
  /// Makes every stored transition permanent (see the header comment). Throws InputError if the
  /// buffer is full, since nothing could be added afterwards.
  void freeze();

  long size() const { return size_; }
  long capacity() const { return capacity_; }
  long frozen() const { return frozen_; }
  /// Transitions ever added (including overwritten ones).
  long long added() const { return added_; }
  const ObservationLayout& layout() const { return layout_; }
  int action_size() const { return action_size_; }

  /// `n` transitions drawn uniformly with replacement from all stored ones (frozen included).
  ReplayBatch sample(int n, Rng& rng) const;
  /// The transitions at `indices` (each in [0, size())).
  ReplayBatch gather(const std::vector<long>& indices) const;

  /// Bytes one transition occupies for `layout` (see the header comment).
  static long bytes_per_transition(const ObservationLayout& layout, int action_size);

 private:
  long next_slot();
  void write_observation(long slot, const ObservationBatch& batch, int column, bool next);
  void read_observation(long slot, ObservationBatch& batch, int column, bool next) const;

  long capacity_;
  ObservationLayout layout_;
  int action_size_;
  ReplayImageRange range_;
  long size_ = 0, frozen_ = 0, position_ = 0;
  long long added_ = 0;
  std::vector<float> vectors_, next_vectors_, actions_, rewards_;
  std::vector<uint8_t> images_, next_images_, terminated_;
};

}  // namespace offroad::rl
