"""FK and Jacobian of every frame equal Pinocchio's on 10,000 random configurations within the joint limits.

Pinocchio loads the composed robot+tool URDF itself (urdfdom), so this checks the generated table, the chain
walk and the Jacobian convention (LOCAL_WORLD_ALIGNED: linear velocity of the frame origin, base axes) at once.
"""
import os

import numpy as np
import pinocchio as pin

from conftest import ARMS, COMPOSED, FRAMES, TOOLS, arm_joint_names, chain, ffi, frame_link, lib, pose_np

N_CONFIGS = 10_000
# Both sides multiply the same doubles in a different order: differences are a few ulp of 1 m (~1e-15);
# 1e-12 is issue 21's bound (the specialised walk must stay as exact as the generic one) and still leaves
# three orders of magnitude above the rounding.
TOL = 1e-12


def _setup(arm: int, tool: int):
    """Pinocchio model/data of the composed URDF, our chain, and the index maps between them."""
    a, t = ARMS[arm], TOOLS[tool]
    model = pin.buildModelFromUrdf(os.path.join(COMPOSED, f"g1_dual_arm_{t}.urdf"))
    joints = [model.joints[model.getJointId(nm)] for nm in arm_joint_names(model, a)]
    c = chain(arm, tool)
    return dict(model=model, data=model.createData(), chain=c,
                idx_q=[j.idx_q for j in joints], cols=[j.idx_v for j in joints],
                others=[v for v in range(model.nv) if v not in [j.idx_v for j in joints]],
                fids=[model.getFrameId(frame_link(a, t, f)) for f in FRAMES],
                lo=np.array([c.joint[j].lower for j in range(7)]), hi=np.array([c.joint[j].upper for j in range(7)]))


def test_fk_and_jacobian_equal_pinocchio_on_10000_configurations():
    rng = np.random.default_rng(2)
    cases = {(arm, tool): _setup(arm, tool) for arm in range(len(ARMS)) for tool in range(len(TOOLS))}
    q7 = ffi.new("double[7]")
    J = ffi.new("double[42]")
    P = ffi.new("tao_pose_t *")
    Jk = np.frombuffer(ffi.buffer(J), dtype=np.float64).reshape(6, 7)  # a view on J
    worst = 0.0
    for n in range(N_CONFIGS):
        k = cases[(n % 2, (n // 2) % len(TOOLS))]
        model, data = k["model"], k["data"]
        q = rng.uniform(k["lo"], k["hi"])
        qp = pin.neutral(model)
        qp[k["idx_q"]] = q
        pin.computeJointJacobians(model, data, qp)  # also runs forward kinematics
        pin.updateFramePlacements(model, data)
        q7[0:7] = q.tolist()
        for f, fid in enumerate(k["fids"]):
            assert lib.tao_kin_jacobian(k["chain"], q7, f, J, P) == lib.TAO_KIN_OK
            R, p = pose_np(P)
            oMf = data.oMf[fid]
            Jp = pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED)
            err = max(np.abs(R - oMf.rotation).max(), np.abs(p - oMf.translation).max(),
                      np.abs(Jk - Jp[:, k["cols"]]).max())
            worst = max(worst, err)
            assert err < TOL, (n, FRAMES[f], q, err)
            assert not Jp[:, k["others"]].any()  # the other arm does not move this frame: chains are independent
    print(f"worst |difference| over {N_CONFIGS} configurations x 3 frames: {worst:.2e}")
