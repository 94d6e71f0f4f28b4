// The q_cmd limiter, decelerate-and-hold and the mode machine alone.
#include <gtest/gtest.h>

#include <string>

#include <cmath>
#include <random>

#include "tao/safety.h"

namespace {

constexpr int kNJ = TAO_KIN_NJ;
constexpr double kDt = 0.001;

tao_safety_params_t Params() {
  tao_safety_params_t p{};
  for (int j = 0; j < kNJ; ++j) {
    p.q_min[j] = -1.0;
    p.q_max[j] = 1.0;
    p.qd_max[j] = 2.0;
    p.qdd_max[j] = 20.0;
  }
  return p;
}

TEST(SafetyLimit, RandomRequestsNeverBreakPositionVelocityOrAccelerationLimits) {
  const tao_safety_params_t p = Params();
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-3.0, 3.0);
  double q[kNJ] = {0}, qd[kNJ] = {0};
  uint32_t seen = 0;
  for (int k = 0; k < 20000; ++k) {
    double des[kNJ], out[kNJ];
    // phases: far targets that drive into the velocity and position limits, then jitter around q
    const int phase = (k / 500) % 4;
    for (int j = 0; j < kNJ; ++j) des[j] = phase == 1 ? 3.0 : (phase == 3 ? -3.0 + u(rng) : q[j] + 1e-4 * u(rng));
    if (k == 777) des[3] = NAN;
    seen |= tao_safety_limit(&p, kDt, q, qd, des, out);
    for (int j = 0; j < kNJ; ++j) {
      const double v = (out[j] - q[j]) / kDt;
      ASSERT_TRUE(std::isfinite(out[j]));
      ASSERT_LE(out[j], 1.0);
      ASSERT_GE(out[j], -1.0);
      ASSERT_LE(std::fabs(v), 2.0 * (1 + 1e-9));
      // acceleration holds except where the position bound cuts the motion (documented: position wins)
      if (out[j] > -1.0 && out[j] < 1.0) {
        ASSERT_LE(std::fabs(v - qd[j]) / kDt, 20.0 * (1 + 1e-6)) << k;
      }
      qd[j] = v;
      q[j] = out[j];
    }
  }
  EXPECT_EQ(seen, TAO_LIMIT_POSITION | TAO_LIMIT_VELOCITY | TAO_LIMIT_ACCELERATION);
}

TEST(SafetyLimit, DecelerateBrakesAtTheAccelerationLimitToExactStandstill) {
  const tao_safety_params_t p = Params();
  double q[kNJ] = {0}, qd[kNJ] = {1.5, -1.5, 0.5, 0, 0.01, -0.01, 1.0};
  int cycles = 0;
  for (; cycles < 1000; ++cycles) {
    double out[kNJ];
    tao_safety_decelerate(&p, kDt, q, qd, out);
    bool moving = false;
    for (int j = 0; j < kNJ; ++j) {
      const double v = (out[j] - q[j]) / kDt;
      EXPECT_LE(std::fabs(v - qd[j]), 20.0 * kDt * (1 + 1e-9));
      EXPECT_LE(std::fabs(v), std::fabs(qd[j]) + 1e-12);  // never speeds up
      moving |= v != 0.0;
      qd[j] = v;
      q[j] = out[j];
    }
    if (!moving) break;
  }
  EXPECT_NEAR(cycles, 74, 1);  // 1.5 rad/s at 20 rad/s^2: 75 braking steps (rounding may add one)
}

TEST(SafetyFaults, NamesPrintThemselves) {
  char buf[128];
  EXPECT_STREQ(tao_fault_name(TAO_FAULT_CHUNK_STALE), "CHUNK_STALE");
  EXPECT_STREQ(tao_fault_string(TAO_FAULT_TIME | TAO_FAULT_WRENCH_LIMIT, buf, sizeof(buf)), "WRENCH_LIMIT|TIME");
  EXPECT_STREQ(tao_fault_name(1u << 30), "?");
  EXPECT_STREQ(tao_fault_string(0, buf, sizeof(buf)), "");
}

// The mode machine's table (tao/safety.h), row by row.
const double kAtRest[kNJ] = {0, 0, 0, 0, 0, 0, 0};
const double kMoving[kNJ] = {0, 0, 0, 1e-9, 0, 0, 0};

tao_mode_event_t Event(uint32_t faults, int enable, int clear, int fresh, bool at_rest = true) {
  return tao_mode_event_t{faults, enable, clear, fresh, 1, at_rest ? kAtRest : kMoving};
}

uint32_t Update(tao_safety_mode_t *m, tao_mode_event_t ev) { return tao_mode_update(m, &ev); }

TEST(ModeMachine, InitLeavesForHoldOnTheFirstValidSampleOnly) {
  tao_safety_mode_t m{TAO_MODE_INIT, 0, 0};
  EXPECT_EQ(tao_mode_leave_init(&m, 0), 0);
  EXPECT_EQ(m.mode, TAO_MODE_INIT);
  EXPECT_EQ(tao_mode_leave_init(&m, 1), 1);
  EXPECT_EQ(m.mode, TAO_MODE_HOLD);
}

TEST(ModeMachine, HoldRunHoldAndTheStaleChunk) {
  tao_safety_mode_t m{TAO_MODE_HOLD, 0, 0};
  EXPECT_EQ(Update(&m, Event(0, 1, 0, 1, /*at rest*/ false)), 0u);
  EXPECT_EQ(m.mode, TAO_MODE_HOLD) << "RUN starts only from a command at rest";
  tao_mode_event_t no_ref = Event(0, 1, 0, 1);
  no_ref.can_resume = 0;
  tao_mode_update(&m, &no_ref);
  EXPECT_EQ(m.mode, TAO_MODE_HOLD) << "nor without a chunk to resume onto";
  EXPECT_EQ(Update(&m, Event(0, 1, 0, 1)), 0u);
  EXPECT_EQ(m.mode, TAO_MODE_RUN);
  EXPECT_EQ(Update(&m, Event(0, 0, 0, 1)), 0u);
  EXPECT_EQ(m.mode, TAO_MODE_HOLD) << "ENABLE cleared";
  m.mode = TAO_MODE_RUN;
  EXPECT_EQ(Update(&m, Event(0, 1, 0, 0)), (uint32_t)TAO_FAULT_CHUNK_STALE);
  EXPECT_EQ(m.mode, TAO_MODE_HOLD);
  EXPECT_EQ(m.faults_latched, 0u) << "a stale chunk is no fault of the arm";
}

TEST(ModeMachine, FatalFaultsLatchAndClearOnlyOnACleanCycle) {
  tao_safety_mode_t m{TAO_MODE_RUN, 0, 0};
  const uint32_t nonfatal = TAO_FAULT_CHUNK_INVALID | TAO_FAULT_CYCLE_SKIPPED;
  Update(&m, Event(nonfatal, 1, 0, 1));
  EXPECT_EQ(m.mode, TAO_MODE_RUN);
  Update(&m, Event(TAO_FAULT_WRENCH_LIMIT | nonfatal, 1, 0, 1));
  EXPECT_EQ(m.mode, TAO_MODE_FAULT);
  EXPECT_EQ(m.faults_latched, (uint32_t)TAO_FAULT_WRENCH_LIMIT);
  Update(&m, Event(TAO_FAULT_TIME, 1, 1, 1));
  EXPECT_EQ(m.mode, TAO_MODE_FAULT) << "CLEAR_FAULT on a cycle with a fatal fault";
  EXPECT_EQ(m.faults_latched, (uint32_t)(TAO_FAULT_WRENCH_LIMIT | TAO_FAULT_TIME));
  Update(&m, Event(0, 0, 0, 1));
  EXPECT_EQ(m.mode, TAO_MODE_FAULT) << "no CLEAR_FAULT: stays";
  Update(&m, Event(0, 0, 1, 1));
  EXPECT_EQ(m.mode, TAO_MODE_HOLD);
  EXPECT_EQ(m.faults_latched, 0u);
  tao_mode_fault(&m, TAO_FAULT_KINEMATICS);
  EXPECT_EQ(m.mode, TAO_MODE_FAULT);
  EXPECT_EQ(m.faults_latched, (uint32_t)TAO_FAULT_KINEMATICS);
}

// Every edge of the mode machine against the table of allowed transitions (tao/safety.h), over every combination
// of what a cycle can bring: the edge taken must be in the table, and it must be the one the table's row selects.
TEST(ModeMachine, EveryEdgeAgainstTheTableOfAllowedTransitions) {
  const int kModes[] = {TAO_MODE_HOLD, TAO_MODE_RUN, TAO_MODE_FAULT};
  struct Edge {
    int from, to;
  };
  // the table of tao/safety.h (INIT -> HOLD is tao_mode_leave_init's, tested above); staying is always allowed
  const Edge allowed[] = {{TAO_MODE_HOLD, TAO_MODE_RUN},   {TAO_MODE_RUN, TAO_MODE_HOLD}, {TAO_MODE_HOLD, TAO_MODE_FAULT},
                          {TAO_MODE_RUN, TAO_MODE_FAULT},  {TAO_MODE_FAULT, TAO_MODE_HOLD}};
  auto is_allowed = [&](int from, int to) {
    if (from == to) return true;
    for (const Edge &e : allowed)
      if (e.from == from && e.to == to) return true;
    return false;
  };
  const uint32_t kFaults[] = {0u, TAO_FAULT_CHUNK_INVALID | TAO_FAULT_CYCLE_SKIPPED, TAO_FAULT_FEEDBACK_LOST};
  int edges_seen[4][4] = {};
  for (int from : kModes)
    for (uint32_t faults : kFaults)
      for (int bits = 0; bits < 64; ++bits) {
        const int enable = bits & 1, clear = (bits >> 1) & 1, fresh = (bits >> 2) & 1, resume = (bits >> 3) & 1;
        const bool rest = (bits >> 4) & 1;
        const int await = (bits >> 5) & 1;
        tao_safety_mode_t m{from, from == TAO_MODE_FAULT ? (uint32_t)TAO_FAULT_TIME : 0u, await};
        tao_mode_event_t ev = Event(faults, enable, clear, fresh, rest);
        ev.can_resume = resume;
        const uint32_t raised = tao_mode_update(&m, &ev);
        // the row of the table that applies, in its order
        const bool fatal = (faults & TAO_FAULTS_FATAL) != 0;
        int want = from;
        if (fatal)
          want = TAO_MODE_FAULT;
        else if (from == TAO_MODE_FAULT && clear)
          want = TAO_MODE_HOLD;
        else if (from == TAO_MODE_RUN && (!enable || !fresh))
          want = TAO_MODE_HOLD;
        else if (from == TAO_MODE_HOLD && enable && fresh && resume && rest && !await)
          want = TAO_MODE_RUN;
        const std::string what = std::string(tao_mode_name(from)) + " faults=" + std::to_string(faults) +
                                 " bits=" + std::to_string(bits);
        ASSERT_TRUE(is_allowed(from, m.mode)) << what << " -> " << tao_mode_name(m.mode);
        ASSERT_EQ(m.mode, want) << what;
        edges_seen[from][m.mode] = 1;
        EXPECT_EQ(raised, from == TAO_MODE_RUN && !fatal && !fresh ? (uint32_t)TAO_FAULT_CHUNK_STALE : 0u) << what;
        if (fatal) {
          EXPECT_TRUE(m.faults_latched & TAO_FAULT_FEEDBACK_LOST) << what;
        }
        if (want == TAO_MODE_HOLD && from == TAO_MODE_FAULT) {
          EXPECT_EQ(m.faults_latched, 0u) << what;
          EXPECT_EQ(m.await_enable_edge, enable) << what << ": a reset with ENABLE held must not restart motion";
        }
      }
  for (const Edge &e : allowed) EXPECT_TRUE(edges_seen[e.from][e.to]) << e.from << "->" << e.to << " never taken";
  EXPECT_FALSE(edges_seen[TAO_MODE_FAULT][TAO_MODE_RUN]);
}

// The issue-12 case: ENABLE held and chunks arriving while a fault is cleared. The clear ends in HOLD, and HOLD stays
// until ENABLE is released and given again.
TEST(ModeMachine, AFaultResetWithEnableHeldEndsInHoldUntilEnableIsGivenAgain) {
  tao_safety_mode_t m{TAO_MODE_RUN, 0, 0};
  Update(&m, Event(TAO_FAULT_WRENCH_LIMIT, 1, 0, 1));
  ASSERT_EQ(m.mode, TAO_MODE_FAULT);
  Update(&m, Event(0, 1, 1, 1));
  EXPECT_EQ(m.mode, TAO_MODE_HOLD) << "the clearing cycle";
  for (int k = 0; k < 10; ++k) {
    Update(&m, Event(0, 1, 0, 1));
    EXPECT_EQ(m.mode, TAO_MODE_HOLD) << "ENABLE held through the reset: " << k;
  }
  Update(&m, Event(0, 0, 0, 1));
  EXPECT_EQ(m.mode, TAO_MODE_HOLD);
  Update(&m, Event(0, 1, 0, 1));
  EXPECT_EQ(m.mode, TAO_MODE_RUN) << "ENABLE given anew";
  // a reset without ENABLE needs no extra edge
  tao_mode_fault(&m, TAO_FAULT_KINEMATICS);
  Update(&m, Event(0, 0, 1, 1));
  EXPECT_EQ(m.mode, TAO_MODE_HOLD);
  Update(&m, Event(0, 1, 0, 1));
  EXPECT_EQ(m.mode, TAO_MODE_RUN);
}

TEST(ModeMachine, NamesOfModesAndFaults) {
  EXPECT_STREQ(tao_mode_name(TAO_MODE_RUN), "RUN");
  EXPECT_STREQ(tao_mode_name(7), "?");
  char buf[64];
  EXPECT_STREQ(tao_fault_string(TAO_FAULT_TIME | TAO_FAULT_CHUNK_STALE, buf, sizeof buf), "TIME|CHUNK_STALE");
}

}  // namespace
