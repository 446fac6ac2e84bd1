#include "cli/numeric_options.h"

#include <charconv>
#include <cmath>
#include <sstream>
#include <type_traits>

#include "offroad/error.h"

namespace offroad::cli {

namespace {
template <class T>
[[noreturn]] void out_of_range(const std::string& flag, const std::string& text, const char* what, T lo, T hi) {
  std::ostringstream os;
  os << flag << " " << (text.empty() ? "\"\"" : text) << ": expected " << what << " in [" << lo << ", " << hi << "]";
  throw InputError(os.str());
}

template <class T>
T parse_decimal(const std::string& flag, const std::string& text, T lo, T hi) {
  T value{};
  const char* end = text.data() + text.size();
  const auto [ptr, ec] = std::from_chars(text.data(), end, value);
  // from_chars refuses '-' for unsigned types and reports overflow, so "-1" and 2^64 cannot wrap
  if (ec != std::errc() || ptr != end || value < lo || value > hi) out_of_range(flag, text, "an integer", lo, hi);
  return value;
}

std::string range_help(const std::string& description, const std::string& range) {
  return description + (description.empty() ? "" : "; ") + range;
}
}  // namespace

long long parse_integer(const std::string& flag, const std::string& text, long long lo, long long hi) {
  return parse_decimal<long long>(flag, text, lo, hi);
}

uint64_t parse_seed(const std::string& flag, const std::string& text) {
  return parse_decimal<uint64_t>(flag, text, 0, kMaxSeed);
}

double parse_real(const std::string& flag, const std::string& text, double lo, double hi) {
  double value = 0;
  const char* end = text.data() + text.size();
  const auto [ptr, ec] = std::from_chars(text.data(), end, value);
  if (ec != std::errc() || ptr != end || !std::isfinite(value) || value < lo || value > hi)
    out_of_range(flag, text, "a finite number", lo, hi);
  return value;
}

template <class T>
CLI::Option* add_integer_option(CLI::App* cmd, const std::string& flag, T& target, T lo, T hi,
                                const std::string& description) {
  std::ostringstream range;
  range << "an integer in [" << lo << ", " << hi << "]";
  return cmd
      ->add_option_function<std::string>(
          flag, [&target, flag, lo, hi](const std::string& text) { target = parse_decimal<T>(flag, text, lo, hi); },
          range_help(description, range.str()))
      ->type_name(std::is_signed_v<T> ? "INT" : "UINT")
      ->default_str(std::to_string(target));
}

template CLI::Option* add_integer_option<int>(CLI::App*, const std::string&, int&, int, int, const std::string&);
template CLI::Option* add_integer_option<long long>(CLI::App*, const std::string&, long long&, long long, long long,
                                                   const std::string&);
template CLI::Option* add_integer_option<uint64_t>(CLI::App*, const std::string&, uint64_t&, uint64_t, uint64_t,
                                                   const std::string&);

CLI::Option* add_real_option(CLI::App* cmd, const std::string& flag, double& target, double lo, double hi,
                             const std::string& description) {
  std::ostringstream range, fallback;
  range << "a number in [" << lo << ", " << hi << "]";
  fallback << target;
  return cmd
      ->add_option_function<std::string>(
          flag, [&target, flag, lo, hi](const std::string& text) { target = parse_real(flag, text, lo, hi); },
          range_help(description, range.str()))
      ->type_name("FLOAT")
      ->default_str(fallback.str());
}

CLI::Option* add_seed_option(CLI::App* cmd, const std::string& flag, uint64_t& target, const std::string& description) {
  return add_integer_option<uint64_t>(cmd, flag, target, 0, kMaxSeed, description);
}

void check_seed_span(const std::string& flag, uint64_t seed, long long count, const std::string& count_flag) {
  if (count > 1 && seed > kMaxSeed - static_cast<uint64_t>(count - 1))
    throw InputError(flag + " " + std::to_string(seed) + " with " + count_flag + " " + std::to_string(count) +
                     ": the last seed, " + flag + " + " + count_flag + " - 1, must be at most " +
                     std::to_string(kMaxSeed));
}

}  // namespace offroad::cli
