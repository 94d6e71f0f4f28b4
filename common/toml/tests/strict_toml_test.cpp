// The strict TOML reader's rules, one by one: what it refuses and how the message reads.
#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>

#include "tao/strict_toml.hpp"

namespace tao::strict_toml {
namespace {

toml::table parsed(const std::string& text) {
  toml::table t;
  std::string err;
  EXPECT_TRUE(parse(text, "t.toml", "test file", &t, &err)) << err;
  return t;
}

TEST(StrictToml, NonAsciiBytesAreRefusedWithLineColumnAndByteBeforeParsing) {
  toml::table t;
  std::string err;
  EXPECT_FALSE(parse("a = 1\nb = \"\xc3\xa9\"\n", "t.toml", "test file", &t, &err));
  EXPECT_EQ(err, "t.toml:2:6: byte 0xc3: a test file is printable ASCII (tab, CR, LF allowed)");
  EXPECT_FALSE(ascii_only(std::string("x\0y", 3), "s", "scene file", &err));
  EXPECT_EQ(err, "s:1:2: byte 0x00: a scene file is printable ASCII (tab, CR, LF allowed)");
  EXPECT_TRUE(ascii_only("a = 1\t# tab\r\n", "s", "scene file", &err));
}

TEST(StrictToml, ASyntaxErrorNamesSourceLineAndColumn) {
  toml::table t;
  std::string err;
  EXPECT_FALSE(parse("a = 1\n[b\n", "t.toml", "test file", &t, &err));
  EXPECT_EQ(err.rfind("t.toml:2:", 0), 0u) << err;
  EXPECT_FALSE(parse_file("/nonexistent/x.toml", "test file", &t, &err));
  EXPECT_EQ(err, "/nonexistent/x.toml: cannot open");
  const std::string path = ::testing::TempDir() + "/strict_toml_test.toml";
  std::ofstream(path) << "k = 2.5\n";
  ASSERT_TRUE(parse_file(path, "test file", &t, &err)) << err;
  EXPECT_EQ(t["k"].value<double>(), 2.5);
  std::remove(path.c_str());
}

TEST(StrictToml, ANumberIsAnIntegerOrAFloatNeverABoolean) {
  const toml::table t = parsed("i = 3\nf = 2.5\nb = true\ns = \"1\"\n");
  double v = 0;
  EXPECT_TRUE(number(*t.get("i"), &v));
  EXPECT_EQ(v, 3.0);
  EXPECT_TRUE(number(*t.get("f"), &v));
  EXPECT_EQ(v, 2.5);
  EXPECT_FALSE(number(*t.get("b"), &v));
  EXPECT_FALSE(number(*t.get("s"), &v));
  EXPECT_EQ(type_name(*t.get("i")), "an integer");
  EXPECT_EQ(type_name(*t.get("f")), "a float");
  EXPECT_EQ(type_name(*t.get("b")), "a boolean");
}

TEST(StrictToml, TypedReadsNameTheFieldAndKeepTheFirstError) {
  const toml::table t = parsed("s = \"x\"\nf = 2.5\nv = [1, 2]\nw = [1, \"a\", 3]\nr = [0.0, nan]\nk = 1\n");
  {
    Fields f("sec.");
    double d = 7;
    EXPECT_FALSE(f.number(*t.get("s"), "s", "[N/m]", &d));
    EXPECT_EQ(f.error(), "sec.s: expected a number [N/m], got a string");
    EXPECT_EQ(d, 7);  // untouched
    EXPECT_FALSE(f.number(*t.get("s"), "later", "", &d));
    EXPECT_EQ(f.error(), "sec.s: expected a number [N/m], got a string");  // the first error stays
  }
  auto err = [&](auto read) {
    Fields f;
    read(f);
    return f.error();
  };
  double buf[3];
  const Range unit_interval{0.0, 1.0};
  EXPECT_EQ(err([&](Fields& f) { f.number(*t.get("f"), "f", "", buf, &unit_interval); }), "f: 2.5: allowed [0, 1]");
  EXPECT_EQ(err([&](Fields& f) { f.numbers(*t.get("v"), "v", 3, "[m]", buf); }), "v: expected 3 numbers, got 2");
  EXPECT_EQ(err([&](Fields& f) { f.numbers(*t.get("f"), "f", 3, "[m]", buf); }),
            "f: expected an array of 3 numbers [m], got a float");
  EXPECT_EQ(err([&](Fields& f) { f.numbers(*t.get("w"), "w", 3, "[m]", buf); }), "w[1]: expected a number [m]");
  EXPECT_EQ(err([&](Fields& f) { f.numbers(*t.get("r"), "r", 2, "", buf, &unit_interval); }), "r[1]: nan: allowed [0, 1]");
  EXPECT_EQ(err([&](Fields& f) { f.numbers(*t.get("r"), "r", 2, "", buf); }), "");  // unchecked: nan passes
  int64_t i = 0;
  EXPECT_EQ(err([&](Fields& f) { f.integer(*t.get("f"), "f", 0, 9, &i); }), "f: expected an integer, got a float");
  EXPECT_EQ(err([&](Fields& f) { f.integer(*t.get("k"), "k", 2, 9, &i); }), "k: 1: allowed 2..9");
  bool b;
  EXPECT_EQ(err([&](Fields& f) { f.boolean(*t.get("k"), "k", &b); }), "k: expected true or false, got an integer");
  static const char* const kNames[] = {"a", "b"};
  int c = -1;
  EXPECT_EQ(err([&](Fields& f) { f.choice(*t.get("s"), "s", kNames, 2, &c); }), "s: \"x\": allowed \"a\", \"b\"");
  EXPECT_EQ(err([&](Fields& f) { f.choice(*t.get("k"), "k", kNames, 2, &c); }),
            "k: expected one of \"a\", \"b\", got an integer");
  EXPECT_EQ(err([&](Fields& f) { f.table(*t.get("k"), "k"); }), "k: expected a table, got an integer");
  EXPECT_EQ(err([&](Fields& f) { f.only_keys(t, "root", {"s", "f", "v", "w", "r"}); }), "root.k: unknown key");
  EXPECT_EQ(err([&](Fields& f) { f.missing("m", "[kg]"); }), "m: missing (required, [kg])");
}

TEST(StrictToml, GoodValuesAreStored) {
  const toml::table t = parsed("v = [1, 2.5, -3]\nk = 4\nb = false\ns = \"b\"\n[sub]\nx = 1\n");
  Fields f;
  double v[3];
  const Range any;
  EXPECT_TRUE(f.numbers(*t.get("v"), "v", 3, "", v, &any));
  EXPECT_EQ(v[1], 2.5);
  EXPECT_EQ(v[2], -3.0);
  int64_t k = 0;
  EXPECT_TRUE(f.integer(*t.get("k"), "k", 0, 9, &k));
  EXPECT_EQ(k, 4);
  bool b = true;
  EXPECT_TRUE(f.boolean(*t.get("b"), "b", &b));
  EXPECT_FALSE(b);
  static const char* const kNames[] = {"a", "b"};
  int c = -1;
  EXPECT_TRUE(f.choice(*t.get("s"), "s", kNames, 2, &c));
  EXPECT_EQ(c, 1);
  ASSERT_NE(f.table(*t.get("sub"), "sub"), nullptr);
  EXPECT_TRUE(f.ok()) << f.error();
  EXPECT_EQ(key_path("", "a"), "a");
  EXPECT_EQ(key_path("x.y", "a"), "x.y.a");
}

}  // namespace
}  // namespace tao::strict_toml
