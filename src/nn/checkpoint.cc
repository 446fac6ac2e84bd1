#include "nn/checkpoint.h"

#include <bit>
#include <cstring>
#include <ctime>
#include <set>

#include "core/json_reader.h"
#include "core/paths.h"
#include "offroad/error.h"

#ifndef OFFROAD_GIT_REVISION
#define OFFROAD_GIT_REVISION "unknown"
#endif

namespace offroad::nn {

namespace {

constexpr char kMagic[8] = {'O', 'F', 'R', 'D', 'N', 'N', 'C', 'K'};
constexpr const char* kFormatName = "offroad-nn-checkpoint";
constexpr size_t kPreambleBytes = 16;  // magic + header length

uint64_t fnv1a64(const unsigned char* data, size_t n) {
  uint64_t h = 1469598103934665603ULL;
  for (size_t i = 0; i < n; ++i) h = (h ^ data[i]) * 1099511628211ULL;
  return h;
}

std::string hex64(uint64_t v) {
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(v));
  return buf;
}

void put_u64(std::string& out, uint64_t v) {
  for (int i = 0; i < 8; ++i) out.push_back(static_cast<char>((v >> (8 * i)) & 0xff));
}

uint64_t get_u64(const unsigned char* p) {
  uint64_t v = 0;
  for (int i = 0; i < 8; ++i) v |= static_cast<uint64_t>(p[i]) << (8 * i);
  return v;
}

std::string shape_text(long long rows, long long cols) { return std::to_string(rows) + "x" + std::to_string(cols); }

// The first place where two architecture descriptions differ, as "<path>: file has X, network has Y".
std::string first_difference(const nlohmann::json& file, const nlohmann::json& network) {
  const nlohmann::json patch = nlohmann::json::diff(file, network);
  if (patch.empty()) return "";
  const nlohmann::json& op = patch.front();
  const std::string path = op.value("path", std::string("/"));
  const nlohmann::json::json_pointer pointer(path);
  const std::string in_file = file.contains(pointer) ? file.at(pointer).dump() : "nothing";
  const std::string in_network = network.contains(pointer) ? network.at(pointer).dump() : "nothing";
  return "architecture differs at " + path + ": file has " + in_file + ", network has " + in_network;
}

}  // namespace

std::string default_git_revision() { return OFFROAD_GIT_REVISION; }

std::string utc_timestamp() {
  const std::time_t now = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&now, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

// ---- writer ----------------------------------------------------------------------------------

CheckpointWriter::CheckpointWriter(TrainingMetadata metadata) : metadata_(std::move(metadata)) {
  if (metadata_.git_revision.empty()) metadata_.git_revision = default_git_revision();
  if (metadata_.date.empty()) metadata_.date = utc_timestamp();
  OFFROAD_CHECK(metadata_.extra.is_object(), "metadata.extra must be a JSON object");
}

void CheckpointWriter::add_module(const std::string& name, const Module& module) {
  OFFROAD_CHECK(!modules_.contains(name), "module " + name + " added twice");
  nlohmann::json tensors = nlohmann::json::array();
  for (const ConstNamedParameter& p : module.parameters()) {
    const Matrix& v = p.parameter->value;
    tensors.push_back({{"name", p.name}, {"shape", {v.rows(), v.cols()}}, {"offset", blob_.size()}});
    blob_.insert(blob_.end(), v.data(), v.data() + v.size());
  }
  modules_[name] = {{"architecture", module.describe()}, {"tensors", tensors}};
}

void CheckpointWriter::add_normalizer(const std::string& name, const RunningNormalizer& normalizer) {
  OFFROAD_CHECK(!normalizers_.contains(name), "normaliser " + name + " added twice");
  normalizers_[name] = normalizer.to_json();
}

std::string CheckpointWriter::serialize() const {
  std::string blob;
  blob.reserve(blob_.size() * 4);
  for (float f : blob_) {
    const uint32_t bits = std::bit_cast<uint32_t>(f);
    for (int i = 0; i < 4; ++i) blob.push_back(static_cast<char>((bits >> (8 * i)) & 0xff));
  }
  const nlohmann::json header = {
      {"format", kFormatName},
      {"format_version", kCheckpointFormatVersion},
      {"metadata",
       {{"method", metadata_.method},
        {"seed", metadata_.seed},
        {"steps", metadata_.steps},
        {"git_revision", metadata_.git_revision},
        {"date", metadata_.date},
        {"extra", metadata_.extra}}},
      {"modules", modules_},
      {"normalizers", normalizers_},
      {"blob",
       {{"floats", blob_.size()},
        {"fnv1a64", hex64(fnv1a64(reinterpret_cast<const unsigned char*>(blob.data()), blob.size()))}}}};
  const std::string text = header.dump();
  std::string out(kMagic, sizeof kMagic);
  put_u64(out, text.size());
  out += text;
  out += blob;
  return out;
}

void CheckpointWriter::save(const std::filesystem::path& file) const { write_file_atomic(file, serialize()); }

// ---- reader ----------------------------------------------------------------------------------

CheckpointReader::CheckpointReader(const std::filesystem::path& file) : name_(file.string()) {
  parse(read_file(file));
}

CheckpointReader::CheckpointReader(std::string bytes, std::string name) : name_(std::move(name)) { parse(bytes); }

void CheckpointReader::fail(const std::string& message) const { throw InputError(name_ + ": " + message); }

void CheckpointReader::parse(const std::string& bytes) {
  const auto* data = reinterpret_cast<const unsigned char*>(bytes.data());
  if (bytes.size() < kPreambleBytes)
    fail("truncated or not a network checkpoint (" + std::to_string(bytes.size()) + " bytes)");
  if (std::memcmp(data, kMagic, sizeof kMagic) != 0) fail("not a network checkpoint (bad magic bytes)");
  const uint64_t header_bytes = get_u64(data + 8);
  if (header_bytes > bytes.size() - kPreambleBytes)
    fail("truncated: the header needs " + std::to_string(header_bytes) + " bytes but only " +
         std::to_string(bytes.size() - kPreambleBytes) + " follow");

  const JsonDocument doc = JsonDocument::parse(bytes.substr(kPreambleBytes, header_bytes), name_);
  const JsonField root = doc.root();
  if (!root.is_object()) root.fail("the checkpoint header must be a JSON object");
  if (root["format"].string() != kFormatName) root["format"].fail("expected \"" + std::string(kFormatName) + "\"");
  const long long version = root["format_version"].integer();
  if (version != kCheckpointFormatVersion)
    root["format_version"].fail("format version " + std::to_string(version) + " is not supported (this build reads " +
                                std::to_string(kCheckpointFormatVersion) + ")");

  // blob: exact size and checksum
  const JsonField blob_field = root["blob"];
  const long long floats = blob_field["floats"].integer(0, (1LL << 40));
  const size_t blob_offset = kPreambleBytes + header_bytes;
  const size_t have = bytes.size() - blob_offset;
  if (have < static_cast<size_t>(floats) * 4)
    fail("truncated: the parameters need " + std::to_string(floats * 4) + " bytes but only " + std::to_string(have) +
         " follow the header");
  if (have > static_cast<size_t>(floats) * 4)
    fail(std::to_string(have - floats * 4) + " unexpected bytes after the parameters");
  const std::string checksum = hex64(fnv1a64(data + blob_offset, have));
  if (blob_field["fnv1a64"].string() != checksum)
    fail("corrupted: the parameter checksum is " + checksum + ", the header says " + blob_field["fnv1a64"].string());
  blob_.resize(floats);
  for (long long i = 0; i < floats; ++i) {
    const unsigned char* p = data + blob_offset + 4 * i;
    const uint32_t bits = uint32_t(p[0]) | uint32_t(p[1]) << 8 | uint32_t(p[2]) << 16 | uint32_t(p[3]) << 24;
    blob_[i] = std::bit_cast<float>(bits);
  }

  const JsonField meta = root["metadata"];
  metadata_.method = meta["method"].string();
  metadata_.seed = meta["seed"].unsigned_integer();
  metadata_.steps = meta["steps"].integer(0);
  metadata_.git_revision = meta["git_revision"].string();
  metadata_.date = meta["date"].string();
  if (!meta["extra"].is_object()) meta["extra"].fail("expected an object");
  metadata_.extra = meta["extra"].raw();

  const JsonField modules = root["modules"];
  if (!modules.is_object()) modules.fail("expected an object");
  for (const auto& item : modules.raw().items()) {
    const JsonField m = modules[item.key()];
    ModuleEntry entry;
    entry.architecture = m["architecture"].raw();
    const JsonField tensors = m["tensors"];
    std::set<std::string> seen;
    for (size_t i = 0; i < tensors.size(); ++i) {
      const JsonField t = tensors.at(i);
      const std::string name = t["name"].string();
      if (!seen.insert(name).second) t["name"].fail("tensor \"" + name + "\" appears twice");
      const JsonField shape = t["shape"];
      if (shape.size() != 2) shape.fail("expected [rows, cols]");
      const TensorEntry e{shape.at(0).integer(0, 1 << 30), shape.at(1).integer(0, 1 << 30),
                          t["offset"].integer(0, floats)};
      if (e.rows * e.cols > floats - e.offset)
        t.fail("tensor \"" + name + "\" (" + shape_text(e.rows, e.cols) + " at offset " + std::to_string(e.offset) +
               ") runs past the " + std::to_string(floats) + " stored values");
      entry.tensors.emplace_back(name, e);
    }
    modules_[item.key()] = std::move(entry);
  }
  const JsonField normalizers = root["normalizers"];
  if (!normalizers.is_object()) normalizers.fail("expected an object");
  for (const auto& item : normalizers.raw().items()) normalizers_[item.key()] = item.value();
  header_ = doc.json();
}

std::vector<std::string> CheckpointReader::module_names() const {
  std::vector<std::string> out;
  for (const auto& [name, entry] : modules_) out.push_back(name);
  return out;
}

std::vector<std::string> CheckpointReader::normalizer_names() const {
  std::vector<std::string> out;
  for (const auto& [name, entry] : normalizers_) out.push_back(name);
  return out;
}

bool CheckpointReader::has_module(const std::string& name) const { return modules_.contains(name); }

const CheckpointReader::ModuleEntry& CheckpointReader::module_entry(const std::string& name) const {
  const auto it = modules_.find(name);
  if (it == modules_.end()) {
    std::string have;
    for (const auto& [n, e] : modules_) have += (have.empty() ? "" : ", ") + n;
    fail("no module \"" + name + "\" (the file has: " + (have.empty() ? "none" : have) + ")");
  }
  return it->second;
}

const nlohmann::json& CheckpointReader::architecture(const std::string& module) const {
  return module_entry(module).architecture;
}

void CheckpointReader::load_module(const std::string& name, Module& into) const {
  const ModuleEntry& entry = module_entry(name);
  std::map<std::string, TensorEntry> stored(entry.tensors.begin(), entry.tensors.end());
  const std::vector<NamedParameter> params = into.parameters();
  std::vector<std::string> problems;
  std::set<std::string> wanted;
  for (const NamedParameter& p : params) {
    wanted.insert(p.name);
    const auto it = stored.find(p.name);
    const Matrix& v = p.parameter->value;
    if (it == stored.end()) {
      problems.push_back("tensor \"" + p.name + "\" (" + shape_text(v.rows(), v.cols()) + ") is missing from the file");
    } else if (it->second.rows != v.rows() || it->second.cols != v.cols()) {
      problems.push_back("tensor \"" + p.name + "\" is " + shape_text(it->second.rows, it->second.cols) +
                         " in the file but " + shape_text(v.rows(), v.cols()) + " in the network");
    }
  }
  for (const auto& [tensor, e] : entry.tensors)
    if (!wanted.contains(tensor))
      problems.push_back("tensor \"" + tensor + "\" (" + shape_text(e.rows, e.cols) +
                         ") in the file does not exist in the network");
  if (problems.empty()) {
    const std::string difference = first_difference(entry.architecture, into.describe());
    if (!difference.empty()) problems.push_back(difference);
  }
  if (!problems.empty()) {
    std::string message = "module \"" + name + "\" does not match the network: ";
    for (size_t i = 0; i < problems.size(); ++i) message += (i ? "; " : "") + problems[i];
    fail(message);
  }
  for (const NamedParameter& p : params) {
    const TensorEntry& e = stored.at(p.name);
    Matrix& v = p.parameter->value;
    std::copy(blob_.begin() + e.offset, blob_.begin() + e.offset + v.size(), v.data());
  }
}

void CheckpointReader::load_normalizer(const std::string& name, RunningNormalizer& into) const {
  const auto it = normalizers_.find(name);
  if (it == normalizers_.end()) fail("no normaliser \"" + name + "\"");
  into.load_json(JsonField(it->second, name_, "normalizers." + name));
}

}  // namespace offroad::nn
