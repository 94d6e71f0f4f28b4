// Shared by the gate and cycle tests: how smooth a recovery is across the contact exit.
#ifndef TAO_RECOVERY_METRICS_H
#define TAO_RECOVERY_METRICS_H

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <vector>

#include "tao/gate.h"

namespace taotest {

// ratio[m] (m = 1..3) for joint j, raised to the largest seen: the largest |m-th backward difference| of the
// residual e = q_cmd - q_pos across the exit (cycles exit..exit+2) over its allowance, which is the recovery's own
// peak m-th derivative times dt^m (the C2 plan in `gate`, sampled at 4000 points; the paper's w(s) dq:
// 1.875, 5.7735, 60 |dq| / T^m), or what e did in the 50 cycles before the exit if that is larger.
inline void RaiseExitRatios(const std::vector<double> &e, size_t exit, const tao_gate_state_t &gate, int j, double dt,
                            double ratio[4]) {
  double peak[4] = {0, 0, 0, 0};
  if (gate.p.recovery == TAO_GATE_RECOVERY_C2) {
    const double T = gate.c2.n * dt, h = T / 4000.0;
    double prev = 0.0;
    for (int i = 0; i <= 4000; ++i) {
      double ev[TAO_KIN_NJ], ed[TAO_KIN_NJ], edd[TAO_KIN_NJ];
      tao_gate_c2_residual(&gate, h * i, ev, ed, edd);
      peak[1] = std::max(peak[1], std::fabs(ed[j]) * dt);
      peak[2] = std::max(peak[2], std::fabs(edd[j]) * dt * dt);
      if (i > 0) peak[3] = std::max(peak[3], std::fabs(edd[j] - prev) / h * dt * dt * dt);
      prev = edd[j];
    }
  } else {
    const double dq = std::fabs(gate.dq[j]), T = gate.p.blend_time;
    peak[1] = 1.875 * dq / T * dt;
    peak[2] = 5.7735 * dq / (T * T) * dt * dt;
    peak[3] = 60.0 * dq / (T * T * T) * dt * dt * dt;
  }
  for (int m = 1; m <= 3; ++m) {
    auto diff = [&](size_t k) {  // m-th backward difference of e at k
      double d = 0.0, binom = 1.0;
      for (int i = 0; i <= m; ++i) {
        d += (i % 2 ? -1.0 : 1.0) * binom * e[k - static_cast<size_t>(i)];
        binom = binom * (m - i) / (i + 1);
      }
      return d;
    };
    double before = 0.0, across = 0.0;
    for (size_t k = exit - 50; k < exit; ++k) before = std::max(before, std::fabs(diff(k)));
    for (size_t k = exit; k < exit + 3; ++k) across = std::max(across, std::fabs(diff(k)));
    ratio[m] = std::max(ratio[m], across / std::max(peak[m], before));
  }
}

}  // namespace taotest
#endif
