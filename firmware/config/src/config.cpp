// config.cpp — TOML -> tao_config_t, every field validated (see tao/config.h). Runs at init only: it may
// allocate (toml++ builds a DOM); nothing here is on the 1 kHz path. The TOML rules themselves (ASCII only,
// what a number is, the messages) are the project's strict reader, common/toml (tao/strict_toml.hpp).
#include "tao/config.h"

#include <cmath>
#include <cstdio>
#include <cstring>
#include <map>
#include <set>
#include <string>
#include <string_view>

#include "tao/strict_toml.hpp"

namespace {

namespace st = tao::strict_toml;

// One arm's view: a stage key is looked up in [arm.<name>.<stage>] first, then in [common.<stage>]. Every
// field is required.
class Reader {
 public:
  Reader(const toml::table *arm, const toml::table *common, std::string prefix)
      : arm_(arm), common_(common), fields_(std::move(prefix)) {}

  bool ok() const { return fields_.ok(); }
  const std::string &error() const { return fields_.error(); }
  void fail(const std::string &field, const std::string &what) { fields_.fail(field, what); }

  const toml::node *find(const char *section, const char *key) {
    used_[section].insert(key);
    for (const toml::table *root : {arm_, common_}) {
      if (!root) continue;
      const toml::node *sec = section[0] ? root->get(section) : root;
      if (!sec || !sec->is_table()) continue;
      const toml::node *n = sec->as_table()->get(key);
      if (n) return n;
    }
    return nullptr;
  }

  static std::string field(const char *section, const char *key) {
    return section[0] ? std::string(section) + "." + key : std::string(key);
  }

  // A required number.
  void num(const char *section, const char *key, double *out, const char *unit) {
    const toml::node *n = find(section, key);
    if (!n) return fields_.missing(field(section, key), unit);
    fields_.number(*n, field(section, key), unit, out);
  }

  // A required array of exactly `count` numbers.
  void vec(const char *section, const char *key, double *out, int count, const char *unit) {
    const toml::node *n = find(section, key);
    const std::string f = field(section, key);
    if (!n) return fields_.missing(f, std::to_string(count) + " numbers " + unit);
    fields_.numbers(*n, f, static_cast<size_t>(count), unit, out);
  }

  // A required integer in [lo, hi].
  void integer(const char *section, const char *key, int64_t lo, int64_t hi, int64_t *out) {
    const toml::node *n = find(section, key);
    const std::string f = field(section, key);
    if (!n) return fields_.missing(f, "integer " + std::to_string(lo) + ".." + std::to_string(hi));
    fields_.integer(*n, f, lo, hi, out);
  }

  // A required string out of `names` (index returned).
  void choice(const char *section, const char *key, const char *const *names, int count, int *out) {
    const toml::node *n = find(section, key);
    const std::string f = field(section, key);
    if (!n) return fields_.missing(f, "one of " + st::quoted_list(names, static_cast<size_t>(count)));
    fields_.choice(*n, f, names, static_cast<size_t>(count), out);
  }

  // Every key present in a section this reader knows must have been read.
  void reject_unknown(const toml::table *root, const char *where, const std::set<std::string> &sections) {
    if (!root || !ok()) return;
    for (auto &&[k, v] : *root) {
      const std::string key(k.str());
      if (v.is_table() && sections.count(key)) {
        for (auto &&[k2, v2] : *v.as_table()) {
          (void)v2;
          if (!used_[key].count(std::string(k2.str())))
            return fail("", std::string("unknown key ") + where + "." + key + "." + std::string(k2.str()));
        }
      } else if (!used_[""].count(key)) {
        return fail("", std::string("unknown key ") + where + "." + key);
      }
    }
  }

 private:
  const toml::table *arm_;
  const toml::table *common_;
  st::Fields fields_;
  std::map<std::string, std::set<std::string>> used_;
};

const char *const kArmNames[TAO_ARM_COUNT] = {"right", "left"};
const char *const kToolNames[TAO_TOOL_COUNT] = {"none", "gripper", "peeler", "eraser", "knife"};
const char *const kFrameNames[TAO_FRAME_COUNT] = {"flange", "sensor", "tool"};
const char *const kRecoveryNames[TAO_GATE_RECOVERY_COUNT] = {"paper", "c2"};
const std::set<std::string> kStages = {"ftcomp", "admittance", "gate", "refproc", "safety", "dls"};

void copy_err(char *err, size_t len, const std::string &s) {
  if (err && len) std::snprintf(err, len, "%s", s.c_str());
}

// One arm: read every field, then range-check with the core's own check.
bool read_arm(const toml::table *arm_tbl, const toml::table *common, tao_arm_t arm, double dt,
              tao_core_params_t *p, std::string *error) {
  const std::string prefix = std::string("arm.") + kArmNames[arm] + ".";
  Reader r(arm_tbl, common, prefix);
  std::memset(p, 0, sizeof(*p));
  p->dt = dt;
  p->arm = arm;
  int tool = 0, frame = 0;
  r.choice("", "tool", kToolNames, TAO_TOOL_COUNT, &tool);
  r.choice("", "ctrl_frame", kFrameNames, TAO_FRAME_COUNT, &frame);
  p->tool = static_cast<tao_tool_t>(tool);
  p->ctrl_frame = static_cast<tao_frame_t>(frame);

  // ftcomp: the carried mass either calibrated numbers or, explicitly, "urdf"
  tao_kin_chain_t chain;
  const bool have_chain = r.ok() && tao_kin_chain_init(&chain, arm, p->tool) == TAO_KIN_OK;
  tao_ftcomp_params_t &f = p->ftcomp;
  r.vec("ftcomp", "bias_sensor", f.bias_sensor, 6, "[N, Nm]");
  for (const char *key : {"tool_mass", "tool_com_sensor"}) {
    const toml::node *n = r.find("ftcomp", key);
    const bool mass = key[5] == 'm';
    if (n && n->is_string()) {
      if (n->as_string()->get() != "urdf") {
        r.fail(std::string("ftcomp.") + key, "a string must be \"urdf\" (or give the number(s))");
      } else if (have_chain) {
        if (mass)
          f.tool_mass = chain.tool_inertial.mass;
        else
          std::memcpy(f.tool_com_sensor, chain.tool_inertial.com, sizeof(f.tool_com_sensor));
      }
    } else if (mass) {
      r.num("ftcomp", key, &f.tool_mass, "[kg] or \"urdf\"");
    } else {
      r.vec("ftcomp", key, f.tool_com_sensor, 3, "[m] or \"urdf\"");
    }
  }
  r.vec("ftcomp", "gravity_base", f.gravity_base, 3, "[m/s^2]");
  r.num("ftcomp", "lpf_cutoff_hz", &f.lpf_cutoff_hz, "[Hz]");
  int64_t rz = 0;
  r.integer("ftcomp", "rezero_samples", 1, 100000, &rz);
  f.rezero_samples = static_cast<uint32_t>(rz);

  // admittance: D or zeta, exactly one
  tao_admittance_params_t &a = p->admittance;
  r.vec("admittance", "M", a.M, 6, "[kg, kg m^2]");
  r.vec("admittance", "K", a.K, 6, "[N/m, Nm/rad]");
  const bool has_D = r.find("admittance", "D") != nullptr, has_zeta = r.find("admittance", "zeta") != nullptr;
  if (has_D && has_zeta) {
    r.fail("admittance", "give either D or zeta, not both");
  } else if (has_zeta) {
    double zeta[6] = {0};
    r.vec("admittance", "zeta", zeta, 6, "[-]");
    for (int i = 0; r.ok() && i < 6; ++i) {
      if (!(zeta[i] > 0.0 && zeta[i] <= 100.0) || !std::isfinite(zeta[i]))
        r.fail("admittance.zeta[" + std::to_string(i) + "]", std::to_string(zeta[i]) + ": allowed (0, 100]");
      else if (!(a.K[i] > 0.0))
        r.fail("admittance.zeta[" + std::to_string(i) + "]", "a damping ratio needs K > 0 on that axis; give D instead");
      else
        a.D[i] = tao_admittance_damping_from_ratio(a.M[i], a.K[i], zeta[i]);
    }
  } else {
    r.vec("admittance", "D", a.D, 6, "[N s/m, Nm s/rad] (or zeta)");
  }
  double sel[6] = {0};
  r.vec("admittance", "selection", sel, 6, "[0 or 1]");
  for (int i = 0; i < 6; ++i) {
    if (r.ok() && sel[i] != 0.0 && sel[i] != 1.0)
      r.fail("admittance.selection[" + std::to_string(i) + "]", "allowed 0 or 1");
    a.selection[i] = sel[i] == 1.0 ? 1 : 0;
  }
  r.vec("admittance", "vel_max", a.vel_max, 6, "[m/s, rad/s]");
  r.vec("admittance", "offset_max", a.offset_max, 6, "[m, rad]");
  r.num("admittance", "k_track", &a.k_track, "[1/s]");

  r.num("gate", "eta", &p->gate.eta, "[-]");
  r.num("gate", "hysteresis", &p->gate.hysteresis, "[-]");
  r.num("gate", "blend_time", &p->gate.blend_time, "[s]");
  // Optional, the one optional key: absent = "paper", the only recovery before the key existed, so an older config
  // (and the config text inside an older record log, which tao_replay parses) keeps the behaviour it ran with.
  int recovery = TAO_GATE_RECOVERY_PAPER;
  if (r.find("gate", "recovery")) r.choice("gate", "recovery", kRecoveryNames, TAO_GATE_RECOVERY_COUNT, &recovery);
  p->gate.recovery = recovery;

  r.num("refproc", "ref_rate_hz", &p->refproc.ref_rate_hz, "[Hz]");
  int64_t deg = 0;
  r.integer("refproc", "poly_degree", 1, TAO_REFPROC_MAX_DEGREE, &deg);
  p->refproc.poly_degree = static_cast<uint32_t>(deg);
  r.num("refproc", "transition_time", &p->refproc.transition_time, "[s]");
  r.num("refproc", "force_blend_time", &p->refproc.force_blend_time, "[s]");
  // "peaks" or "jump" (tao/refproc.h); absent = "jump", the rule of the configs recorded before it existed
  static const char *const kTransitionLimits[] = {"jump", "peaks"};
  int transition_limit = 0;
  if (r.find("refproc", "transition_limit")) r.choice("refproc", "transition_limit", kTransitionLimits, 2, &transition_limit);
  p->refproc.transition_peaks = transition_limit;

  tao_safety_params_t &s = p->safety;
  r.vec("safety", "q_min", s.q_min, TAO_KIN_NJ, "[rad]");
  r.vec("safety", "q_max", s.q_max, TAO_KIN_NJ, "[rad]");
  r.vec("safety", "qd_max", s.qd_max, TAO_KIN_NJ, "[rad/s]");
  r.vec("safety", "qdd_max", s.qdd_max, TAO_KIN_NJ, "[rad/s^2]");
  r.num("safety", "q_meas_margin", &s.q_meas_margin, "[rad]");
  r.num("safety", "force_max", &s.force_max, "[N]");
  r.num("safety", "torque_max", &s.torque_max, "[Nm]");
  r.num("safety", "chunk_stale_s", &s.chunk_stale_s, "[s]");
  r.num("safety", "feedback_timeout_s", &s.feedback_timeout_s, "[s]");

  r.num("dls", "lambda_max", &p->dls.lambda_max, "[-]");
  r.num("dls", "sigma_threshold", &p->dls.sigma_threshold, "[-]");
  r.num("dls", "k_posture", &p->dls.k_posture, "[1/s]");
  r.vec("dls", "q_posture", p->dls.q_posture, TAO_KIN_NJ, "[rad]");
  r.num("dls", "k_limit", &p->dls.k_limit, "[1/s]");
  r.num("dls", "qd_max", &p->dls.qd_max, "[rad/s]");

  r.reject_unknown(arm_tbl, (std::string("arm.") + kArmNames[arm]).c_str(), kStages);
  r.reject_unknown(common, "common", kStages);
  if (!r.ok()) {
    *error = r.error();
    return false;
  }
  char msg[256];
  if (tao_core_params_check(p, msg, sizeof(msg)) != 0) {
    *error = prefix + msg;
    return false;
  }
  return true;
}

int load(std::string_view text, const char *source, tao_config_t *cfg, char *err, size_t err_len) {
  std::memset(cfg, 0, sizeof(*cfg));
  const std::string src = source ? source : "<string>";
  toml::table root;
  std::string parse_err;
  if (!st::parse(text, src, "config file", &root, &parse_err)) {
    copy_err(err, err_len, parse_err);
    return -1;
  }
  auto fail = [&](const std::string &m) {
    std::memset(cfg, 0, sizeof(*cfg));
    copy_err(err, err_len, src + ": " + m);
    return -1;
  };
  static const std::set<std::string> kTop = {"global", "common", "arm", "io", "sim", "policy", "hil"};
  for (auto &&[k, v] : root) {
    (void)v;
    if (!kTop.count(std::string(k.str()))) return fail("unknown top-level key " + std::string(k.str()));
  }
  const toml::table *global = root["global"].as_table();
  if (!global) return fail("global: missing table [global] (dt, arms)");
  for (auto &&[k, v] : *global) {
    (void)v;
    if (k.str() != "dt" && k.str() != "arms") return fail("unknown key global." + std::string(k.str()));
  }
  const toml::node *dt_n = global->get("dt");
  double dt = 0.0;
  if (!dt_n || !st::number(*dt_n, &dt)) return fail("global.dt: missing or not a number (control period [s])");
  if (!(dt >= 1e-4 && dt <= 1e-2)) return fail("global.dt = " + std::to_string(dt) + ": allowed [0.0001, 0.01]");
  const toml::array *arms = global->get_as<toml::array>("arms");
  if (!arms || arms->empty()) return fail("global.arms: missing (a non-empty list of \"right\", \"left\")");
  for (const toml::node &n : *arms) {
    int which = -1;
    if (n.is_string())
      for (int i = 0; i < TAO_ARM_COUNT; ++i)
        if (n.as_string()->get() == kArmNames[i]) which = i;
    if (which < 0) return fail("global.arms: entries must be \"right\" or \"left\"");
    if (cfg->arm_enabled[which]) return fail(std::string("global.arms: \"") + kArmNames[which] + "\" twice");
    cfg->arm_enabled[which] = 1;
  }
  const toml::table *common = root["common"].as_table();
  if (root.get("common") && !common) return fail("common: must be a table");
  std::string error;
  const toml::table *arm_root = root["arm"].as_table();
  if (root.get("arm") && !arm_root) return fail("arm: must be a table of arms");
  if (arm_root)
    for (auto &&[k, v] : *arm_root) {
      bool known = false;
      for (int i = 0; i < TAO_ARM_COUNT; ++i) known |= k.str() == kArmNames[i];
      if (!known || !v.is_table()) return fail("unknown key arm." + std::string(k.str()) + " (allowed: right, left)");
    }
  cfg->dt = dt;
  for (int i = 0; i < TAO_ARM_COUNT; ++i) {
    if (!cfg->arm_enabled[i]) continue;
    const toml::table *arm_tbl = arm_root ? arm_root->get_as<toml::table>(kArmNames[i]) : nullptr;
    if (!arm_tbl) return fail(std::string("arm.") + kArmNames[i] + ": missing table (listed in global.arms)");
    if (!read_arm(arm_tbl, common, static_cast<tao_arm_t>(i), dt, &cfg->arm[i], &error)) return fail(error);
  }
  return 0;
}

}  // namespace

extern "C" int tao_config_load_string(const char *text, size_t len, const char *source_name, tao_config_t *cfg,
                                      char *err, size_t err_len) {
  if (!cfg) return -1;
  if (!text) {
    std::memset(cfg, 0, sizeof(*cfg));
    copy_err(err, err_len, "no text");
    return -1;
  }
  return load(std::string_view(text, len), source_name, cfg, err, err_len);
}

extern "C" int tao_config_load_file(const char *path, tao_config_t *cfg, char *err, size_t err_len) {
  if (!cfg) return -1;
  std::memset(cfg, 0, sizeof(*cfg));
  if (!path) {
    copy_err(err, err_len, "(null): cannot open");
    return -1;
  }
  std::string text, read_err;
  if (!st::read_file(path, &text, &read_err)) {
    copy_err(err, err_len, read_err);
    return -1;
  }
  return load(text, path, cfg, err, err_len);
}
