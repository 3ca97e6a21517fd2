// Prints a structure as YAML-like text (ros2 topic echo style) or as one JSON object per line.
#pragma once

#include <cstdint>
#include <cstdio>
#include <initializer_list>
#include <string>
#include <string_view>
#include <vector>

namespace hapticd::tools {

class Printer {
 public:
  Printer(std::FILE* out, bool json) : out_(out), json_(json) {}

  void begin_sample();
  void end_sample();

  void field(std::string_view name, double v);
  void field(std::string_view name, std::uint64_t v);
  void field(std::string_view name, std::int64_t v);
  void field(std::string_view name, bool v);
  void field(std::string_view name, std::string_view v);
  void vec3(std::string_view name, double x, double y, double z);
  void quat(std::string_view name, double x, double y, double z, double w);
  void numbers(std::string_view name, const double* v, std::size_t n);
  void numbers(std::string_view name, const std::uint64_t* v, std::size_t n);
  void numbers(std::string_view name, const std::uint16_t* v, std::size_t n);
  void bools(std::string_view name, const bool* v, std::size_t n);
  void strings(std::string_view name, const char* const* v, std::size_t n);

  void begin_object(std::string_view name);
  void end_object();
  void begin_list(std::string_view name);  ///< elements are objects: begin_object("")
  void end_list();

 private:
  void key(std::string_view name, bool container = false);
  void raw(std::string_view s) { std::fwrite(s.data(), 1, s.size(), out_); }
  /// A vector's components (at most 4: x, y, z, w) as one value.
  void components(std::string_view name, std::initializer_list<double> v);
  void number(double v);
  void string(std::string_view s);
  template <class T, class F>
  void sequence(std::string_view name, const T* v, std::size_t n, F&& each);

  struct Scope {
    bool first = true;
    bool list = false;
  };
  std::FILE* out_;
  bool json_;
  std::vector<Scope> scopes_;
  int indent_ = 0;
  bool line_start_ = true;
  bool inline_next_ = false;  // YAML: the next key goes on the current "- " line
};

}  // namespace hapticd::tools
