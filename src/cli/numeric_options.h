// Numeric command-line options checked against a documented range. CLI11's own conversions take
// "-1" for an unsigned (wrapping it), "1e23" for an integer and "nan" for a real, so every numeric
// flag goes through these instead: the value must be written as a plain decimal (integers) or a
// finite number (reals) within [lo, hi], else one InputError names the flag, the value and the range.
#pragma once

#include <cstdint>
#include <limits>
#include <string>

#include <CLI/CLI.hpp>

namespace offroad::cli {

inline constexpr uint64_t kMaxSeed = std::numeric_limits<uint64_t>::max();

/// `text` as a decimal integer in [lo, hi] (a leading '-' only for negative values; no sign, spaces,
/// exponent or fraction).
long long parse_integer(const std::string& flag, const std::string& text, long long lo, long long hi);
/// `text` as a decimal integer in [0, 2^64-1].
uint64_t parse_seed(const std::string& flag, const std::string& text);
/// `text` as a finite real number in [lo, hi].
double parse_real(const std::string& flag, const std::string& text, double lo, double hi);

/// Adds `flag`, storing into `target` (int, long long or uint64_t) a value in [lo, hi]. The help
/// shows the range after `description` and the current value of `target` as the default.
template <class T>
CLI::Option* add_integer_option(CLI::App* cmd, const std::string& flag, T& target, T lo, T hi,
                                const std::string& description);
/// The same for a finite real in [lo, hi].
CLI::Option* add_real_option(CLI::App* cmd, const std::string& flag, double& target, double lo, double hi,
                             const std::string& description);
/// Adds `flag` as a seed (an integer in [0, 2^64-1]).
CLI::Option* add_seed_option(CLI::App* cmd, const std::string& flag, uint64_t& target, const std::string& description);

/// Throws InputError unless seeds `seed` .. `seed + count - 1` (one per repeat) all fit in 64 bits.
void check_seed_span(const std::string& flag, uint64_t seed, long long count, const std::string& count_flag);

}  // namespace offroad::cli
