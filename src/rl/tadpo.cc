#include "rl/tadpo.h"

#include "offroad/error.h"

namespace offroad::rl {

std::vector<MinibatchSource> tadpo_schedule(int student_minibatches, int teacher_minibatches, double p, Rng& rng) {
  if (!(p >= 0.0 && p <= 1.0)) throw InputError("tadpo: teacher probability p = " + std::to_string(p) + " must be in [0, 1]");
  std::vector<MinibatchSource> order;
  int students = student_minibatches, teachers = teacher_minibatches;
  while (students > 0) {
    if (teachers > 0 && rng.uniform() < p) {
      order.push_back(MinibatchSource::teacher);
      --teachers;
    } else {
      order.push_back(MinibatchSource::student);
      --students;
    }
  }
  return order;
}

}  // namespace offroad::rl
