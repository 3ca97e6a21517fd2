#include "hapticd/common/ini.hpp"

#include <algorithm>
#include <sstream>
#include <stdexcept>

#include "hapticd/common/text.hpp"

namespace hapticd::common {
namespace {

bool valid_name(std::string_view s, bool blanks = false) noexcept {
  if (s.empty() || s.size() > 128) return false;
  return std::all_of(s.begin(), s.end(), [blanks](char c) {
    return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_' ||
           c == '.' || c == '-' || (blanks && c == ' ');
  });
}

bool is_blank(char c) noexcept {
  return c == ' ' || c == '\t';
}

// Where an inline comment starts: ';' or '#' after a blank; npos when there is none.
std::size_t comment_start(std::string_view s) noexcept {
  for (std::size_t i = 1; i < s.size(); ++i) {
    if ((s[i] == ';' || s[i] == '#') && is_blank(s[i - 1])) return i;
  }
  return std::string_view::npos;
}

std::string where(const std::string& path, int line) {
  return path + ":" + std::to_string(line) + ": ";
}

std::string full_key(std::string_view section, std::string_view key) {
  return section.empty() ? std::string(key) : std::string(section) + "." + std::string(key);
}

// The first of `items` (entries or sections) whose `Field` is `name`, marked used; nullptr if
// none.
template <auto Field, class T>
const T* find_marking_used(const std::vector<T>& items, std::string_view name) noexcept {
  const auto it =
      std::find_if(items.begin(), items.end(), [&](const T& item) { return item.*Field == name; });
  if (it == items.end()) return nullptr;
  it->used = true;
  return &*it;
}

std::string range_text(double min, double max) {
  std::ostringstream ss;
  ss << "out of range [" << min << ", " << max << "]";
  return ss.str();
}

}  // namespace

const IniEntry* IniSection::find(std::string_view key) const noexcept {
  return find_marking_used<&IniEntry::key>(entries, key);
}

IniFile IniFile::load(const std::string& path, const IniOptions& options) {
  return parse(read_text_file(path, options.max_file_bytes), path, options);
}

IniFile IniFile::parse(std::string_view text, std::string path, const IniOptions& options) {
  IniFile f;
  f.path_ = std::move(path);
  f.options_ = options;
  if (text.size() > options.max_file_bytes) {
    throw std::runtime_error(f.path_ + ": file larger than " +
                             std::to_string(options.max_file_bytes) + " bytes");
  }
  if (options.require_final_newline && !text.empty() && text.back() != '\n') {
    const auto lines = 1 + std::count(text.begin(), text.end(), '\n');
    throw std::runtime_error(where(f.path_, static_cast<int>(lines)) +
                             "last line has no newline (truncated file?)");
  }
  if (text.starts_with("\xEF\xBB\xBF")) text.remove_prefix(3);  // a UTF-8 byte order mark
  int line_no = 0;
  std::size_t pos = 0;
  while (pos < text.size()) {
    const std::size_t nl = text.find('\n', pos);
    const std::string_view raw =
        text.substr(pos, nl == std::string_view::npos ? std::string_view::npos : nl - pos);
    pos = nl == std::string_view::npos ? text.size() : nl + 1;
    ++line_no;
    for (char c : raw) {
      const auto u = static_cast<unsigned char>(c);
      if ((u < 0x20 && c != '\t' && c != '\r') || u == 0x7f) {
        throw std::runtime_error(where(f.path_, line_no) + "control byte " + std::to_string(u) +
                                 " in line");
      }
    }
    std::string_view line = trim(raw);
    if (line.empty() || line.front() == '#' || line.front() == ';') continue;
    if (options.inline_comments) line = trim(line.substr(0, comment_start(line)));
    if (line.front() == '[') {
      if (line.back() != ']') {
        throw std::runtime_error(where(f.path_, line_no) + "unterminated section header");
      }
      const std::string_view name = trim(line.substr(1, line.size() - 2));
      if (!valid_name(name, true)) {
        throw std::runtime_error(where(f.path_, line_no) + "bad section name '" +
                                 std::string(name) + "'");
      }
      if (const IniSection* s = f.section_mut(name)) {
        throw std::runtime_error(where(f.path_, line_no) + "duplicate section [" +
                                 std::string(name) + "] (first on line " + std::to_string(s->line) +
                                 ")");
      }
      f.sections_.push_back(IniSection{std::string(name), line_no, {}, false});
      continue;
    }
    const std::size_t eq = line.find('=');
    if (eq == std::string_view::npos) {
      throw std::runtime_error(where(f.path_, line_no) + "expected 'key = value', got '" +
                               std::string(line) + "'");
    }
    const std::string_view key = trim(line.substr(0, eq));
    const std::string_view value = trim(line.substr(eq + 1));
    if (!valid_name(key)) {
      throw std::runtime_error(where(f.path_, line_no) + "bad key '" + std::string(key) + "'");
    }
    if (f.sections_.empty()) {
      if (!options.keys_before_sections) {
        throw std::runtime_error(where(f.path_, line_no) + "key '" + std::string(key) +
                                 "' outside any [section]");
      }
      f.sections_.push_back(IniSection{"", 0, {}, false});
    }
    IniSection& sec = f.sections_.back();
    IniEntry entry{sec.name, std::string(key), std::string(value), line_no, false};
    for (const auto& e : sec.entries) {
      if (e.key == key && !options.repeated_keys) {
        f.fail(entry, "duplicate key in [" + sec.name + "] (first on line " +
                          std::to_string(e.line) + ")");
      }
    }
    sec.entries.push_back(std::move(entry));
  }
  return f;
}

bool IniFile::has_section(std::string_view name) const noexcept {
  return std::any_of(sections_.begin(), sections_.end(),
                     [&](const IniSection& s) { return s.name == name; });
}

const IniSection* IniFile::find_section(std::string_view name) const noexcept {
  return find_marking_used<&IniSection::name>(sections_, name);
}

IniSection* IniFile::section_mut(std::string_view name) noexcept {
  for (auto& s : sections_) {
    if (s.name == name) return &s;
  }
  return nullptr;
}

const IniSection& IniFile::require_section(std::string_view name) const {
  const IniSection* s = find_section(name);
  if (s == nullptr)
    throw std::runtime_error(path_ + ": missing section [" + std::string(name) + "]");
  return *s;
}

const IniEntry* IniFile::find(std::string_view section, std::string_view key) const noexcept {
  const IniSection* s = find_section(section);
  return s == nullptr ? nullptr : s->find(key);
}

const IniEntry& IniFile::require(std::string_view section, std::string_view key) const {
  const IniEntry* e = find(section, key);
  if (e == nullptr) fail_missing(section, key);
  return *e;
}

const IniEntry& IniFile::require(const IniSection& section, std::string_view key) const {
  const IniEntry* e = section.find(key);
  if (e == nullptr) fail_missing(section.name, key);
  return *e;
}

std::string IniFile::message(const IniEntry& e, std::string_view what) const {
  return where(path_, e.line) + "key '" + full_key(e.section, e.key) + "' = '" + e.value +
         "': " + std::string(what);
}

void IniFile::fail(const IniEntry& e, std::string_view what) const {
  throw std::runtime_error(message(e, what));
}

void IniFile::fail(const IniSection& s, std::string_view what) const {
  throw std::runtime_error(where(path_, s.line) + "[" + s.name + "]: " + std::string(what));
}

void IniFile::fail_missing(std::string_view section, std::string_view key) const {
  for (const auto& s : sections_) {
    if (s.name == section) fail(s, "missing key '" + std::string(key) + "'");
  }
  throw std::runtime_error(path_ + ": key '" + full_key(section, key) + "' missing (no [" +
                           std::string(section) + "] section)");
}

double IniFile::to_double(const IniEntry& e) const {
  const auto v = parse_double(e.value);
  if (!v) fail(e, "not a finite number");
  return *v;
}

double IniFile::to_double(const IniEntry& e, double min, double max) const {
  const double v = to_double(e);
  if (v < min || v > max) fail(e, range_text(min, max));
  return v;
}

long long IniFile::to_int(const IniEntry& e, long long min, long long max) const {
  const auto v = parse_int(e.value);
  if (!v) fail(e, "not an integer");
  if (*v < min || *v > max) {
    fail(e, "out of range [" + std::to_string(min) + ", " + std::to_string(max) + "]");
  }
  return *v;
}

bool IniFile::to_bool(const IniEntry& e) const {
  const std::string& v = e.value;
  if (v == "true" || v == "1" || v == "yes" || v == "on") return true;
  if (v == "false" || v == "0" || v == "no" || v == "off") return false;
  fail(e, "not a boolean (true/false)");
}

std::vector<double> IniFile::to_doubles(const IniEntry& e, std::size_t count) const {
  std::vector<double> out;
  std::string_view rest = e.value;
  while (true) {
    rest = trim(rest);
    if (rest.empty()) break;
    const auto sp = rest.find_first_of(" \t,");
    const auto tok = rest.substr(0, sp);
    const auto v = parse_double(tok);
    if (!v) fail(e, "'" + std::string(tok) + "' is not a finite number");
    out.push_back(*v);
    if (sp == std::string_view::npos) break;
    rest = rest.substr(sp + 1);
  }
  if (out.size() != count) {
    fail(e, "expected " + std::to_string(count) + " numbers, got " + std::to_string(out.size()));
  }
  return out;
}

std::string IniFile::get_string(std::string_view section, std::string_view key) const {
  const auto& e = require(section, key);
  if (e.value.empty()) fail(e, "empty value");
  return e.value;
}

double IniFile::get_double(std::string_view section, std::string_view key, double min,
                           double max) const {
  return to_double(require(section, key), min, max);
}

long IniFile::get_int(std::string_view section, std::string_view key, long min, long max) const {
  return static_cast<long>(to_int(require(section, key), min, max));
}

bool IniFile::get_bool(std::string_view section, std::string_view key) const {
  return to_bool(require(section, key));
}

std::vector<double> IniFile::get_doubles(std::string_view section, std::string_view key,
                                         std::size_t count) const {
  return to_doubles(require(section, key), count);
}

std::optional<double> IniFile::opt_double(std::string_view section, std::string_view key,
                                          double min, double max) const {
  if (find(section, key) == nullptr) return std::nullopt;
  return get_double(section, key, min, max);
}

std::optional<std::string> IniFile::opt_string(std::string_view section,
                                               std::string_view key) const {
  if (find(section, key) == nullptr) return std::nullopt;
  return get_string(section, key);
}

void IniFile::reject_unused() const {
  for (const auto& s : sections_) {
    if (!s.used) fail(s, "unknown section");
    for (const auto& e : s.entries) {
      if (!e.used) fail(e, "unknown key in [" + s.name + "]");
    }
  }
}

void IniFile::set(std::string_view section, std::string_view key, std::string value) {
  IniSection* s = section_mut(section);
  if (s != nullptr) {
    for (auto& e : s->entries) {
      if (e.key == key) {
        e.value = std::move(value);
        return;
      }
    }
  }
  throw std::runtime_error(path_ + ": has no key '" + full_key(section, key) + "' to set");
}

std::string IniFile::format() const {
  std::string out;
  for (const auto& s : sections_) {
    if (!out.empty()) out += "\n";
    out += "[" + s.name + "]\n";
    for (const auto& e : s.entries) {
      const bool control = std::any_of(e.value.begin(), e.value.end(), [](char c) {
        const auto u = static_cast<unsigned char>(c);
        return (u < 0x20 && c != '\t') || u == 0x7f;
      });
      const bool comment =
          options_.inline_comments && (e.value.starts_with(';') || e.value.starts_with('#') ||
                                       comment_start(e.value) != std::string_view::npos);
      if (control || comment || trim(e.value).size() != e.value.size()) {
        fail(e, "cannot be written: it would not read back the same");
      }
      out += e.key + " = " + e.value + "\n";
    }
  }
  return out;
}

}  // namespace hapticd::common
