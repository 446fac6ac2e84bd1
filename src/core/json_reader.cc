#include "core/json_reader.h"

#include <cmath>
#include <fstream>
#include <map>
#include <sstream>

#include "offroad/error.h"

namespace offroad {

namespace {
// Documents nested deeper than this are refused before parsing. nlohmann::json copies, dumps and
// diffs a value recursively, one stack frame per level, so a file of a few hundred kB of brackets
// would otherwise overflow the stack in whatever reads it; no file of ours nests past 10 levels.
constexpr int kMaxNesting = 256;

// The byte offset where `text` first nests deeper than kMaxNesting (brackets inside strings do not
// count), or npos.
size_t too_deep_at(const std::string& text) {
  int depth = 0;
  bool in_string = false;
  for (size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (in_string) {
      if (c == '\\') ++i;
      else if (c == '"') in_string = false;
    } else if (c == '"') {
      in_string = true;
    } else if (c == '[' || c == '{') {
      if (++depth > kMaxNesting) return i;
    } else if (c == ']' || c == '}') {
      --depth;
    }
  }
  return std::string::npos;
}

// nlohmann::json keeps the last of repeated keys without a word, so a typo'd copy of a field would
// silently override the intended one. The text is valid JSON by the time this runs (it is called
// after the parser accepted it), so a plain token walk is enough: strings, and brackets, colons and
// commas outside strings, up to a NUL byte (where nlohmann's lexer ends the input too). Returns "" or
// "<path>: duplicate key ..." with both lines.
std::string duplicate_key(const std::string& text) {
  struct Frame {
    bool object = false;
    std::string path;
    std::map<std::string, int> keys;  // key -> line
    std::string key;                  // the current member's key
    size_t index = 0;                 // the current element's index
    bool expect_key = false;
  };
  const auto child_path = [](const Frame& f) {
    if (!f.object) return f.path + "[" + std::to_string(f.index) + "]";
    return f.path.empty() ? f.key : f.path + "." + f.key;
  };
  std::vector<Frame> stack;
  int line = 1;
  for (size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (c == '\0') break;
    if (c == '\n') {
      ++line;
    } else if (c == '"') {
      const size_t begin = i;
      bool escaped = false;
      for (++i; i < text.size() && text[i] != '"'; ++i)
        if (text[i] == '\\') escaped = true, ++i;
      if (stack.empty() || !stack.back().object || !stack.back().expect_key) continue;
      Frame& f = stack.back();
      const std::string token = text.substr(begin, i - begin + 1);
      f.key = escaped ? nlohmann::json::parse(token).get<std::string>() : token.substr(1, token.size() - 2);
      f.expect_key = false;
      const auto [it, fresh] = f.keys.emplace(f.key, line);
      if (!fresh)
        return (f.path.empty() ? "" : f.path + ": ") + "duplicate key " + nlohmann::json(f.key).dump() + " on line " +
               std::to_string(line) + " (first on line " + std::to_string(it->second) + ")";
    } else if (c == '{' || c == '[') {
      Frame f;
      f.object = c == '{';
      f.expect_key = f.object;
      if (!stack.empty()) f.path = child_path(stack.back());
      stack.push_back(std::move(f));
    } else if ((c == '}' || c == ']') && !stack.empty()) {
      stack.pop_back();
    } else if (c == ',' && !stack.empty()) {
      ++stack.back().index;
      stack.back().expect_key = stack.back().object;
    }
  }
  return "";
}

std::string describe(const nlohmann::json& v) {
  std::string s = v.dump();
  if (s.size() > 40) s = s.substr(0, 37) + "...";
  return s;
}
}  // namespace

JsonField::JsonField(const nlohmann::json& value, std::string file, std::string path)
    : value_(&value), file_(std::move(file)), path_(std::move(path)) {}

void JsonField::fail(const std::string& message) const {
  std::string where = file_;
  if (!path_.empty()) where += (where.empty() ? "" : ": ") + path_;
  throw InputError(where + ": " + message);
}

JsonField JsonField::operator[](std::string_view key) const {
  if (!value_->is_object()) fail("expected an object, got " + describe(*value_));
  auto it = value_->find(key);
  if (it == value_->end()) fail("missing field \"" + std::string(key) + "\"");
  return JsonField(*it, file_, path_.empty() ? std::string(key) : path_ + "." + std::string(key));
}

std::optional<JsonField> JsonField::find(std::string_view key) const {
  if (!value_->is_object()) fail("expected an object, got " + describe(*value_));
  auto it = value_->find(key);
  if (it == value_->end()) return std::nullopt;
  return JsonField(*it, file_, path_.empty() ? std::string(key) : path_ + "." + std::string(key));
}

bool JsonField::has(std::string_view key) const { return value_->is_object() && value_->contains(key); }

JsonField JsonField::at(size_t index) const {
  if (!value_->is_array()) fail("expected an array, got " + describe(*value_));
  if (index >= value_->size()) fail("index " + std::to_string(index) + " out of range");
  return JsonField((*value_)[index], file_, path_ + "[" + std::to_string(index) + "]");
}

size_t JsonField::size() const {
  if (!value_->is_array()) fail("expected an array, got " + describe(*value_));
  return value_->size();
}

void JsonField::expect_only(const std::vector<std::string>& allowed) const {
  if (!value_->is_object()) fail("expected an object, got " + describe(*value_));
  for (auto it = value_->begin(); it != value_->end(); ++it) {
    bool known = false;
    for (const auto& a : allowed) known = known || a == it.key();
    if (!known) {
      std::string list;
      for (const auto& a : allowed) list += (list.empty() ? "" : ", ") + a;
      fail("unknown field \"" + it.key() + "\" (known: " + list + ")");
    }
  }
}

double JsonField::number(double min, double max) const {
  if (!value_->is_number()) fail("expected a number, got " + describe(*value_));
  const double v = value_->get<double>();
  if (!std::isfinite(v)) fail("expected a finite number");
  if (v < min || v > max) {
    std::ostringstream os;
    os << "value " << v << " out of range [" << min << ", " << max << "]";
    fail(os.str());
  }
  return v;
}

long long JsonField::integer(long long min, long long max) const {
  if (!value_->is_number_integer()) fail("expected an integer, got " + describe(*value_));
  if (value_->is_number_unsigned() && value_->get<unsigned long long>() >
                                          static_cast<unsigned long long>(std::numeric_limits<long long>::max()))
    fail("integer too large");
  const long long v = value_->get<long long>();
  if (v < min || v > max)
    fail("value " + std::to_string(v) + " out of range [" + std::to_string(min) + ", " + std::to_string(max) + "]");
  return v;
}

unsigned long long JsonField::unsigned_integer() const {
  if (!value_->is_number_integer() || (value_->is_number_integer() && !value_->is_number_unsigned() &&
                                       value_->get<long long>() < 0))
    fail("expected a non-negative integer, got " + describe(*value_));
  return value_->get<unsigned long long>();
}

bool JsonField::boolean() const {
  if (!value_->is_boolean()) fail("expected true or false, got " + describe(*value_));
  return value_->get<bool>();
}

std::string JsonField::string() const {
  if (!value_->is_string()) fail("expected a string, got " + describe(*value_));
  return value_->get<std::string>();
}

double JsonField::number_or(std::string_view key, double fallback, double min, double max) const {
  auto f = find(key);
  return f ? f->number(min, max) : fallback;
}
long long JsonField::integer_or(std::string_view key, long long fallback, long long min, long long max) const {
  auto f = find(key);
  return f ? f->integer(min, max) : fallback;
}
bool JsonField::boolean_or(std::string_view key, bool fallback) const {
  auto f = find(key);
  return f ? f->boolean() : fallback;
}
std::string JsonField::string_or(std::string_view key, const std::string& fallback) const {
  auto f = find(key);
  return f ? f->string() : fallback;
}

JsonDocument JsonDocument::load(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw InputError(file.string() + ": cannot open file");
  std::ostringstream ss;
  ss << in.rdbuf();
  return parse(ss.str(), file.string());
}

JsonDocument JsonDocument::parse(const std::string& text, const std::string& name) {
  JsonDocument doc;
  doc.name_ = name;
  if (const size_t at = too_deep_at(text); at != std::string::npos)
    throw InputError(name + ": nested deeper than " + std::to_string(kMaxNesting) + " levels at byte " + std::to_string(at));
  try {
    doc.json_ = nlohmann::json::parse(text);
  } catch (const nlohmann::json::parse_error& e) {
    throw InputError(name + ": invalid JSON at byte " + std::to_string(e.byte) + ": " +
                     std::string(e.what()).substr(std::string(e.what()).find(':') + 2));
  } catch (const nlohmann::json::exception& e) {
    // the parser's other complaint: a number beyond double range (out_of_range 406, e.g. 1e999)
    throw InputError(name + ": invalid JSON: " + std::string(e.what()).substr(std::string(e.what()).find(']') + 2));
  }
  if (const std::string duplicate = duplicate_key(text); !duplicate.empty()) throw InputError(name + ": " + duplicate);
  return doc;
}

}  // namespace offroad
