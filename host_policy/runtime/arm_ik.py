"""Position IK of one arm's tool centre point for scripted experts: Pinocchio on the URDF composed with the
tool (urdf/compose.py), reduced to the arm's 7 joints. The planning side only: the firmware uses tao_kin."""
from __future__ import annotations

import os
import subprocess
import sys
import tempfile

import numpy as np

from tao import chunk_t
from taohil.env import ROOT

ARM_JOINTS = {
    chunk_t.ARM_RIGHT: [f"idx{12 + j}_right_arm_joint{j + 1}" for j in range(7)],
    chunk_t.ARM_LEFT: [f"idx{5 + j:02d}_left_arm_joint{j + 1}" for j in range(7)],
}


class ArmIK:
    """Position IK of one arm's tool centre point with Pinocchio (damped least squares, joint limits)."""

    def __init__(self, arm: int, tool: str):
        import pinocchio as pin
        self.pin = pin
        side = "right" if arm == chunk_t.ARM_RIGHT else "left"
        with tempfile.TemporaryDirectory() as d:
            urdf = os.path.join(d, "g1.urdf")
            subprocess.run([sys.executable, os.path.join(ROOT, "urdf", "compose.py"), f"--{side}", tool, "-o", urdf],
                           check=True, capture_output=True)
            full = pin.buildModelFromUrdf(urdf)
        keep = set(ARM_JOINTS[arm])
        lock = [full.getJointId(n) for n in full.names[1:] if n not in keep]
        self.model = pin.buildReducedModel(full, lock, pin.neutral(full)) if lock else full
        self.data = self.model.createData()
        self.idx_q = [self.model.joints[self.model.getJointId(n)].idx_q for n in ARM_JOINTS[arm]]
        frame = f"{side}_{tool}_tcp_link" if tool != "none" else f"{side}_ft_sensor_link"
        self.fid = self.model.getFrameId(frame)

    def _q(self, q7):
        q = self.pin.neutral(self.model)
        q[self.idx_q] = q7
        return q

    def fk(self, q7):
        q = self._q(q7)
        self.pin.framesForwardKinematics(self.model, self.data, q)
        T = self.data.oMf[self.fid]
        return T.translation.copy(), T.rotation.copy()

    def solve(self, q_init, p_target, R_target, iters=200):
        pin = self.pin
        q = self._q(q_init)
        target = pin.SE3(R_target, p_target)
        lo, hi = self.model.lowerPositionLimit, self.model.upperPositionLimit
        for _ in range(iters):
            pin.framesForwardKinematics(self.model, self.data, q)
            err = pin.log6(self.data.oMf[self.fid].actInv(target)).vector
            if np.linalg.norm(err[:3]) < 1e-7 and np.linalg.norm(err[3:]) < 1e-6:
                break
            J = pin.computeFrameJacobian(self.model, self.data, q, self.fid, pin.LOCAL)
            dq = J.T @ np.linalg.solve(J @ J.T + 1e-8 * np.eye(6), err)
            q = np.clip(pin.integrate(self.model, q, dq), lo, hi)
        return np.array([q[i] for i in self.idx_q])
