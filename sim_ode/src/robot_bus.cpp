// robot_bus.cpp — the robot side of the CAN FD bus (robot_bus.hpp).
#include "tao/sim/robot_bus.hpp"

#include <time.h>

#include <cmath>

namespace tao::sim {

int64_t monotonic_ns() {
  timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1000000000LL + ts.tv_nsec;
}

bool RobotBus::open(const std::string& spec, std::string* err) {
  close();
  tao_e2e_rx_init(&rx_);
  tao_e2e_tx_init(&tx_);
  const int rc = tao_can_open(&bus_, spec.c_str(), nullptr);
  if (rc != TAO_CAN_OK) {
    if (err) *err = "cannot open CAN bus '" + spec + "': " + tao_can_strerror(rc);
    return false;
  }
  open_ = true;
  cmd_.q_cmd.assign(TAO_CAN_NJ, 0.0);
  return true;
}

void RobotBus::close() {
  if (open_) tao_can_close(&bus_);
  open_ = false;
}

std::string RobotBus::describe() const {
  char buf[96];
  return tao_can_describe(&bus_, buf, sizeof buf);
}

void RobotBus::send(int rc, const struct canfd_frame& f) {
  // The encoder refuses NaN (rc < 0): nothing goes out, the firmware's watchdog sees the silence.
  if (rc < 0 || tao_can_send(&bus_, &f) != TAO_CAN_OK) ++n_.tx_fail;
}

void RobotBus::send_period(const Sim& sim, uint32_t k, bool lockstep) {
  struct canfd_frame f;
  const uint8_t kb = static_cast<uint8_t>(k & 0xffu);
  // A changed fault mask goes first: the firmware knows it before it computes period k.
  if (sim.faults() != last_faults_) {
    const uint32_t raised = sim.faults() & ~last_faults_;
    tao_can_fault_t fl{};
    uint16_t code = 0;
    for (uint16_t b = 0; b < 32; ++b)
      if (raised & (1u << b)) {
        code = static_cast<uint16_t>(b + 1);
        break;
      }
    fl.code = code;
    fl.joint = 0;
    fl.active = sim.faults();
    send(tao_can_encode_fault(&tx_, TAO_CAN_NODE_ROBOT, &fl, &f), f);
    last_faults_ = sim.faults();
  }
  tao_can_sync_t sync{k, static_cast<uint8_t>(lockstep ? TAO_CAN_SYNC_LOCKSTEP : TAO_CAN_SYNC_REALTIME)};
  send(tao_can_encode_sync(&tx_, &sync, &f), f);

  if (k % 10 == 0 && sim.gripper().present()) {  // 100 Hz, before the 1 kHz feedback it is read with
    const Gripper& g = sim.gripper();
    tao_can_gripper_state_t gs{};
    gs.cycle = kb;
    gs.status = static_cast<uint8_t>(TAO_CAN_GRIP_VALID | (g.object_detected() ? TAO_CAN_GRIP_OBJECT : 0u) |
                                     (sim.faults() ? TAO_CAN_GRIP_FAULT : 0u) |
                                     (g.mode() == GripperMode::kDisabled ? TAO_CAN_GRIP_OFF : 0u));
    gs.opening_m = g.opening();
    gs.force_N = g.force();
    send(tao_can_encode_gripper_state(&tx_, &gs, &f), f);
  }

  tao_can_joint_state_t js{};
  js.cycle = kb;
  const int n = std::min(sim.num_joints(), TAO_CAN_NJ);
  for (int i = 0; i < n; ++i) {
    js.status[i] = static_cast<uint8_t>(sim.joint_status(i));
    js.q_rad[i] = sim.q(i);
    js.qd_rad_s[i] = sim.qd(i);
    js.tau_Nm[i] = sim.tau(i);
  }
  send(tao_can_encode_joint_state(&tx_, &js, &f), f);

  tao_can_wrench_t wr{};
  wr.cycle = kb;
  const Wrench& y = sim.wrench_sensor();
  bool finite = true;
  for (int i = 0; i < 3; ++i) {
    wr.force_sensor_N[i] = y[static_cast<size_t>(i)];
    wr.torque_sensor_Nm[i] = y[static_cast<size_t>(3 + i)];
    finite = finite && std::isfinite(y[static_cast<size_t>(i)]) && std::isfinite(y[static_cast<size_t>(3 + i)]);
  }
  wr.status = static_cast<uint8_t>(TAO_CAN_FT_VALID | (sim.ft_saturated() ? TAO_CAN_FT_SATURATED : 0u));
  send(tao_can_encode_wrench(&tx_, &wr, &f), f);

  if (k % 100 == 0) {
    tao_can_heartbeat_t hb{};
    hb.state = static_cast<uint8_t>(sim.faults() ? ((sim.faults() & kFaultEstop) ? TAO_CAN_NODE_SAFE_STOP : TAO_CAN_NODE_FAULT)
                                                 : TAO_CAN_NODE_OPERATIONAL);
    hb.uptime_ms = static_cast<uint32_t>(sim.time_s() * 1000.0);
    send(tao_can_encode_heartbeat(&tx_, TAO_CAN_NODE_ROBOT, &hb, &f), f);
  }
  have_cmd_ = false;
  have_gripper_cmd_ = false;
}

bool RobotBus::take_gripper_command(GripperMode* mode, double* opening_m) {
  if (!have_gripper_cmd_) return false;
  *mode = gripper_mode_;
  *opening_m = gripper_opening_;
  have_gripper_cmd_ = false;
  return true;
}

void RobotBus::take(const struct canfd_frame& f, uint32_t k) {
  tao_can_msg_t m;
  const tao_e2e_status_t s = tao_can_decode(&rx_, &f, &m);
  if (!tao_e2e_accepted(s)) {
    ++n_.frames_bad;
    return;
  }
  if (m.index == TAO_CAN_IDX_JOINT_CMD) {
    if (m.u.joint_cmd.cycle != static_cast<uint8_t>(k & 0xffu)) {
      ++n_.cmd_stale;
      return;
    }
    ++n_.cmd_ok;
    cmd_.mode = static_cast<ServoMode>(m.u.joint_cmd.mode);
    cmd_.q_cmd.assign(m.u.joint_cmd.q_cmd_rad, m.u.joint_cmd.q_cmd_rad + TAO_CAN_NJ);
    have_cmd_ = true;
  } else if (m.index == TAO_CAN_IDX_GRIPPER_CMD) {
    if (m.u.gripper_cmd.cycle != static_cast<uint8_t>(k & 0xffu)) {
      ++n_.cmd_stale;
      return;
    }
    ++n_.gripper_ok;
    gripper_mode_ = static_cast<GripperMode>(m.u.gripper_cmd.mode);
    gripper_opening_ = m.u.gripper_cmd.opening_m;
    have_gripper_cmd_ = true;
  } else if (m.index == TAO_CAN_IDX_ESTOP_FW) {
    ++n_.estop_frames;
    estop_ = m.u.estop.active != 0;
  }
}

bool RobotBus::receive(uint32_t k, int64_t deadline_ns, bool stop_on_cmd) {
  struct canfd_frame f;
  for (;;) {
    if (stop_on_cmd && have_cmd_) return true;
    const int64_t left_us = (deadline_ns - monotonic_ns()) / 1000;
    if (left_us <= 0) break;
    const int rc = tao_can_recv(&bus_, &f, nullptr, left_us);
    if (rc == TAO_CAN_OK) take(f, k);
    else if (rc < 0) ++n_.frames_bad;
  }
  // Drain what is already queued (a frame can land right at the deadline).
  while (tao_can_recv(&bus_, &f, nullptr, 0) == TAO_CAN_OK) take(f, k);
  return have_cmd_;
}

}  // namespace tao::sim
