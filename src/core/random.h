// The one random-number policy: every stream is an Rng seeded from the run config or the scenario
// through derive_seed(), so the same seed gives the same result on any machine and any thread count.
// The generator (xoshiro256**) and the distributions are our own, because std:: distributions differ
// between standard libraries.
#pragma once

#include <cmath>
#include <cstdint>
#include <string_view>
#include <initializer_list>

namespace offroad {

/// SplitMix64 step: a good 64-bit mixer, used to expand and derive seeds.
inline uint64_t splitmix64(uint64_t& state) {
  uint64_t z = (state += 0x9e3779b97f4a7c15ULL);
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}

/// A child seed from a parent seed and stream identifiers (e.g. derive_seed(run_seed, route, repeat)).
inline uint64_t derive_seed(uint64_t seed, std::initializer_list<uint64_t> stream) {
  uint64_t state = seed;
  uint64_t out = splitmix64(state);
  for (uint64_t s : stream) {
    state ^= s + 0x632be59bd9b4e019ULL + (out << 6) + (out >> 2);
    out = splitmix64(state);
  }
  return out;
}

/// Hash of a string, for deriving seeds from names (FNV-1a).
inline uint64_t hash_name(const char* s) {
  uint64_t h = 1469598103934665603ULL;
  for (; *s; ++s) h = (h ^ static_cast<unsigned char>(*s)) * 1099511628211ULL;
  return h;
}

/// FNV-1a of any bytes (a file's, for recording which build of it a run used).
inline uint64_t hash_bytes(std::string_view bytes) {
  uint64_t h = 1469598103934665603ULL;
  for (char c : bytes) h = (h ^ static_cast<unsigned char>(c)) * 1099511628211ULL;
  return h;
}

/// An Rng's exact state (the generator's words and the normal() spare), to save and restore a
/// stream mid-way (a training run's resume state).
struct RngState {
  uint64_t words[4] = {0, 0, 0, 0};
  double spare = 0.0;
  bool has_spare = false;
};

class Rng {
 public:
  explicit Rng(uint64_t seed = 0) { reseed(seed); }
  void reseed(uint64_t seed) {
    uint64_t sm = seed;
    for (auto& w : s_) w = splitmix64(sm);
    has_spare_ = false;
  }
  uint64_t next_u64() {
    const uint64_t result = rotl(s_[1] * 5, 7) * 9;
    const uint64_t t = s_[1] << 17;
    s_[2] ^= s_[0];
    s_[3] ^= s_[1];
    s_[1] ^= s_[2];
    s_[0] ^= s_[3];
    s_[2] ^= t;
    s_[3] = rotl(s_[3], 45);
    return result;
  }
  /// Uniform in [0, 1).
  double uniform() { return static_cast<double>(next_u64() >> 11) * 0x1.0p-53; }
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
  /// Uniform integer in [0, n).
  uint64_t below(uint64_t n) { return n == 0 ? 0 : next_u64() % n; }
  /// Standard normal (Marsaglia polar method).
  double normal() {
    if (has_spare_) {
      has_spare_ = false;
      return spare_;
    }
    double u, v, s;
    do {
      u = 2.0 * uniform() - 1.0;
      v = 2.0 * uniform() - 1.0;
      s = u * u + v * v;
    } while (s >= 1.0 || s == 0.0);
    const double m = std::sqrt(-2.0 * std::log(s) / s);
    spare_ = v * m;
    has_spare_ = true;
    return u * m;
  }
  double normal(double mean, double stddev) { return mean + stddev * normal(); }

  /// The exact state: an Rng given it with set_state() continues with the same draws.
  RngState state() const {
    RngState out;
    for (int k = 0; k < 4; ++k) out.words[k] = s_[k];
    out.spare = spare_;
    out.has_spare = has_spare_;
    return out;
  }
  void set_state(const RngState& state) {
    for (int k = 0; k < 4; ++k) s_[k] = state.words[k];
    spare_ = state.spare;
    has_spare_ = state.has_spare;
  }

 private:
  static uint64_t rotl(uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }
  uint64_t s_[4];
  double spare_ = 0.0;
  bool has_spare_ = false;
};

}  // namespace offroad
