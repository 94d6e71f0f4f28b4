// The TOML loader: the default file, every field required, messages that name the field and its range,
// overrides, damping by ratio, types, unknown keys, parse errors.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

#include "tao/config.h"

namespace {

std::string DefaultText() {
  std::ifstream f(TAO_CONFIG_DIR "/default.toml");
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

struct Result {
  int rc;
  tao_config_t cfg;
  std::string err;
};

Result Load(const std::string &text) {
  Result r;
  char err[512] = "";
  r.rc = tao_config_load_string(text.data(), text.size(), "test.toml", &r.cfg, err, sizeof(err));
  r.err = err;
  return r;
}

// Replace the first line starting with `key =` after the `[section]` header.
std::string SetKey(std::string text, const std::string &section, const std::string &key, const std::string &value) {
  const size_t sec = text.find("[" + section + "]");
  EXPECT_NE(sec, std::string::npos) << section;
  const size_t k = text.find("\n" + key + " =", sec);
  EXPECT_NE(k, std::string::npos) << key;
  const size_t end = text.find('\n', k + 1);
  return text.substr(0, k + 1) + key + " = " + value + text.substr(end);
}

TEST(Config, DefaultFileLoadsBothArmsWithTheValuesWritten) {
  tao_config_t cfg;
  char err[512];
  ASSERT_EQ(tao_config_load_file(TAO_CONFIG_DIR "/default.toml", &cfg, err, sizeof(err)), 0) << err;
  EXPECT_EQ(cfg.dt, 0.001);
  EXPECT_EQ(cfg.arm_enabled[TAO_ARM_RIGHT], 1);
  EXPECT_EQ(cfg.arm_enabled[TAO_ARM_LEFT], 1);
  const tao_core_params_t &p = cfg.arm[TAO_ARM_RIGHT];
  EXPECT_EQ(p.tool, TAO_TOOL_ERASER);
  EXPECT_EQ(cfg.arm[TAO_ARM_LEFT].tool, TAO_TOOL_GRIPPER);
  EXPECT_EQ(p.ctrl_frame, TAO_FRAME_TOOL);
  EXPECT_EQ(p.gate.eta, 0.5);
  EXPECT_EQ(p.admittance.D[0], 150.0);
  EXPECT_EQ(p.refproc.poly_degree, 5u);
  EXPECT_EQ(p.safety.q_max[3], 1.43);
  // tool_mass = "urdf": the URDF's inertial of the mounted tool, exactly
  tao_kin_chain_t chain;
  ASSERT_EQ(tao_kin_chain_init(&chain, TAO_ARM_RIGHT, TAO_TOOL_ERASER), TAO_KIN_OK);
  EXPECT_EQ(p.ftcomp.tool_mass, chain.tool_inertial.mass);
  EXPECT_GT(p.ftcomp.tool_mass, 0.0);
  EXPECT_EQ(p.ftcomp.tool_com_sensor[2], chain.tool_inertial.com[2]);
  char msg[256];
  EXPECT_EQ(tao_core_params_check(&p, msg, sizeof(msg)), 0) << msg;
}

// Every `key = value` line of the default file is required: deleting any one fails, naming that key. Except a key
// added after record logs existed, whose absence means the behaviour those logs were made with (a replay loads the
// recorded config): refproc.transition_limit ("jump").
TEST(Config, EveryFieldIsRequiredAndItsAbsenceIsNamed) {
  const std::string text = DefaultText();
  std::istringstream in(text);
  std::string line;
  std::vector<std::string> lines;
  while (std::getline(in, line)) lines.push_back(line);
  const std::regex kv(R"(^([A-Za-z_]+) = )");
  int checked = 0;
  std::string section;
  for (size_t i = 0; i < lines.size(); ++i) {
    if (!lines[i].empty() && lines[i][0] == '[') section = lines[i];
    std::smatch m;
    if (!std::regex_search(lines[i], m, kv)) continue;
    if (m[1] == "recovery") continue;  // the one optional key (absent = "paper"): its own test below
    if (m[1] == "transition_limit") {
      std::string cut;
      for (size_t j = 0; j < lines.size(); ++j)
        if (j != i) cut += lines[j] + "\n";
      tao_config_t cfg;
      char err[512];
      ASSERT_EQ(tao_config_load_string(cut.data(), cut.size(), "<cut>", &cfg, err, sizeof err), 0) << err;
      EXPECT_EQ(cfg.arm[0].refproc.transition_peaks, 0);  // absent: "jump"
      continue;
    }
    std::string cut;
    for (size_t j = 0; j < lines.size(); ++j)
      if (j != i) cut += lines[j] + "\n";
    const Result r = Load(cut);
    EXPECT_EQ(r.rc, -1) << "deleting " << section << " " << m[1] << " was accepted";
    EXPECT_NE(r.err.find(m[1].str()), std::string::npos) << r.err;
    ++checked;
  }
  EXPECT_GT(checked, 40);
}

// gate.recovery: "c2" in the default file; absent = "paper" (the only recovery before the key existed, so older
// configs and the config text of older record logs keep the behaviour they ran with); anything else is named.
TEST(Config, GateRecoveryIsC2ByDefaultPaperWhenAbsentAndOtherwiseAnError) {
  const std::string text = DefaultText();
  Result r = Load(text);
  ASSERT_EQ(r.rc, 0) << r.err;
  EXPECT_EQ(r.cfg.arm[TAO_ARM_RIGHT].gate.recovery, TAO_GATE_RECOVERY_C2);
  const size_t k = text.find("\nrecovery = ");
  ASSERT_NE(k, std::string::npos);
  r = Load(text.substr(0, k + 1) + text.substr(text.find('\n', k + 1) + 1));
  ASSERT_EQ(r.rc, 0) << r.err;
  EXPECT_EQ(r.cfg.arm[TAO_ARM_RIGHT].gate.recovery, TAO_GATE_RECOVERY_PAPER);
  EXPECT_EQ(r.cfg.arm[TAO_ARM_LEFT].gate.recovery, TAO_GATE_RECOVERY_PAPER);
  r = Load(SetKey(text, "common.gate", "recovery", "\"paper\""));
  EXPECT_EQ(r.cfg.arm[TAO_ARM_LEFT].gate.recovery, TAO_GATE_RECOVERY_PAPER);
  r = Load(SetKey(text, "common.gate", "recovery", "\"smooth\""));
  EXPECT_EQ(r.rc, -1);
  EXPECT_NE(r.err.find("gate.recovery"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("\"c2\""), std::string::npos) << r.err;
  r = Load(text + "\n[arm.left.gate]\nrecovery = \"paper\"\n");
  ASSERT_EQ(r.rc, 0) << r.err;
  EXPECT_EQ(r.cfg.arm[TAO_ARM_LEFT].gate.recovery, TAO_GATE_RECOVERY_PAPER);
  EXPECT_EQ(r.cfg.arm[TAO_ARM_RIGHT].gate.recovery, TAO_GATE_RECOVERY_C2);
}

TEST(Config, OutOfRangeValuesAreNamedWithTheAllowedRange) {
  const std::string t = DefaultText();
  Result r = Load(SetKey(t, "common.gate", "eta", "1.5"));
  EXPECT_EQ(r.rc, -1);
  EXPECT_NE(r.err.find("arm.right.gate.eta = 1.5: allowed (0, 1]"), std::string::npos) << r.err;
  r = Load(SetKey(t, "common.admittance", "M", "[2.0, 2.0, -2.0, 0.05, 0.05, 0.05]"));
  EXPECT_NE(r.err.find("admittance.M[2] = -2"), std::string::npos) << r.err;
  r = Load(SetKey(t, "common.safety", "qd_max", "[2.0, 2.0, 2.0, 2.0, 2.0, 2.0, 9.0]"));
  EXPECT_NE(r.err.find("safety.qd_max[6] = 9: allowed (0, 3.14]"), std::string::npos) << r.err;
  r = Load(SetKey(t, "common.ftcomp", "lpf_cutoff_hz", "nan"));
  EXPECT_NE(r.err.find("ftcomp.lpf_cutoff_hz = nan"), std::string::npos) << r.err;
  r = Load(SetKey(t, "common.refproc", "poly_degree", "9"));
  EXPECT_NE(r.err.find("refproc.poly_degree: 9: allowed 1..7"), std::string::npos) << r.err;
  r = Load(SetKey(t, "global", "dt", "0.5"));
  EXPECT_NE(r.err.find("global.dt"), std::string::npos) << r.err;
  EXPECT_EQ(r.cfg.arm_enabled[0], 0);  // a failed load leaves nothing half-filled
}

TEST(Config, WrongTypesSizesUnknownKeysAndParseErrorsAreErrors) {
  const std::string t = DefaultText();
  Result r = Load(SetKey(t, "common.gate", "eta", "\"high\""));
  EXPECT_NE(r.err.find("gate.eta: expected a number"), std::string::npos) << r.err;
  r = Load(SetKey(t, "common.admittance", "K", "[1.0, 2.0]"));
  EXPECT_NE(r.err.find("admittance.K: expected 6 numbers, got 2"), std::string::npos) << r.err;
  r = Load(SetKey(t, "arm.right", "tool", "\"spoon\""));
  EXPECT_NE(r.err.find("arm.right.tool: \"spoon\": allowed"), std::string::npos) << r.err;
  r = Load(t + "\n[common.gate2]\neta = 1\n");
  EXPECT_NE(r.err.find("unknown key common.gate2"), std::string::npos) << r.err;
  r = Load(t + "\n[arm.left.gate]\netaa = 0.5\n");
  EXPECT_NE(r.err.find("unknown key arm.left.gate.etaa"), std::string::npos) << r.err;
  r = Load(t + "\n[arm.middle]\ntool = \"none\"\n");
  EXPECT_NE(r.err.find("unknown key arm.middle"), std::string::npos) << r.err;
  r = Load("[global]\ndt = 0.001\narms = [\"right\"\n");
  EXPECT_EQ(r.rc, -1);
  EXPECT_NE(r.err.find("test.toml:"), std::string::npos) << r.err;  // file:line:col
  r = Load("");
  EXPECT_NE(r.err.find("[global]"), std::string::npos) << r.err;
  // non-ASCII (here the bytes fuzz_config found to drive toml++ 3.3.0 into __builtin_unreachable) is refused
  r = Load(std::string("\xef\xbb\x86\0\0", 5) + t);
  EXPECT_NE(r.err.find("test.toml:1:1: byte 0xef"), std::string::npos) << r.err;
  r = Load(SetKey(t, "common.gate", "eta", "0.5 # \xc2\xb5"));
  EXPECT_NE(r.err.find("printable ASCII"), std::string::npos) << r.err;
  tao_config_t cfg;
  char err[256];
  EXPECT_EQ(tao_config_load_file("/nonexistent/x.toml", &cfg, err, sizeof(err)), -1);
  EXPECT_NE(std::string(err).find("cannot open"), std::string::npos);
}

TEST(Config, ArmTablesOverrideCommonAndOnlyListedArmsAreRead) {
  std::string t = DefaultText() + "\n[arm.left.gate]\neta = 0.7\n";
  Result r = Load(t);
  ASSERT_EQ(r.rc, 0) << r.err;
  EXPECT_EQ(r.cfg.arm[TAO_ARM_LEFT].gate.eta, 0.7);
  EXPECT_EQ(r.cfg.arm[TAO_ARM_RIGHT].gate.eta, 0.5);
  r = Load(SetKey(DefaultText(), "global", "arms", "[\"left\"]"));
  ASSERT_EQ(r.rc, 0) << r.err;
  EXPECT_EQ(r.cfg.arm_enabled[TAO_ARM_RIGHT], 0);
  EXPECT_EQ(r.cfg.arm_enabled[TAO_ARM_LEFT], 1);
  r = Load(SetKey(DefaultText(), "global", "arms", "[\"left\", \"left\"]"));
  EXPECT_NE(r.err.find("twice"), std::string::npos) << r.err;
}

TEST(Config, DampingAsARatioGivesTwoZetaRootMK) {
  std::string t = SetKey(DefaultText(), "common.admittance", "D", "[0.0]");
  t = t.replace(t.find("D = [0.0]"), 9, "zeta = [1.0, 0.5, 2.0, 1.0, 1.0, 0.7]");
  Result r = Load(t);
  ASSERT_EQ(r.rc, 0) << r.err;
  const tao_admittance_params_t &a = r.cfg.arm[0].admittance;
  EXPECT_DOUBLE_EQ(a.D[1], 2.0 * 0.5 * std::sqrt(a.M[1] * a.K[1]));
  EXPECT_DOUBLE_EQ(a.D[5], 2.0 * 0.7 * std::sqrt(a.M[5] * a.K[5]));
  // a ratio needs stiffness on that axis
  Result z = Load(SetKey(t, "common.admittance", "K", "[100.0, 0.0, 100.0, 5.0, 5.0, 5.0]"));
  EXPECT_NE(z.err.find("admittance.zeta[1]: a damping ratio needs K > 0"), std::string::npos) << z.err;
  // not both
  Result both = Load(t + "\n[arm.right.admittance]\nD = [1.0, 1.0, 1.0, 1.0, 1.0, 1.0]\n");
  EXPECT_NE(both.err.find("either D or zeta"), std::string::npos) << both.err;
}

TEST(Config, ExplicitToolMassOverridesTheUrdf) {
  const Result r = Load(SetKey(DefaultText(), "common.ftcomp", "tool_mass", "0.31"));
  ASSERT_EQ(r.rc, 0) << r.err;
  EXPECT_EQ(r.cfg.arm[0].ftcomp.tool_mass, 0.31);
  const Result bad = Load(SetKey(DefaultText(), "common.ftcomp", "tool_mass", "\"cad\""));
  EXPECT_NE(bad.err.find("ftcomp.tool_mass: a string must be \"urdf\""), std::string::npos) << bad.err;
}

}  // namespace
