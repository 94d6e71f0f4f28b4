#!/usr/bin/env python3
"""Core demo: the firmware's C control core, through cffi, in a closed loop against a simulated contact surface
(tao_firmware.contact_world, no emulator, no buses), on a scripted "policy".

The policy sends 5 Hz chunks of 30 Hz frames (joint targets from the kinematics' position IK along a tool path,
a desired wrench and a contact probability p_c): approach the surface, press with F_d = 10 N while wiping
along x, lift off. Writes plots into out/ and prints where they are:
  out/core_demo_wrench.png   measured (compensated) vs desired wrench, the gate g and the recovery after contact shaded
  out/core_demo_qcmd.png     q_cmd and q_pos around the transitions into and out of contact
  out/core_demo.csv          every cycle: time, mode, gate, blend, F_ext, F_d, TCP z, q_cmd, q_pos
"""
from __future__ import annotations

import argparse
import csv
import os
import sys
from pathlib import Path

import numpy as np

from tao_firmware import Core, fault_names, lib, load_config, make_chunk, mode_name
from tao_firmware.contact_world import ContactWorld
from taohil.env import ROOT

HOME = [0.0, -0.6, 0.0, -1.2, 0.0, 0.4, 0.0]  # elbow bent, mid-range [rad]


def tool_path(t: float, p0: np.ndarray, surface_below: float, press: float):
    """Scripted tool-centre-point path [m] and the policy's contact probability and desired force at time t [s]."""
    z_contact = p0[2] - surface_below - press  # the reference dips `press` below the surface: a weak anchor
    if t < 0.5:
        p, pc, fz = p0.copy(), 0.02, 0.0
    elif t < 1.7:  # approach
        s = (t - 0.5) / 1.2
        p = p0 + np.array([0.0, 0.0, (z_contact - p0[2]) * (10 * s**3 - 15 * s**4 + 6 * s**5)])
        # the policy expects contact shortly before it happens (its p_c reaches the core one latency later)
        pc, fz = (0.9 if t > 0.9 else 0.05), (10.0 if t > 0.9 else 0.0)
    elif t < 4.2:  # wipe along +x in contact
        s = (t - 1.7) / 2.5
        p = np.array([p0[0] + 0.06 * (10 * s**3 - 15 * s**4 + 6 * s**5), p0[1], z_contact])
        pc, fz = 0.95, 10.0
    elif t < 5.2:  # lift off
        s = (t - 4.2) / 1.0
        p = np.array([p0[0] + 0.06, p0[1], z_contact + (p0[2] - z_contact) * (10 * s**3 - 15 * s**4 + 6 * s**5)])
        pc, fz = 0.03, 0.0
    else:
        p, pc, fz = np.array([p0[0] + 0.06, p0[1], p0[2]]), 0.02, 0.0
    return p, pc, fz


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--config", default=str(ROOT / "config" / "default.toml"))
    ap.add_argument("--arm", default="right", choices=["right", "left"])
    ap.add_argument("--out", default=str(ROOT / "out"))
    ap.add_argument("--seconds", type=float, default=6.0)
    ap.add_argument("--latency-ms", type=float, default=120.0, help="policy inference latency [ms]")
    ap.add_argument("--noise", type=float, default=0.3, help="F/T sensor noise std [N]")
    args = ap.parse_args()

    cfg = load_config(args.config)
    arm = 0 if args.arm == "right" else 1
    params = cfg.arm[arm]
    core = Core(params)
    world = ContactWorld(params, HOME, noise_n=args.noise, seed=1)
    R0, p0 = world.fk(HOME, params.ctrl_frame)
    world.surface_z = p0[2] - 0.03  # the surface 3 cm below the start
    dt_us = int(round(params.dt * 1e6))
    frame_us, frames = 33333, 30
    latency_us = int(args.latency_ms * 1000)

    # joint targets along the path from position IK, precomputed on the 30 Hz frame grid
    t_grid = np.arange(0.0, args.seconds + 2.0, frame_us * 1e-6)
    q_path, pc_path, fz_path, q_prev = [], [], [], np.array(HOME)
    for t in t_grid:
        p, pc, fz = tool_path(t, p0, 0.03, 0.01)
        q_prev = world.ik(R0, p, q_prev)
        q_path.append(q_prev)
        pc_path.append(pc)
        fz_path.append(fz)
    q_path, pc_path, fz_path = np.array(q_path), np.array(pc_path), np.array(fz_path)

    n = int(args.seconds / params.dt)
    log = {k: [] for k in ("t", "mode", "gate", "blend", "fz", "fdz", "fx", "z", "q_cmd", "q_pos")}
    seq, faults_seen = 0, 0
    for k in range(n):
        t_us = world.t_us
        cmds = lib.TAO_CMD_REZERO if k == 1 else (lib.TAO_CMD_ENABLE if k > 250 else 0)
        chunk = None
        if k > 250 and k % 200 == 0:  # 5 Hz inference on the observation `latency` ago
            t_obs = max(0, t_us - latency_us)
            i0 = int(round(t_obs / frame_us))
            idx = np.clip(np.arange(i0, i0 + frames), 0, len(t_grid) - 1)
            seq += 1
            wrench = np.zeros((frames, 6))
            wrench[:, 2] = fz_path[idx]
            # p_c is the policy's estimate at the observation it saw (paper eq. 3: p^c_t)
            chunk = make_chunk(seq, i0 * frame_us, q_path[idx], wrench, pc_path[idx[0]], frame_us)
        out = core.step(world.cycle, t_us, world.q, world.sense(), commands=cmds, chunk=chunk)
        faults_seen |= out.faults
        world.apply(out)
        log["t"].append(t_us * 1e-6)
        log["mode"].append(out.mode)
        log["gate"].append(out.gate)
        log["blend"].append(out.blending)
        log["fz"].append(out.wrench_ext[2])
        log["fx"].append(out.wrench_ext[0])
        log["fdz"].append(out.tel.wrench_d[2])
        log["z"].append(world.p_tcp[2] - world.surface_z)
        log["q_cmd"].append(list(out.q_cmd))
        log["q_pos"].append(list(out.tel.q_pos))
    for key in log:
        log[key] = np.array(log[key])

    os.makedirs(args.out, exist_ok=True)
    out_dir = Path(args.out)
    with open(out_dir / "core_demo.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["t_s", "mode", "gate", "blending", "fx_N", "fz_N", "fdz_N", "tcp_above_surface_m"]
                   + [f"q_cmd{j + 1}_rad" for j in range(7)] + [f"q_pos{j + 1}_rad" for j in range(7)])
        for i in range(n):
            w.writerow([f"{log['t'][i]:.3f}", log["mode"][i], log["gate"][i], log["blend"][i],
                        f"{log['fx'][i]:.4f}", f"{log['fz'][i]:.4f}", f"{log['fdz'][i]:.4f}", f"{log['z'][i]:.6f}"]
                       + [f"{v:.6f}" for v in log["q_cmd"][i]] + [f"{v:.6f}" for v in log["q_pos"][i]])

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    def shade(ax):
        t, g, b = log["t"], log["gate"], log["blend"]
        for mask, color, label in ((g == 1, "tab:orange", "gate g = 1 (admittance)"),
                                   (b == 1, "tab:green", "recovery after contact (gate.recovery)")):
            edges = np.flatnonzero(np.diff(np.concatenate([[0], mask.astype(int), [0]])))
            for j, (a, e) in enumerate(zip(edges[0::2], edges[1::2])):
                ax.axvspan(t[a], t[min(e, len(t) - 1)], color=color, alpha=0.15, label=label if j == 0 else None)

    fig, axes = plt.subplots(3, 1, figsize=(10, 8), sharex=True)
    shade(axes[0])
    axes[0].plot(log["t"], log["fz"], label="F_ext z (compensated, filtered)")
    axes[0].plot(log["t"], log["fdz"], "--", label="F_d z (force processor)")
    axes[0].set_ylabel("force z [N]")
    axes[0].legend(loc="upper left", fontsize=8)
    shade(axes[1])
    axes[1].plot(log["t"], log["fx"], label="F_ext x (friction while wiping)")
    axes[1].set_ylabel("force x [N]")
    axes[1].legend(loc="upper left", fontsize=8)
    shade(axes[2])
    axes[2].plot(log["t"], log["z"] * 1000.0, label="TCP height above the surface")
    axes[2].axhline(0.0, color="k", lw=0.5)
    axes[2].set_ylabel("[mm]")
    axes[2].set_xlabel("time [s]")
    axes[2].legend(loc="upper right", fontsize=8)
    fig.suptitle("TAO-Force core: contact-gated admittance on a 5 kN/m surface (cffi closed loop)")
    fig.tight_layout()
    wrench_png = out_dir / "core_demo_wrench.png"
    fig.savefig(wrench_png, dpi=120)
    plt.close(fig)

    gate = log["gate"]
    changes = np.flatnonzero(np.diff(gate)) + 1
    fig, axes = plt.subplots(1, max(1, len(changes[:2])), figsize=(12, 4), squeeze=False)
    for ax, c in zip(axes[0], changes[:2]):
        lo, hi = max(0, c - 300), min(n, c + 700)
        t = log["t"][lo:hi]
        for j, color in ((1, "tab:blue"), (3, "tab:red")):
            ax.plot(t, log["q_cmd"][lo:hi, j], color=color, label=f"q_cmd joint {j + 1}")
            ax.plot(t, log["q_pos"][lo:hi, j], "--", color=color, label=f"q_pos joint {j + 1}")
        ax.axvline(log["t"][c], color="k", lw=0.8)
        ax.set_title("contact entry (g: 0 -> 1)" if gate[c] == 1 else "contact exit (g: 1 -> 0, recovery)")
        ax.set_xlabel("time [s]")
        ax.set_ylabel("[rad]")
        ax.legend(fontsize=7)
    fig.tight_layout()
    q_png = out_dir / "core_demo_qcmd.png"
    fig.savefig(q_png, dpi=120)
    plt.close(fig)

    in_contact = (gate == 1) & (log["t"] > 2.5) & (log["t"] < 4.0)
    fz_mean = float(np.mean(log["fz"][in_contact])) if in_contact.any() else float("nan")
    print(f"core demo: {n} cycles of {params.dt * 1e3:.1f} ms, arm {args.arm}, final mode {mode_name(int(log['mode'][-1]))}")
    print(f"  contact phase: mean F_ext z = {fz_mean:.2f} N (F_d = 10 N, weak anchor K_z = {params.admittance.K[2]:g} N/m)")
    print(f"  faults raised: {fault_names(faults_seen) or 'none'}")
    print(f"  plots: {wrench_png}")
    print(f"         {q_png}")
    print(f"  log:   {out_dir / 'core_demo.csv'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
