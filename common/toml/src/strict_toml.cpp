// strict_toml.cpp — the strict TOML reader (strict_toml.hpp). Runs at load time only: it may allocate.
#include "tao/strict_toml.hpp"

#include <cstdio>
#include <fstream>
#include <sstream>

namespace tao::strict_toml {

bool ascii_only(std::string_view text, const std::string& source, const char* kind, std::string* err) {
  size_t line = 1, col = 1;
  for (const char ch : text) {
    const unsigned char c = static_cast<unsigned char>(ch);
    if (c == '\n') {
      ++line;
      col = 1;
      continue;
    }
    if (c != '\t' && c != '\r' && (c < 0x20 || c > 0x7e)) {
      char buf[64];
      std::snprintf(buf, sizeof(buf), ":%zu:%zu: byte 0x%02x: a ", line, col, c);
      if (err) *err = source + buf + kind + " is printable ASCII (tab, CR, LF allowed)";
      return false;
    }
    ++col;
  }
  return true;
}

bool parse(std::string_view text, const std::string& source, const char* kind, toml::table* root, std::string* err) {
  if (!ascii_only(text, source, kind, err)) return false;
  toml::parse_result res = toml::parse(text, std::string_view(source));
  if (!res) {
    const toml::parse_error& e = res.error();
    std::ostringstream os;
    os << source << ":" << e.source().begin.line << ":" << e.source().begin.column << ": " << e.description();
    if (err) *err = os.str();
    return false;
  }
  *root = std::move(res).table();
  return true;
}

bool read_file(const std::string& path, std::string* text, std::string* err) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    if (err) *err = path + ": cannot open";
    return false;
  }
  std::ostringstream ss;
  ss << in.rdbuf();
  *text = ss.str();
  return true;
}

bool parse_file(const std::string& path, const char* kind, toml::table* root, std::string* err) {
  std::string text;
  return read_file(path, &text, err) && parse(text, path, kind, root, err);
}

bool number(const toml::node& n, double* out) {
  if (n.is_integer()) {
    *out = static_cast<double>(n.as_integer()->get());
    return true;
  }
  if (n.is_floating_point()) {
    *out = n.as_floating_point()->get();
    return true;
  }
  return false;
}

std::string type_name(const toml::node& n) {
  switch (n.type()) {
    case toml::node_type::table: return "a table";
    case toml::node_type::array: return "an array";
    case toml::node_type::string: return "a string";
    case toml::node_type::integer: return "an integer";
    case toml::node_type::floating_point: return "a float";
    case toml::node_type::boolean: return "a boolean";
    default: return "a date/time";
  }
}

std::string key_path(const std::string& where, std::string_view key) {
  return where.empty() ? std::string(key) : where + "." + std::string(key);
}

std::string quoted_list(const char* const* names, size_t count) {
  std::string s;
  for (size_t i = 0; i < count; ++i) s += std::string(i ? ", " : "") + "\"" + names[i] + "\"";
  return s;
}

namespace {
std::string format(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}
std::string with_unit(const std::string& what, const std::string& unit) { return unit.empty() ? what : what + " " + unit; }
}  // namespace

void Fields::fail(const std::string& field, const std::string& what) {
  if (error_.empty()) error_ = prefix_ + field + ": " + what;
}

bool Fields::in_range(const std::string& field, double v, const Range& range) {
  if (std::isfinite(v) && v >= range.lo && v <= range.hi) return true;
  fail(field, format(v) + ": allowed [" + format(range.lo) + ", " + format(range.hi) + "]");
  return false;
}

bool Fields::expected(const std::string& field, const std::string& what, const std::string& unit, const toml::node& n) {
  fail(field, "expected " + with_unit(what, unit) + ", got " + type_name(n));
  return false;
}

bool Fields::number(const toml::node& n, const std::string& field, const std::string& unit, double* out,
                    const Range* range) {
  double v;
  if (!strict_toml::number(n, &v)) return expected(field, "a number", unit, n);
  if (range && !in_range(field, v, *range)) return false;
  *out = v;
  return true;
}

bool Fields::numbers(const toml::node& n, const std::string& field, size_t count, const std::string& unit, double* out,
                     const Range* range) {
  const toml::array* a = n.as_array();
  if (!a) return expected(field, "an array of " + std::to_string(count) + " numbers", unit, n);
  if (a->size() != count) {
    fail(field, "expected " + std::to_string(count) + " numbers, got " + std::to_string(a->size()));
    return false;
  }
  for (size_t i = 0; i < count; ++i) {
    const std::string fi = field + "[" + std::to_string(i) + "]";
    if (!strict_toml::number(*a->get(i), &out[i])) {
      fail(fi, "expected " + with_unit("a number", unit));
      return false;
    }
    if (range && !in_range(fi, out[i], *range)) return false;
  }
  return true;
}

bool Fields::integer(const toml::node& n, const std::string& field, int64_t lo, int64_t hi, int64_t* out) {
  if (!n.is_integer()) return expected(field, "an integer", "", n);
  const int64_t v = n.as_integer()->get();
  if (v < lo || v > hi) {
    fail(field, std::to_string(v) + ": allowed " + std::to_string(lo) + ".." + std::to_string(hi));
    return false;
  }
  *out = v;
  return true;
}

bool Fields::boolean(const toml::node& n, const std::string& field, bool* out) {
  if (!n.is_boolean()) return expected(field, "true or false", "", n);
  *out = n.as_boolean()->get();
  return true;
}

bool Fields::string(const toml::node& n, const std::string& field, std::string* out) {
  if (!n.is_string()) return expected(field, "a string", "", n);
  *out = n.as_string()->get();
  return true;
}

bool Fields::choice(const toml::node& n, const std::string& field, const char* const* names, size_t count, int* out) {
  const std::string allowed = quoted_list(names, count);
  if (!n.is_string()) return expected(field, "one of " + allowed, "", n);
  const std::string& v = n.as_string()->get();
  for (size_t i = 0; i < count; ++i)
    if (v == names[i]) {
      *out = static_cast<int>(i);
      return true;
    }
  fail(field, "\"" + v + "\": allowed " + allowed);
  return false;
}

const toml::table* Fields::table(const toml::node& n, const std::string& field) {
  if (!n.is_table()) {
    expected(field, "a table", "", n);
    return nullptr;
  }
  return n.as_table();
}

bool Fields::only_keys(const toml::table& t, const std::string& where, const std::set<std::string>& allowed) {
  for (const auto& [k, v] : t) {
    (void)v;
    if (!allowed.count(std::string(k.str()))) {
      fail(key_path(where, k.str()), "unknown key");
      return false;
    }
  }
  return true;
}

}  // namespace tao::strict_toml
