// robot_bus.hpp — the robot side of one arm's CAN FD bus (can_proto: transport, E2E, messages of g1_arm.dbc).
//
// Per control period k the robot sends, in this order: FAULT_ROBOT (only when the fault mask changed),
// SYNC(k, mode), GRIPPER_STATE(k mod 256) every 10 periods (with a gripper), JOINT_STATE(k mod 256), WRENCH(k mod
// 256) — state sampled at the start of the period — and HEARTBEAT_ROBOT every 100 periods. It receives JOINT_CMD
// (kept only when CMD_CYCLE = k mod 256: an answer to this period), GRIPPER_CMD (the same rule; the firmware sends
// it before the period's JOINT_CMD) and ESTOP_FW (held while active). Every received frame is E2E-classified;
// rejects are counted, never used.
// The handshake (lockstep and real time) is documented in sim_ode/README.md.
#pragma once
#include <cstdint>
#include <string>

#include "tao/can_e2e.h"
#include "tao/can_msg.h"
#include "tao/can_transport.h"
#include "tao/sim/sim.hpp"

namespace tao::sim {

struct RobotBusCounters {
  uint64_t cmd_ok = 0;        // JOINT_CMD frames accepted for the current period
  uint64_t cmd_stale = 0;     // JOINT_CMD frames for another period (late or early): ignored
  uint64_t frames_bad = 0;    // E2E rejects (corrupted, repeated, out of order, wrong length, unknown, out of range)
  uint64_t tx_fail = 0;       // frames the transport could not send
  uint64_t estop_frames = 0;  // ESTOP_FW frames accepted
  uint64_t gripper_ok = 0;    // GRIPPER_CMD frames accepted for the current period
};

class RobotBus {
 public:
  ~RobotBus() { close(); }
  // Open a bus spec (tao/can_transport.h: "udp:vcan0", "socketcan:vcan0", "auto:vcan0").
  bool open(const std::string& spec, std::string* err);
  void close();
  std::string describe() const;

  // Start of period k: FAULT_ROBOT if the fault mask changed, SYNC, JOINT_STATE, WRENCH from the simulator's
  // current state; HEARTBEAT every 100 periods.
  void send_period(const Sim& sim, uint32_t k, bool lockstep);
  // Receive until a JOINT_CMD for period k is in or the deadline passes (CLOCK_MONOTONIC [ns]); with
  // stop_on_cmd = false (real time) keep draining until the deadline. True when a command for k arrived.
  bool receive(uint32_t k, int64_t deadline_ns, bool stop_on_cmd);
  // The command of period k (valid after receive() returned true), converted for the simulator.
  const Command& command() const { return cmd_; }
  // A GRIPPER_CMD for period k arrived: its mode and opening [m] (once: the next call returns false).
  bool take_gripper_command(GripperMode* mode, double* opening_m);
  bool estop() const { return estop_; }
  const RobotBusCounters& counters() const { return n_; }
  const tao_e2e_rx_t& e2e() const { return rx_; }

 private:
  void send(int rc, const struct canfd_frame& f);
  void take(const struct canfd_frame& f, uint32_t k);

  tao_can_bus_t bus_{};
  bool open_ = false;
  tao_e2e_rx_t rx_{};
  tao_e2e_tx_t tx_{};
  Command cmd_;
  bool have_cmd_ = false;
  bool have_gripper_cmd_ = false;
  GripperMode gripper_mode_ = GripperMode::kHold;
  double gripper_opening_ = 0.0;
  bool estop_ = false;
  uint32_t last_faults_ = 0;
  RobotBusCounters n_;
};

int64_t monotonic_ns();

}  // namespace tao::sim
