// numpy's .npz format, written without numpy: a zip archive (stored, not compressed) of .npy
// arrays (format 1.0, little-endian, C order), which numpy.load reads as a dict of arrays. What
// `offroad dataset` writes its shards in (docs/python.md, "Datasets").
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace offroad {

/// The arrays of one .npz file, added in order, written at once.
class NpzWriter {
 public:
  /// A float32 array of `shape` (the product of shape must be values.size()).
  void add(const std::string& name, const std::vector<float>& values, const std::vector<size_t>& shape);
  /// A float64 array.
  void add(const std::string& name, const std::vector<double>& values, const std::vector<size_t>& shape);
  /// A bool array (one byte per value, 0 or 1).
  void add_bool(const std::string& name, const std::vector<uint8_t>& values, const std::vector<size_t>& shape);
  /// An int64 array.
  void add(const std::string& name, const std::vector<int64_t>& values, const std::vector<size_t>& shape);
  /// The archive's bytes.
  std::string bytes() const;
  /// Writes the archive to `file` atomically (core/paths.h).
  void write(const std::filesystem::path& file) const;

 private:
  void add_raw(const std::string& name, const char* descr, const void* data, size_t count, size_t item,
               const std::vector<size_t>& shape);
  struct Member {
    std::string name;  ///< "<name>.npy"
    std::string data;  ///< the .npy bytes
  };
  std::vector<Member> members_;
};

/// The .npy bytes of an array: `descr` numpy's type string ("<f4", "|b1", ...), `data` count x item bytes.
std::string npy_bytes(const char* descr, const void* data, size_t count, size_t item, const std::vector<size_t>& shape);

/// The CRC-32 (zip's, IEEE 802.3) of `bytes`.
uint32_t crc32(const std::string& bytes);

}  // namespace offroad
