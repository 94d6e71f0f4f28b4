// libFuzzer target: the firmware configuration loader (tao/config.h) on any bytes; a file it accepts must
// initialise the core and step it (the loader and the core agree on what is valid).
#include <cstddef>
#include <cstdint>
#include <cstring>

#include "tao/config.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
  tao_config_t cfg;
  char err[256];
  if (tao_config_load_string(reinterpret_cast<const char *>(data), size, "fuzz", &cfg, err, sizeof(err)) != 0)
    return 0;
  for (int a = 0; a < TAO_ARM_COUNT; ++a) {
    if (!cfg.arm_enabled[a]) continue;
    static tao_core_t core;  // large: keep it off the fuzzer's stack
    if (tao_core_init(&core, &cfg.arm[a], err, sizeof(err)) != 0) __builtin_trap();  // loader accepted, core not
    tao_core_input_t in;
    std::memset(&in, 0, sizeof(in));
    in.joints.num_joints = TAO_CORE_NJ;
    in.feedback_fresh = 1;
    tao_core_output_t out;
    tao_core_step(&core, &in, &out);
  }
  return 0;
}
