// Constraint file parser (format: config/hand/constraints.ini).
#include "hapticd/hand_model/constraints.hpp"

#include <cctype>
#include <charconv>
#include <cmath>
#include <fstream>
#include <limits>
#include <numbers>
#include <sstream>
#include <stdexcept>

#include "hapticd/common/ini.hpp"
#include "hapticd/common/text.hpp"

namespace hapticd::hand {
namespace {

/// Thrown by the expression parser; the caller adds file, line and key.
struct ParseError {
  std::string what;
};

/// sum a[i] * angle[i] + c, angles and c in the file's unit.
struct Linear {
  std::array<double, kMaxSensors> a{};
  double c = 0.0;
  [[nodiscard]] bool is_constant() const {
    for (double v : a)
      if (v != 0.0) return false;
    return true;
  }
};

Linear add(const Linear& x, const Linear& y, double sign) {
  Linear r = x;
  for (std::size_t i = 0; i < kMaxSensors; ++i)
    r.a[i] += sign * y.a[i];
  r.c += sign * y.c;
  return r;
}

Linear scale(const Linear& x, double k) {
  Linear r = x;
  for (double& v : r.a)
    v *= k;
  r.c *= k;
  return r;
}

/// One side of a relation: a single expression, or max(...)/min(...) of several.
struct Side {
  enum class Kind { kSingle, kMax, kMin } kind = Kind::kSingle;
  std::vector<Linear> items;
};

enum class Rel { kLe, kGe };

class ExprParser {
 public:
  explicit ExprParser(std::string_view s) : s_(s) {}

  /// chain := side (rel side){1,2}
  void parse_chain(std::vector<Side>& sides, std::vector<Rel>& rels) {
    sides.push_back(parse_side());
    while (true) {
      skip_ws();
      if (eof()) break;
      if (match("<="))
        rels.push_back(Rel::kLe);
      else if (match(">="))
        rels.push_back(Rel::kGe);
      else
        fail("expected '<=' or '>='");
      sides.push_back(parse_side());
    }
    if (rels.empty()) throw ParseError{"not an inequality (no '<=' or '>=')"};
    if (rels.size() > 2) throw ParseError{"at most two relations in a chain (a <= x <= b)"};
    if (rels.size() == 2 && rels[0] != rels[1])
      throw ParseError{"a chain must use one direction ('a <= x <= b' or 'a >= x >= b')"};
  }

 private:
  std::string_view s_;
  std::size_t pos_ = 0;

  [[nodiscard]] bool eof() const { return pos_ >= s_.size(); }
  void skip_ws() {
    while (!eof() && std::isspace(static_cast<unsigned char>(s_[pos_])))
      ++pos_;
  }
  bool match(std::string_view tok) {
    skip_ws();
    if (s_.substr(pos_, tok.size()) == tok) {
      pos_ += tok.size();
      return true;
    }
    return false;
  }
  [[noreturn]] void fail(const std::string& msg) const {
    throw ParseError{msg + " at column " + std::to_string(pos_ + 1)};
  }

  std::string_view peek_ident() {
    skip_ws();
    std::size_t e = pos_;
    while (e < s_.size() && (std::isalnum(static_cast<unsigned char>(s_[e])) || s_[e] == '_'))
      ++e;
    if (e == pos_ || std::isdigit(static_cast<unsigned char>(s_[pos_]))) return {};
    return s_.substr(pos_, e - pos_);
  }

  Side parse_side() {
    Side side;
    const std::string_view id = peek_ident();
    if (id == "max" || id == "min") {
      pos_ += id.size();
      side.kind = id == "max" ? Side::Kind::kMax : Side::Kind::kMin;
      if (!match("(")) fail("expected '(' after " + std::string(id));
      do {
        side.items.push_back(parse_expr(0));
      } while (match(","));
      if (!match(")")) fail("expected ')' or ','");
    } else {
      side.items.push_back(parse_expr(0));
    }
    return side;
  }

  Linear parse_expr(int depth) {
    if (depth > 32) fail("expression nested too deeply");
    Linear r;
    bool first = true;
    while (true) {
      double sign = 1.0;
      if (match("+")) {
      } else if (match("-")) {
        sign = -1.0;
      } else if (!first) {
        break;
      }
      r = add(r, parse_term(depth), sign);
      first = false;
    }
    return r;
  }

  Linear parse_term(int depth) {
    Linear r = parse_primary(depth);
    while (true) {
      if (match("*")) {
        const Linear f = parse_primary(depth);
        if (r.is_constant())
          r = scale(f, r.c);
        else if (f.is_constant())
          r = scale(r, f.c);
        else
          fail("product of two angles is not linear");
      } else if (match("/")) {
        const Linear f = parse_primary(depth);
        if (!f.is_constant()) fail("division by an angle is not linear");
        if (f.c == 0.0) fail("division by zero");
        r = scale(r, 1.0 / f.c);
      } else {
        break;
      }
    }
    return r;
  }

  Linear parse_primary(int depth) {
    skip_ws();
    if (eof()) fail("unexpected end of expression");
    if (match("(")) {
      Linear r = parse_expr(depth + 1);
      if (!match(")")) fail("expected ')'");
      return r;
    }
    if (match("-")) return scale(parse_primary(depth + 1), -1.0);
    const char ch = s_[pos_];
    if (std::isdigit(static_cast<unsigned char>(ch)) || ch == '.') {
      double v = 0.0;
      const char* b = s_.data() + pos_;
      const auto [p, ec] = std::from_chars(b, s_.data() + s_.size(), v);
      if (ec != std::errc{} || !std::isfinite(v)) fail("bad number");
      pos_ += static_cast<std::size_t>(p - b);
      Linear r;
      r.c = v;
      return r;
    }
    const std::string_view id = peek_ident();
    if (id.empty()) fail(std::string("unexpected '") + ch + "'");
    const auto sensor = sensor_from_name(id);
    if (!sensor) fail("unknown sensor '" + std::string(id) + "'");
    pos_ += id.size();
    Linear r;
    r.a[static_cast<std::size_t>(*sensor)] = 1.0;
    return r;
  }
};

using common::trim;

constexpr std::size_t kMaxFileBytes = std::size_t{1} << 20;
// 'units' comes before the first [constraint N]; 'row' repeats, one per inequality.
constexpr common::IniOptions kIniOptions{
    .keys_before_sections = true, .repeated_keys = true, .max_file_bytes = kMaxFileBytes};

[[noreturn]] void fail_at(const std::string& origin, int line, const std::string& msg) {
  throw std::runtime_error(origin + ":" + std::to_string(line) + ": " + msg);
}

[[noreturn]] void fail_key(const std::string& origin, int line, std::string_view key,
                           std::string_view value, const std::string& msg) {
  fail_at(origin, line, "key '" + std::string(key) + "' = '" + std::string(value) + "': " + msg);
}

/// Number or a/b, as in "2/3".
bool parse_ratio(std::string_view s, double& out) {
  s = trim(s);
  const auto slash = s.find('/');
  auto num = [](std::string_view t, double& v) {
    const auto parsed = common::parse_double(t);
    if (parsed) v = *parsed;
    return parsed.has_value();
  };
  if (slash == std::string_view::npos) return num(s, out);
  double n = 0.0;
  double d = 0.0;
  if (!num(s.substr(0, slash), n) || !num(s.substr(slash + 1), d) || d == 0.0) return false;
  out = n / d;
  return std::isfinite(out);
}

}  // namespace

ConstraintSet ConstraintSet::load(const std::string& path) {
  return parse(common::read_text_file(path, kMaxFileBytes), path);
}

ConstraintSet ConstraintSet::parse(std::string_view text, const std::string& origin) {
  ConstraintSet set;
  set.origin_ = origin;
  int line_no = 0;
  bool have_units = false;
  double to_rad = std::numbers::pi / 180.0;
  bool have_dip = false;
  const common::IniFile ini = common::IniFile::parse(text, origin, kIniOptions);
  for (const common::IniSection& sec : ini.sections()) {
    int section = 0;  // current constraint number, 0 = top level
    if (!sec.name.empty()) {
      line_no = sec.line;
      const std::string_view name = sec.name;
      constexpr std::string_view kPrefix = "constraint";
      if (name.substr(0, kPrefix.size()) != kPrefix)
        fail_at(origin, line_no, "section '" + std::string(name) + "': expected [constraint N]");
      const auto k = common::parse_int(name.substr(kPrefix.size()));
      if (!k || *k < 1 || *k > kMaxConstraintNumber)
        fail_at(origin, line_no,
                "section '" + std::string(name) + "': constraint number must be 1.." +
                    std::to_string(kMaxConstraintNumber));
      if (set.has_constraint(static_cast<int>(*k)))
        fail_at(origin, line_no, "constraint " + std::to_string(*k) + " defined twice");
      set.present_ |= std::uint64_t{1} << *k;
      section = static_cast<int>(*k);
    }
    for (const common::IniEntry& entry : sec.entries) {
      line_no = entry.line;
      const std::string_view key = entry.key;
      const std::string_view value = entry.value;
      if (section == 0) {
        if (key != "units")
          fail_key(origin, line_no, key, value,
                   "unknown top-level key (expected 'units' before the first [constraint N])");
        if (value == "deg")
          to_rad = std::numbers::pi / 180.0;
        else if (value == "rad")
          to_rad = 1.0;
        else
          fail_key(origin, line_no, key, value, "expected 'deg' or 'rad'");
        have_units = true;
        continue;
      }
      if (!have_units) fail_at(origin, line_no, "'units = deg' (or rad) must come first");
      if (key == "description") {
        set.descriptions_[static_cast<std::size_t>(section)] = std::string(value);
      } else if (key == "dip_per_pip") {
        if (have_dip) fail_key(origin, line_no, key, value, "given twice");
        double r = 0.0;
        if (!parse_ratio(value, r) || r < 0.0 || r > 1.5)
          fail_key(origin, line_no, key, value, "expected a ratio in 0..1.5 (such as 2/3)");
        set.dip_per_pip_ = r;
        have_dip = true;
      } else if (key == "row") {
        std::vector<Side> sides;
        std::vector<Rel> rels;
        try {
          ExprParser(value).parse_chain(sides, rels);
        } catch (const ParseError& e) {
          fail_key(origin, line_no, key, value, e.what);
        }
        for (std::size_t r = 0; r < rels.size(); ++r) {
          // lo <= hi, with lo a single or max(), hi a single or min().
          const Side& lo = rels[r] == Rel::kLe ? sides[r] : sides[r + 1];
          const Side& hi = rels[r] == Rel::kLe ? sides[r + 1] : sides[r];
          if (lo.kind == Side::Kind::kMin)
            fail_key(origin, line_no, key, value,
                     "min() on the low side of an inequality is not convex");
          if (hi.kind == Side::Kind::kMax)
            fail_key(origin, line_no, key, value,
                     "max() on the high side of an inequality is not convex");
          for (const Linear& l : lo.items) {
            for (const Linear& h : hi.items) {
              const Linear d = add(l, h, -1.0);  // l - h <= 0
              ConstraintRow row;
              row.constraint = section;
              row.line = line_no;
              row.a = d.a;
              row.b_rad = -d.c * to_rad;
              if (d.is_constant()) {
                if (row.b_rad < 0.0)
                  fail_key(origin, line_no, key, value, "a constant inequality that never holds");
                continue;  // always true: no row
              }
              set.rows_.push_back(row);
            }
          }
        }
      } else {
        fail_key(origin, line_no, key, value,
                 "unknown key (expected description, row or dip_per_pip)");
      }
      if (set.rows_.size() > 4096) fail_at(origin, line_no, "more than 4096 rows");
    }
  }
  if (!have_units) fail_at(origin, line_no, "no 'units = deg' (or rad) line");
  if (set.rows_.empty()) fail_at(origin, line_no, "no constraint rows");
  // Rejects an empty polytope or a set the fixed-size solver cannot take (throws).
  const Projector probe(set);
  return set;
}

std::string_view ConstraintSet::description(int k) const noexcept {
  if (k < 1 || k > kMaxConstraintNumber) return {};
  return descriptions_[static_cast<std::size_t>(k)];
}

bool ConstraintSet::has_constraint(int k) const noexcept {
  return k >= 1 && k <= kMaxConstraintNumber && ((present_ >> k) & 1U) != 0;
}

std::pair<double, double> ConstraintSet::sensor_bounds_rad(Sensor s) const noexcept {
  const auto i = static_cast<std::size_t>(s);
  double lo = -std::numeric_limits<double>::infinity();
  double hi = std::numeric_limits<double>::infinity();
  for (const ConstraintRow& r : rows_) {
    bool single = r.a[i] != 0.0;
    for (std::size_t j = 0; j < kMaxSensors && single; ++j)
      if (j != i && r.a[j] != 0.0) single = false;
    if (!single) continue;
    const double v = r.b_rad / r.a[i];
    if (r.a[i] > 0.0)
      hi = std::min(hi, v);
    else
      lo = std::max(lo, v);
  }
  return {lo, hi};
}

std::pair<double, double> ConstraintSet::joint_range_rad(Joint j) const noexcept {
  const JointSource src = joint_source(j);
  double lo = 0.0;
  double hi = 0.0;
  for (std::uint8_t t = 0; t < src.terms; ++t) {
    const auto [slo, shi] = sensor_bounds_rad(src.sensor[t]);
    const double c = src.coeff[t];
    lo += c >= 0.0 ? c * slo : c * shi;
    hi += c >= 0.0 ? c * shi : c * slo;
  }
  return {lo, hi};
}

}  // namespace hapticd::hand
