#include <gtest/gtest.h>

#include <unistd.h>

#include <cstring>
#include <filesystem>

#include "core/paths.h"
#include "gradient_check.h"
#include "nn/checkpoint.h"
#include "nn/distributions.h"
#include "nn/optim.h"
#include "offroad/error.h"

namespace offroad::nn {
namespace {

namespace fs = std::filesystem;
using testing::random_matrix;

fs::path tmp_file(const std::string& name) {
  const fs::path dir = fs::path(OFFROAD_TEST_TMP) / "learning";
  fs::create_directories(dir);
  return dir / name;
}

std::string message_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  }
  ADD_FAILURE() << "expected an InputError";
  return "";
}

void expect_contains(const std::string& text, const std::string& part) {
  EXPECT_NE(text.find(part), std::string::npos) << "\"" << text << "\" should mention \"" << part << "\"";
}

// A small student-like policy: a CNN encoder, an MLP head, a log-std and an observation normaliser.
struct Policy {
  Sequential encoder, head;
  DiagonalGaussian dist{2};
  RunningNormalizer normalizer{4};
  explicit Policy(uint64_t seed) {
    Rng rng(seed);
    CnnEncoderConfig config;
    config.height = config.width = 24;
    config.convs = {{4, 4, 2}, {8, 3, 2}};
    config.features = 16;
    encoder = make_cnn_encoder(config, rng);
    head = make_mlp(16 + 4, {32}, 2, Activation::kElu, rng, 0.01);
    dist.log_std().value << -0.5f, 0.25f;
  }
  Matrix act(const Matrix& image, const Matrix& proprio) const {
    Matrix x(20, image.cols());
    x << encoder.forward(image), normalizer.normalize(proprio);
    return head.forward(x);
  }
  CheckpointWriter writer() const {
    TrainingMetadata meta;
    meta.method = "tadpo";
    meta.seed = 17;
    meta.steps = 123456;
    meta.extra = {{"clip", 0.2}};
    CheckpointWriter w(meta);
    w.add_module("encoder", encoder);
    w.add_module("head", head);
    w.add_module("dist", dist);
    w.add_normalizer("proprio", normalizer);
    return w;
  }
  void load(const CheckpointReader& r) {
    r.load_module("encoder", encoder);
    r.load_module("head", head);
    r.load_module("dist", dist);
    r.load_normalizer("proprio", normalizer);
  }
};

TEST(Checkpoint, RoundTripGivesBitIdenticalOutputs) {
  Policy trained(1);
  Rng rng(2);
  trained.normalizer.update(random_matrix(4, 50, rng, 3.0));
  const fs::path file = tmp_file("round_trip.ckpt");
  trained.writer().save(file);
  EXPECT_FALSE(fs::exists(file.string() + ".tmp." + std::to_string(::getpid())));

  Policy loaded(99);  // different initial weights, default normaliser
  const Matrix image = random_matrix(trained.encoder.input_size(), 3, rng);
  const Matrix proprio = random_matrix(4, 3, rng, 3.0);
  ASSERT_FALSE(loaded.act(image, proprio) == trained.act(image, proprio));
  const CheckpointReader reader(file);
  loaded.load(reader);
  const Matrix a = trained.act(image, proprio), b = loaded.act(image, proprio);
  EXPECT_EQ(std::memcmp(a.data(), b.data(), a.size() * sizeof(float)), 0);
  EXPECT_TRUE(loaded.dist.log_std().value == trained.dist.log_std().value);
  EXPECT_TRUE(loaded.normalizer.mean() == trained.normalizer.mean());
  EXPECT_TRUE(loaded.normalizer.variance() == trained.normalizer.variance());
  EXPECT_EQ(loaded.normalizer.count(), 50.0);

  const TrainingMetadata& meta = reader.metadata();
  EXPECT_EQ(meta.method, "tadpo");
  EXPECT_EQ(meta.seed, 17u);
  EXPECT_EQ(meta.steps, 123456);
  EXPECT_FALSE(meta.git_revision.empty());
  EXPECT_EQ(meta.date.size(), 20u);  // YYYY-MM-DDTHH:MM:SSZ
  EXPECT_EQ(meta.extra.at("clip"), 0.2);
  EXPECT_EQ(reader.module_names(), (std::vector<std::string>{"dist", "encoder", "head"}));

  // the architecture alone is enough to rebuild and load a network
  std::unique_ptr<Layer> rebuilt =
      layer_from_description(JsonField(reader.architecture("head"), file.string(), "modules.head.architecture"));
  reader.load_module("head", *rebuilt);
  Matrix x = random_matrix(20, 2, rng);
  EXPECT_TRUE(rebuilt->forward(x) == trained.head.forward(x));
}

TEST(Checkpoint, FileStaysSmall) {
  const Policy p(1);
  const long floats = p.encoder.parameter_count() + p.head.parameter_count() + p.dist.parameter_count();
  const size_t bytes = p.writer().serialize().size();
  EXPECT_GE(bytes, size_t(floats) * 4);
  EXPECT_LT(bytes, size_t(floats) * 4 + 8192);  // header overhead only
}

TEST(Checkpoint, ShapeMismatchNamesTheTensorAndBothShapes) {
  Rng rng(1);
  const fs::path file = tmp_file("shape.ckpt");
  TrainingMetadata meta;
  meta.method = "ppo";
  CheckpointWriter w(meta);
  w.add_module("critic", make_mlp(4, {8}, 1, Activation::kRelu, rng));
  w.save(file);
  Sequential wider = make_mlp(4, {16}, 1, Activation::kRelu, rng);
  const std::string msg = message_of([&] { CheckpointReader(file).load_module("critic", wider); });
  expect_contains(msg, file.string());
  expect_contains(msg, "\"critic\"");
  expect_contains(msg, "\"0.weight\" is 8x4 in the file but 16x4 in the network");
  expect_contains(msg, "\"2.weight\" is 1x8 in the file but 1x16 in the network");

  Sequential deeper = make_mlp(4, {8, 8}, 1, Activation::kRelu, rng);
  const std::string missing = message_of([&] { CheckpointReader(file).load_module("critic", deeper); });
  expect_contains(missing, "\"4.weight\" (1x8) is missing from the file");

  // same tensors, different activation: the outputs would differ, so this is refused too
  Sequential tanh_net = make_mlp(4, {8}, 1, Activation::kTanh, rng);
  const std::string arch = message_of([&] { CheckpointReader(file).load_module("critic", tanh_net); });
  expect_contains(arch, "architecture differs at /layers/1/type");
  expect_contains(arch, "\"relu\"");

  const std::string absent = message_of([&] { CheckpointReader(file).load_module("actor", wider); });
  expect_contains(absent, "no module \"actor\" (the file has: critic)");
}

TEST(Checkpoint, WrongVersionIsRefused) {
  std::string bytes = Policy(1).writer().serialize();
  const std::string key = "\"format_version\":1";
  const size_t at = bytes.find(key);
  ASSERT_NE(at, std::string::npos);
  bytes[at + key.size() - 1] = '2';
  const std::string msg = message_of([&] { CheckpointReader(bytes, "old.ckpt"); });
  expect_contains(msg, "old.ckpt");
  expect_contains(msg, "format version 2 is not supported (this build reads 1)");
}

TEST(Checkpoint, TruncatedFilesAreInputErrors) {
  const std::string bytes = Policy(1).writer().serialize();
  const fs::path file = tmp_file("truncated.ckpt");
  write_file_atomic(file, bytes.substr(0, bytes.size() - 3));
  expect_contains(message_of([&] { CheckpointReader r(file); }), "truncated");
  expect_contains(message_of([&] { CheckpointReader r(file); }), file.string());
  // every cut, through the magic, the header and the parameters
  int errors = 0;
  for (size_t n = 0; n < bytes.size(); n += (n < 4096 ? 1 : 97)) {
    try {
      CheckpointReader(bytes.substr(0, n), "cut.ckpt");
    } catch (const InputError&) {
      ++errors;
      continue;
    }
    ADD_FAILURE() << "a file cut at " << n << " of " << bytes.size() << " bytes was accepted";
  }
  EXPECT_GT(errors, 4000);
  expect_contains(message_of([&] { CheckpointReader r(tmp_file("does_not_exist.ckpt")); }), "cannot open");
  expect_contains(message_of([&] { CheckpointReader("just some text, not a checkpoint", "text.ckpt"); }), "bad magic");
}

TEST(Checkpoint, CorruptedFilesAreInputErrorsNeverCrashes) {
  const std::string bytes = Policy(1).writer().serialize();
  std::string flipped = bytes;
  flipped[bytes.size() - 10] ^= 0x40;
  expect_contains(message_of([&] { CheckpointReader(flipped, "bad.ckpt"); }), "corrupted");
  // any single damaged header byte either still parses to a consistent file or is an InputError
  uint64_t header_bytes = 0;
  for (int i = 0; i < 8; ++i) header_bytes |= uint64_t(static_cast<unsigned char>(bytes[8 + i])) << (8 * i);
  const size_t header_end = 16 + header_bytes;
  for (size_t i = 8; i < std::min(header_end, size_t(3000)); i += 3) {
    std::string damaged = bytes;
    damaged[i] = static_cast<char>(damaged[i] ^ 0x5a);
    try {
      CheckpointReader reader(damaged, "damaged.ckpt");
      Policy p(1);
      p.load(reader);
    } catch (const InputError&) {
    } catch (const std::exception& e) {
      ADD_FAILURE() << "byte " << i << ": " << typeid(e).name() << ": " << e.what();
    }
  }
}

}  // namespace
}  // namespace offroad::nn
