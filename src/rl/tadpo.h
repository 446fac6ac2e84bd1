// TADPO's minibatch order: how an update interleaves the teacher buffer's minibatches with the
// student's. The teacher policy and its buffer are in teacher_buffer.h (every teacher-guided learner
// uses them); the update itself is PpoTrainer's (trainer.h).
#pragma once

#include <vector>

#include "core/random.h"

namespace offroad::rl {

enum class MinibatchSource { student, teacher };

/// The order of one TADPO epoch's minibatches: while student minibatches remain, the next one is a
/// teacher minibatch with probability p (one uniform draw from `rng` each) as long as teacher
/// minibatches remain, otherwise a student one; the epoch ends when the student minibatches are
/// used up (teacher minibatches left over are not used in that epoch).
std::vector<MinibatchSource> tadpo_schedule(int student_minibatches, int teacher_minibatches, double p, Rng& rng);

}  // namespace offroad::rl
