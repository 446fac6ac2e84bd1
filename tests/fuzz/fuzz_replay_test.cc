// The fuzz targets (fuzz/*_fuzz.cc) under gcc, without libFuzzer: each runs over its committed corpus
// (fuzz/corpus/<target>/) and then over deterministic random mutations of it, so every ctest run
// re-checks the inputs that once found bugs and a few thousand neighbours of the valid files. The
// long coverage-guided runs are scripts/fuzz.sh; this is their regression net.
//
// The target bodies are included rather than linked: tests/CMakeLists.txt builds test_fuzz from
// tests/fuzz/*_test.cc alone, and each body lives in its own namespace, so one binary holds them all.
#include <gtest/gtest-spi.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <exception>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string>
#include <typeinfo>
#include <vector>

#include "core/random.h"

#include "../../fuzz/checkpoint_fuzz.cc"
#include "../../fuzz/controller_config_fuzz.cc"
#include "../../fuzz/episode_records_fuzz.cc"
#include "../../fuzz/suite_fuzz.cc"
#include "../../fuzz/terrain_preset_fuzz.cc"

namespace offroad::fuzz {
namespace {

namespace fs = std::filesystem;

using Target = int (*)(const uint8_t*, size_t);

fs::path corpus_dir(const std::string& target) {
  // the source tree's absolute path (tests/CMakeLists.txt), so this works from any working directory
  // and under a compiler launcher that makes __FILE__ relative (ccache's base_dir)
  return fs::path(OFFROAD_SOURCE_DIR) / "fuzz" / "corpus" / target;
}

std::vector<std::string> load_corpus(const std::string& target) {
  std::vector<fs::path> files;
  for (const auto& entry : fs::directory_iterator(corpus_dir(target)))
    if (entry.is_regular_file()) files.push_back(entry.path());
  std::sort(files.begin(), files.end());  // directory order varies; the mutations must not
  std::vector<std::string> corpus;
  for (const fs::path& f : files) {
    std::ifstream in(f, std::ios::binary);
    std::ostringstream ss;
    ss << in.rdbuf();
    corpus.push_back(ss.str());
  }
  return corpus;
}

// Tokens that reach the readers' edge cases: numeric limits, wrong types, empty containers.
const char* const kTokens[] = {"0", "-1", "1e999", "-1e999", "1e-400", "-0", "0.5", "4096", "65536", "2147483648",
                               "9223372036854775807", "9223372036854775808", "18446744073709551615",
                               "18446744073709551616", "-9223372036854775809", "1e308", "null", "true", "false", "[]",
                               "{}", "\"\"", "\"x\"", "[0]", "[1, 0]", "{\"a\": 1}", "\"\\u0000\""};

// One to four random edits: bit flips, byte swaps, deletions, duplications, splices from another
// corpus entry, and the JSON tokens above written over a number or inserted anywhere.
std::string mutate(const std::vector<std::string>& corpus, Rng& rng) {
  std::string s = corpus[rng.below(corpus.size())];
  const int edits = 1 + static_cast<int>(rng.below(4));
  for (int e = 0; e < edits; ++e) {
    const size_t pos = s.empty() ? 0 : rng.below(s.size());
    switch (rng.below(7)) {
      case 0:
        if (!s.empty()) s[pos] = static_cast<char>(s[pos] ^ (1 << rng.below(8)));
        break;
      case 1:
        if (!s.empty()) s[pos] = "{}[]\",:.-+eE0123456789 \n\\"[rng.below(25)];
        break;
      case 2:
        s.erase(pos, 1 + rng.below(std::min<size_t>(s.size() - pos + 1, 64)));
        break;
      case 3: {
        const size_t len = 1 + rng.below(64);
        s.insert(pos, s.substr(rng.below(s.size() + 1), len));
        break;
      }
      case 4: {
        const std::string& other = corpus[rng.below(corpus.size())];
        const size_t from = rng.below(other.size() + 1);
        s = s.substr(0, pos) + other.substr(from, 1 + rng.below(256));
        break;
      }
      case 5: {
        // overwrite the number that starts at or after pos
        const size_t start = s.find_first_of("-0123456789", pos);
        if (start == std::string::npos) break;
        const size_t end = s.find_first_not_of("-+.eE0123456789", start);
        s.replace(start, (end == std::string::npos ? s.size() : end) - start, kTokens[rng.below(std::size(kTokens))]);
        break;
      }
      default:
        s.insert(pos, kTokens[rng.below(std::size(kTokens))]);
        break;
    }
  }
  return s;
}

// Runs `target` on one input; a failure names the input so it can be added to the corpus.
void run(Target target, const std::string& name, const std::string& input, const std::string& label) {
  try {
    target(reinterpret_cast<const uint8_t*>(input.data()), input.size());
  } catch (const std::exception& e) {
    ADD_FAILURE() << name << " " << label << " escaped with " << typeid(e).name() << ": " << e.what()
                  << "\ninput (" << input.size() << " bytes):\n"
                  << input.substr(0, 2000);
  }
}

void replay(Target target, const std::string& name, int mutations) {
  const std::vector<std::string> corpus = load_corpus(name);
  ASSERT_FALSE(corpus.empty()) << "no corpus in " << corpus_dir(name);
  for (size_t i = 0; i < corpus.size(); ++i) run(target, name, corpus[i], "corpus entry " + std::to_string(i));
  Rng rng(derive_seed(hash_name(name.c_str()), {hash_name("replay")}));
  for (int i = 0; i < mutations && !testing::Test::HasFailure(); ++i)
    run(target, name, mutate(corpus, rng), "mutation " + std::to_string(i));
}

TEST(FuzzReplay, Suite) { replay(suite::fuzz_one, "suite", 3000); }
TEST(FuzzReplay, TerrainPreset) { replay(terrain_preset::fuzz_one, "terrain_preset", 3000); }
TEST(FuzzReplay, ControllerConfig) { replay(controller_config::fuzz_one, "controller_config", 3000); }
TEST(FuzzReplay, Checkpoint) { replay(checkpoint::fuzz_one, "checkpoint", 3000); }
TEST(FuzzReplay, EpisodeRecords) { replay(episode_records::fuzz_one, "episode_records", 3000); }

// Inputs too big for the libFuzzer runs (-max_len 8192): JSON nested 100,000 levels deep, which
// any recursive walk of the parsed value (dump, copy, diff) turns into a stack overflow.
TEST(FuzzReplay, DeepNestingIsAnInputError) {
  const std::string arrays = std::string(100000, '[') + std::string(100000, ']');
  std::string objects;
  for (int i = 0; i < 100000; ++i) objects += "{\"a\":";
  objects += "0" + std::string(100000, '}');
  for (const std::string& deep : {arrays, objects}) {
    run(suite::fuzz_one, "suite", deep, "deep nesting");
    run(terrain_preset::fuzz_one, "terrain_preset", deep, "deep nesting");
    run(controller_config::fuzz_one, "controller_config", deep, "deep nesting");
    run(episode_records::fuzz_one, "episode_records", deep, "deep nesting");
    // as the "extra" metadata of an assembled checkpoint header
    const std::string header = "\x03{\"format\":\"offroad-nn-checkpoint\",\"format_version\":1,\"blob\":{\"floats\":0,"
                               "\"fnv1a64\":\"\"},\"metadata\":{\"method\":\"x\",\"seed\":0,\"steps\":0,"
                               "\"git_revision\":\"\",\"date\":\"\",\"extra\":" + deep + "},\"modules\":{},\"normalizers\":{}}";
    run(checkpoint::fuzz_one, "checkpoint", header, "deep nesting");
  }
}

// The valid seeds must stay valid (a seed that no longer parses only exercises the first check).
TEST(FuzzCorpus, ValidSeedsParse) {
  for (const char* file : {"hybrid_first_route.json", "flat_two_routes.json", "params_override.json"}) {
    std::ifstream in(corpus_dir("suite") / file);
    std::ostringstream text;
    text << in.rdbuf();
    EXPECT_NO_THROW(parse_suite(text.str(), file)) << file;
  }
  for (const char* file : {"mlp_policy.raw", "conv_encoder.raw"}) {
    std::ifstream in(corpus_dir("checkpoint") / file, std::ios::binary);
    std::ostringstream bytes;
    bytes << in.rdbuf();
    const nn::CheckpointReader reader(bytes.str().substr(1), file);
    for (const std::string& name : reader.module_names()) {
      const auto layer = nn::layer_from_description(JsonField(reader.architecture(name), file, name));
      EXPECT_NO_THROW(reader.load_module(name, *layer)) << file << " " << name;
    }
    EXPECT_EQ(reader.normalizer_names().size(), 1u);
  }
}

// The replay must be able to fail: an input that the reader rejects with something other than an
// InputError is reported (here a target that lets a std::out_of_range through).
int lets_out_of_range_through(const uint8_t*, size_t) { throw std::out_of_range("not an InputError"); }

TEST(FuzzReplay, ReportsAnEscapingException) {
  EXPECT_NONFATAL_FAILURE(run(lets_out_of_range_through, "probe", "{}", "probe"), "not an InputError");
}

}  // namespace
}  // namespace offroad::fuzz
