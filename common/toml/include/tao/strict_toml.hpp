// strict_toml.hpp — the project's one strict TOML reader on toml++ 3.3 (header-only, no exceptions): the rules
// every file we read follows (firmware config, scene files), so a file is refused the same way wherever it goes.
//   - text: printable ASCII plus tab, CR, LF, checked before toml++ sees it (its 3.3.0 Unicode whitespace tables
//     reach __builtin_unreachable on some non-ASCII input: found by fuzz_config, UB in every build);
//   - syntax errors: "<source>:<line>:<col>: <what toml++ says>";
//   - types: a number is an integer or a float, never a boolean; a count is an integer, never a float;
//   - messages name the key path: "<prefix><field>: <problem>", the first error wins.
// What absent keys mean (required, or a default) and which keys a table may hold is each reader's policy:
// firmware/config/src/config.cpp (every field required, [arm.*] over [common]), sim_ode/src/scene.cpp
// (every field optional with a documented default, ranges checked here).
//
// Include this header instead of <toml++/toml.h>: every translation unit of a program must see toml++ with the
// same configuration (one definition rule), and this is where it is set.
#pragma once
#ifdef TOML_LIB_MAJOR
#error "include tao/strict_toml.hpp instead of <toml++/toml.h>: toml++'s configuration is set here"
#endif
#define TOML_EXCEPTIONS 0
#define TOML_ENABLE_FORMATTERS 0
// toml++ 3.3.0 asserts (debug builds) on some malformed headers such as "[,common.gate]" that its release build
// reports as parse errors (found by test_config_mutation). Keep the release behaviour in every build: the input
// is rejected with a message, and ASan/UBSan still watch the parser's memory.
#define TOML_ASSERT(expr) static_cast<void>(0)
#include <toml++/toml.h>

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <set>
#include <string>
#include <string_view>

namespace tao::strict_toml {

// Printable ASCII plus tab, CR, LF; else "<source>:<line>:<col>: byte 0x..: a <kind> is printable ASCII
// (tab, CR, LF allowed)" (kind: "config file", "scene file").
bool ascii_only(std::string_view text, const std::string& source, const char* kind, std::string* err);
// ascii_only, then toml++; on a syntax error "<source>:<line>:<col>: <description>".
bool parse(std::string_view text, const std::string& source, const char* kind, toml::table* root, std::string* err);
// The whole file; "<path>: cannot open" if it cannot be read.
bool read_file(const std::string& path, std::string* text, std::string* err);
// read_file + parse.
bool parse_file(const std::string& path, const char* kind, toml::table* root, std::string* err);

// An integer or a float as a double; false for anything else (booleans included).
bool number(const toml::node& n, double* out);
// "an integer", "a float", "a string", "a boolean", "an array", "a table", "a date/time": for messages.
std::string type_name(const toml::node& n);
// The key path of `key` inside `where`: "where.key", or "key" at the root (where empty).
std::string key_path(const std::string& where, std::string_view key);
// "\"a\", \"b\", \"c\"": the allowed strings of a choice, for messages.
std::string quoted_list(const char* const* names, size_t count);

// Closed range [lo, hi] a number must lie in; a checked number must also be finite.
struct Range {
  double lo = -HUGE_VAL;
  double hi = HUGE_VAL;
};

// Typed reads of present nodes with one message style; keeps the first error as "<prefix><field>: <problem>".
// Each read returns true when it stored the value, false (and the error, if it is the first) otherwise.
// `unit` goes into messages after the expected type ("expected a number [N/m], got a string"); may be "".
class Fields {
 public:
  explicit Fields(std::string prefix = {}) : prefix_(std::move(prefix)) {}
  bool ok() const { return error_.empty(); }
  const std::string& error() const { return error_; }
  void fail(const std::string& field, const std::string& what);
  // "missing (required, <expected>)"
  void missing(const std::string& field, const std::string& expected) { fail(field, "missing (required, " + expected + ")"); }

  // A number; with `range` also finite and within it ("<field>: <value>: allowed [lo, hi]").
  bool number(const toml::node& n, const std::string& field, const std::string& unit, double* out,
              const Range* range = nullptr);
  // An array of exactly `count` numbers (each element as number()).
  bool numbers(const toml::node& n, const std::string& field, size_t count, const std::string& unit, double* out,
               const Range* range = nullptr);
  // An integer within [lo, hi] ("<field>: <value>: allowed lo..hi").
  bool integer(const toml::node& n, const std::string& field, int64_t lo, int64_t hi, int64_t* out);
  bool boolean(const toml::node& n, const std::string& field, bool* out);
  bool string(const toml::node& n, const std::string& field, std::string* out);
  // One of `names` (its index in *out): "<field>: \"x\": allowed \"a\", \"b\"".
  bool choice(const toml::node& n, const std::string& field, const char* const* names, size_t count, int* out);
  // A table (nullptr otherwise, with "expected a table").
  const toml::table* table(const toml::node& n, const std::string& field);
  // Every key of t is in `allowed`; else "<where>.<key>: unknown key".
  bool only_keys(const toml::table& t, const std::string& where, const std::set<std::string>& allowed);

 private:
  bool expected(const std::string& field, const std::string& what, const std::string& unit, const toml::node& n);
  bool in_range(const std::string& field, double v, const Range& range);
  std::string prefix_;
  std::string error_;
};

}  // namespace tao::strict_toml
