// The one INI reader (and writer) for every data file hapticd reads: daemon configs, force
// settings, device and pose profiles, constraints, scenes, calibrations, motions.
//
// Syntax: `[section]` headers, `key = value` lines, blank lines, whole-line comments starting
// with '#' or ';' and (unless IniOptions::inline_comments is off) a comment after a blank: `key =
// 1 ; why`. Key names are [A-Za-z0-9_.-], section names the same and inner blanks. Values may be
// any length. Strict: a duplicate section, a duplicate key in a section, a key before the first
// section, a line that is none of these and (by default) a control byte are errors, and the whole
// file is rejected.
//
// Every error names the place: "path:line: key 'section.key' = 'value': reason" for an entry,
// "path:line: [section]: reason" for a section, "path: key 'section.key' missing" for an absent
// key. Set-up code only: everything here may throw std::runtime_error.
#pragma once

#include <cstddef>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace hapticd::common {

struct IniOptions {
  bool inline_comments = true;         ///< "; ..." or "# ..." after a blank is a comment
  bool require_final_newline = false;  ///< a last line without '\n' is a truncated file
  bool keys_before_sections = false;   ///< keys before the first header go in section ""
  bool repeated_keys = false;          ///< a key may come more than once in a section
  std::size_t max_file_bytes = std::size_t{1} << 20;
};

struct IniEntry {
  std::string section;
  std::string key;
  std::string value;
  int line = 0;
  mutable bool used = false;  ///< set by lookups, so unknown keys can be reported
};

struct IniSection {
  std::string name;
  int line = 0;
  std::vector<IniEntry> entries;
  mutable bool used = false;

  /// The entry (marked used) or nullptr.
  [[nodiscard]] const IniEntry* find(std::string_view key) const noexcept;
};

class IniFile {
 public:
  /// Reads and parses a file of at most options.max_file_bytes; throws naming the file.
  static IniFile load(const std::string& path, const IniOptions& options = {});
  /// Parses text; `path` is only used in messages.
  static IniFile parse(std::string_view text, std::string path, const IniOptions& options = {});

  [[nodiscard]] const std::string& path() const noexcept { return path_; }
  [[nodiscard]] const std::vector<IniSection>& sections() const noexcept { return sections_; }
  [[nodiscard]] bool has_section(std::string_view name) const noexcept;
  /// The section (marked used) or nullptr.
  [[nodiscard]] const IniSection* find_section(std::string_view name) const noexcept;
  /// The section (marked used); throws "path: missing section [name]".
  [[nodiscard]] const IniSection& require_section(std::string_view name) const;
  /// The entry (it and its section marked used) or nullptr.
  [[nodiscard]] const IniEntry* find(std::string_view section, std::string_view key) const noexcept;
  /// The entry (marked used); throws naming the missing key.
  [[nodiscard]] const IniEntry& require(std::string_view section, std::string_view key) const;
  [[nodiscard]] const IniEntry& require(const IniSection& section, std::string_view key) const;

  // Typed conversions of one entry; throw via fail() with its line, key and value.
  [[nodiscard]] double to_double(const IniEntry& e) const;
  [[nodiscard]] double to_double(const IniEntry& e, double min, double max) const;
  [[nodiscard]] long long to_int(const IniEntry& e, long long min, long long max) const;
  [[nodiscard]] bool to_bool(const IniEntry& e) const;  ///< true/yes/on/1, false/no/off/0
  /// Whitespace- or comma-separated finite numbers, exactly `count` of them.
  [[nodiscard]] std::vector<double> to_doubles(const IniEntry& e, std::size_t count) const;

  // Required values by name; throw naming the file, line and key when missing or malformed.
  [[nodiscard]] std::string get_string(std::string_view section, std::string_view key) const;
  [[nodiscard]] double get_double(std::string_view section, std::string_view key, double min,
                                  double max) const;
  [[nodiscard]] long get_int(std::string_view section, std::string_view key, long min,
                             long max) const;
  [[nodiscard]] bool get_bool(std::string_view section, std::string_view key) const;
  [[nodiscard]] std::vector<double> get_doubles(std::string_view section, std::string_view key,
                                                std::size_t count) const;
  /// Optional values: nullopt when the key is absent, throw when present but malformed.
  [[nodiscard]] std::optional<double> opt_double(std::string_view section, std::string_view key,
                                                 double min, double max) const;
  [[nodiscard]] std::optional<std::string> opt_string(std::string_view section,
                                                      std::string_view key) const;

  /// Throws for the first section or key no lookup touched (a misspelt key is an error).
  void reject_unused() const;

  /// "path:line: key 'section.key' = 'value': what".
  [[nodiscard]] std::string message(const IniEntry& e, std::string_view what) const;
  [[noreturn]] void fail(const IniEntry& e, std::string_view what) const;
  /// "path:line: [section]: what".
  [[noreturn]] void fail(const IniSection& s, std::string_view what) const;
  /// "path: key 'section.key' missing".
  [[noreturn]] void fail_missing(std::string_view section, std::string_view key) const;

  // ---- writing ----
  /// Replaces the value of an existing key; throws "path: has no key 'section.key' to set".
  void set(std::string_view section, std::string_view key, std::string value);
  /// The file as text: every section and key in the original order, `key = value`, comments
  /// dropped. Throws for a value that would not read back the same (a newline or control byte,
  /// edge blanks, an inline comment marker after a blank).
  [[nodiscard]] std::string format() const;

 private:
  IniSection* section_mut(std::string_view name) noexcept;
  std::string path_;
  IniOptions options_;
  std::vector<IniSection> sections_;
};

}  // namespace hapticd::common
