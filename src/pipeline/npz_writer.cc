#include "pipeline/npz_writer.h"

#include <array>
#include <cstring>
#include <stdexcept>

#include "core/paths.h"
#include "offroad/error.h"

namespace offroad {

namespace {

size_t product(const std::vector<size_t>& shape) {
  size_t n = 1;
  for (size_t d : shape) n *= d;
  return n;
}

void put16(std::string& out, uint32_t v) {
  out += char(v & 0xff);
  out += char((v >> 8) & 0xff);
}
void put32(std::string& out, uint32_t v) {
  put16(out, v & 0xffff);
  put16(out, v >> 16);
}

/// The fields a member's local header and its central directory entry share, from "version needed"
/// to "extra length": stored (method 0), 1980-01-01 00:00 as its time (equal data, equal files).
void put_member_fields(std::string& out, uint32_t crc, uint32_t size, const std::string& name) {
  constexpr uint32_t kDosDate = (0 << 9) | (1 << 5) | 1;
  for (uint32_t field : {20u, 0u, 0u, 0u, kDosDate}) put16(out, field);  // version, flags, method, time, date
  for (uint32_t field : {crc, size, size}) put32(out, field);            // crc, compressed and full size
  put16(out, static_cast<uint32_t>(name.size()));
  put16(out, 0);  // extra
}

}  // namespace

uint32_t crc32(const std::string& bytes) {
  static const std::array<uint32_t, 256> table = [] {
    std::array<uint32_t, 256> t{};
    for (uint32_t i = 0; i < 256; ++i) {
      uint32_t c = i;
      for (int k = 0; k < 8; ++k) c = (c & 1) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
      t[i] = c;
    }
    return t;
  }();
  uint32_t c = 0xFFFFFFFFu;
  for (unsigned char b : bytes) c = table[(c ^ b) & 0xff] ^ (c >> 8);
  return c ^ 0xFFFFFFFFu;
}

std::string npy_bytes(const char* descr, const void* data, size_t count, size_t item, const std::vector<size_t>& shape) {
  if (product(shape) != count) throw std::logic_error("npy_bytes: the shape does not match the value count");
  std::string dims;
  for (size_t d : shape) dims += std::to_string(d) + ", ";
  if (shape.size() > 1) dims.erase(dims.size() - 2);  // (n,) keeps its comma, (a, b) drops the last
  else if (shape.size() == 1) dims.pop_back();
  std::string header = "{'descr': '" + std::string(descr) + "', 'fortran_order': False, 'shape': (" + dims + "), }";
  // magic (6) + version (2) + length (2) + header + '\n', padded to a multiple of 64
  const size_t unpadded = 10 + header.size() + 1;
  header.append((64 - unpadded % 64) % 64, ' ');
  header += '\n';
  std::string out("\x93NUMPY\x01\x00", 8);
  put16(out, static_cast<uint32_t>(header.size()));
  out += header;
  out.append(static_cast<const char*>(data), count * item);
  return out;
}

void NpzWriter::add_raw(const std::string& name, const char* descr, const void* data, size_t count, size_t item,
                        const std::vector<size_t>& shape) {
  members_.push_back({name + ".npy", npy_bytes(descr, data, count, item, shape)});
}

void NpzWriter::add(const std::string& name, const std::vector<float>& v, const std::vector<size_t>& shape) {
  add_raw(name, "<f4", v.data(), v.size(), sizeof(float), shape);
}
void NpzWriter::add(const std::string& name, const std::vector<double>& v, const std::vector<size_t>& shape) {
  add_raw(name, "<f8", v.data(), v.size(), sizeof(double), shape);
}
void NpzWriter::add(const std::string& name, const std::vector<int64_t>& v, const std::vector<size_t>& shape) {
  add_raw(name, "<i8", v.data(), v.size(), sizeof(int64_t), shape);
}
void NpzWriter::add_bool(const std::string& name, const std::vector<uint8_t>& v, const std::vector<size_t>& shape) {
  add_raw(name, "|b1", v.data(), v.size(), 1, shape);
}

std::string NpzWriter::bytes() const {
  // zip: a local header + data per member, then the central directory and its end record
  std::string out, directory;
  for (const Member& m : members_) {
    if (m.data.size() >= 0xFFFFFFFFu || out.size() >= 0xFFFFFFFFu)
      throw InputError("npz: member " + m.name + " is over 4 GB (zip64 is not written): use smaller shards");
    const uint32_t crc = crc32(m.data), size = static_cast<uint32_t>(m.data.size());
    const uint32_t offset = static_cast<uint32_t>(out.size());
    put32(out, 0x04034b50);
    put_member_fields(out, crc, size, m.name);
    out += m.name;
    out += m.data;

    put32(directory, 0x02014b50);
    put16(directory, 20);  // made by
    put_member_fields(directory, crc, size, m.name);
    put16(directory, 0);  // comment
    put16(directory, 0);  // disk
    put16(directory, 0);  // internal attributes
    put32(directory, 0);  // external attributes
    put32(directory, offset);
    directory += m.name;
  }
  const uint32_t directory_offset = static_cast<uint32_t>(out.size());
  out += directory;
  put32(out, 0x06054b50);
  put16(out, 0);
  put16(out, 0);
  put16(out, static_cast<uint32_t>(members_.size()));
  put16(out, static_cast<uint32_t>(members_.size()));
  put32(out, static_cast<uint32_t>(directory.size()));
  put32(out, directory_offset);
  put16(out, 0);  // comment
  return out;
}

void NpzWriter::write(const std::filesystem::path& file) const { write_file_atomic(file, bytes()); }

}  // namespace offroad
