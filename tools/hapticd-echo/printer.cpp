#include "printer.hpp"

#include <cmath>
#include <nlohmann/json.hpp>
#include <string>

namespace hapticd::tools {

void Printer::begin_sample() {
  scopes_.assign(1, Scope{});
  indent_ = 0;
  line_start_ = true;
  inline_next_ = false;
  if (json_) raw("{");
}

void Printer::end_sample() {
  raw(json_ ? "}\n" : "\n---\n");
  std::fflush(out_);
}

void Printer::key(std::string_view name, bool container) {
  Scope& s = scopes_.back();
  if (json_) {
    if (!s.first) raw(",");
    if (!s.list) {
      string(name);
      raw(":");
    }
  } else {
    if (inline_next_) {
      inline_next_ = false;  // first key of a list element: on the "- " line
    } else {
      if (!line_start_) raw("\n");
      raw(std::string(static_cast<std::size_t>(indent_) * 2, ' '));
    }
    line_start_ = false;
    if (s.list) {
      raw("- ");
      inline_next_ = container;
    } else {
      raw(name);
      raw(container ? ":" : ": ");
    }
  }
  s.first = false;
}

void Printer::number(double v) {
  if (!std::isfinite(v)) {
    raw(json_ ? "null" : (std::isnan(v) ? ".nan" : (v > 0 ? ".inf" : "-.inf")));
    return;
  }
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.9g", v);
  raw(buf);
}

void Printer::string(std::string_view s) {
  // JSON's escaping, which YAML's double-quoted strings read too; bad UTF-8 is replaced.
  raw(nlohmann::json(std::string(s))
          .dump(-1, ' ', false, nlohmann::json::error_handler_t::replace));
}

void Printer::field(std::string_view name, double v) {
  key(name);
  number(v);
}
void Printer::field(std::string_view name, std::uint64_t v) {
  key(name);
  raw(std::to_string(v));
}
void Printer::field(std::string_view name, std::int64_t v) {
  key(name);
  raw(std::to_string(v));
}
void Printer::field(std::string_view name, bool v) {
  key(name);
  raw(v ? "true" : "false");
}
void Printer::field(std::string_view name, std::string_view v) {
  key(name);
  string(v);
}

void Printer::vec3(std::string_view name, double x, double y, double z) {
  components(name, {x, y, z});
}

void Printer::quat(std::string_view name, double x, double y, double z, double w) {
  components(name, {x, y, z, w});
}

void Printer::components(std::string_view name, std::initializer_list<double> v) {
  // {"x":1,"y":2,...} or {x: 1, y: 2, ...}; the axes x, y, z, w in order.
  static constexpr std::string_view kJson[] = {"{\"x\":", ",\"y\":", ",\"z\":", ",\"w\":"};
  static constexpr std::string_view kText[] = {"{x: ", ", y: ", ", z: ", ", w: "};
  key(name);
  std::size_t i = 0;
  for (double c : v) {
    raw(json_ ? kJson[i] : kText[i]);
    number(c);
    ++i;
  }
  raw("}");
}

template <class T, class F>
void Printer::sequence(std::string_view name, const T* v, std::size_t n, F&& each) {
  key(name);
  raw("[");
  for (std::size_t i = 0; i < n; ++i) {
    if (i > 0) raw(json_ ? "," : ", ");
    each(v[i]);
  }
  raw("]");
}

void Printer::numbers(std::string_view name, const double* v, std::size_t n) {
  sequence(name, v, n, [&](double x) { number(x); });
}
void Printer::numbers(std::string_view name, const std::uint64_t* v, std::size_t n) {
  sequence(name, v, n, [&](std::uint64_t x) { raw(std::to_string(x)); });
}
void Printer::numbers(std::string_view name, const std::uint16_t* v, std::size_t n) {
  sequence(name, v, n, [&](std::uint16_t x) { raw(std::to_string(x)); });
}
void Printer::bools(std::string_view name, const bool* v, std::size_t n) {
  sequence(name, v, n, [&](bool x) { raw(x ? "true" : "false"); });
}
void Printer::strings(std::string_view name, const char* const* v, std::size_t n) {
  sequence(name, v, n, [&](const char* s) { string(s ? s : ""); });
}

void Printer::begin_object(std::string_view name) {
  key(name, true);
  if (json_) raw("{");
  scopes_.push_back(Scope{});
  ++indent_;
}
void Printer::end_object() {
  scopes_.pop_back();
  --indent_;
  if (json_) raw("}");
}
void Printer::begin_list(std::string_view name) {
  key(name, !scopes_.back().list);
  if (json_) raw("[");
  scopes_.push_back(Scope{true, true});
  ++indent_;
}
void Printer::end_list() {
  scopes_.pop_back();
  --indent_;
  if (json_) raw("]");
}

}  // namespace hapticd::tools
