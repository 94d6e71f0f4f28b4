"""PNG plots of a firmware log: measured vs desired wrench with the contact gate shaded, and joint commands
around the contact transitions. The wrench plot is drawn in the manner of the paper's Fig. 4 (force curves,
contact intervals shaded yellow), but it shows other quantities: there the policy's predicted force against the
measured one, with the intervals where p_c > 0.8; here the firmware's compensated F_ext against the F_d it
tracked, with the intervals where its gate g = 1.

    tools/plots.py LOG [--out DIR]
"""
from __future__ import annotations

import argparse
import os

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from . import hil_log  # noqa: E402


def shade_gate(ax, t, gate):
    on, off = hil_log.transitions(gate)
    starts = list(on) if not gate[0] else [0] + list(on)
    ends = list(off) + ([len(t) - 1] if gate[-1] else [])
    for a, b in zip(starts, ends):
        ax.axvspan(t[a], t[b], color="gold", alpha=0.25, lw=0)


def plot_wrench(tel: hil_log.Telemetry, arm: str, path: str) -> str:
    fig, axes = plt.subplots(3, 1, figsize=(10, 7), sharex=True)
    t = tel.t - tel.t[0]
    for i, (ax, name) in enumerate(zip(axes, ("F_x", "F_y", "F_z"))):
        shade_gate(ax, t, tel.gate)
        ax.plot(t, tel.wrench_ext[:, i], lw=0.8, label=f"measured ${name}$ (compensated)")
        ax.plot(t, tel.wrench_d[:, i], lw=1.2, ls="--", label=f"desired ${name}^d$")
        ax.set_ylabel("[N]")
        ax.grid(alpha=0.3)
        ax.legend(loc="upper right", fontsize=8)
    axes[0].set_title(f"{arm} arm: measured vs desired wrench (base frame, environment on tool); "
                      "shaded: contact gate g = 1")
    axes[-1].set_xlabel("firmware time [s]")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def plot_transitions(tel: hil_log.Telemetry, arm: str, path: str, half_s: float = 0.6) -> str:
    on, off = hil_log.transitions(tel.gate)
    marks = [("contact entry", i) for i in on] + [("contact exit", i) for i in off]
    if not marks:
        marks = [("(no contact)", len(tel.t) // 2)]
    fig, axes = plt.subplots(len(marks), 1, figsize=(10, 3.2 * len(marks)), squeeze=False)
    t = tel.t - tel.t[0]
    for ax, (label, i) in zip(axes[:, 0], marks):
        sel = np.abs(t - t[i]) <= half_s
        shade_gate(ax, t[sel], tel.gate[sel])
        for j in range(7):
            line, = ax.plot(t[sel], tel.q_cmd[sel, j] - tel.q_cmd[i, j], lw=1.0, label=f"q_cmd j{j + 1}")
            ax.plot(t[sel], tel.q_pos[sel, j] - tel.q_cmd[i, j], lw=0.8, ls=":", color=line.get_color())
        ax.axvline(t[i], color="k", lw=0.8)
        ax.set_title(f"{arm} arm, {label} at t = {t[i]:.3f} s: q_cmd (solid) and q_pos (dotted), "
                     "relative to q_cmd at the transition")
        ax.set_ylabel("[rad]")
        ax.grid(alpha=0.3)
    axes[0, 0].legend(loc="upper left", fontsize=7, ncol=4)
    axes[-1, 0].set_xlabel("firmware time [s]")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def plot_contact(log: hil_log.FirmwareLog, all_log: str, arm: str, path: str) -> str | None:
    """A learned policy's predicted contact probability p_c (of each chunk, from the cycle the core took it in)
    against the emulator's task-relevant contact truth c_t (TAO_SIM_TRUTH in all_log), the gate shaded."""
    import lcm
    from tao import sim_truth_t
    tel = log.telemetry.get(arm)
    if tel is None or len(tel.t) < 2 or not log.chunks:
        return None
    truth = [sim_truth_t.decode(ev.data) for ev in lcm.EventLog(all_log, "r") if ev.channel == "TAO_SIM_TRUTH"]
    fig, ax = plt.subplots(figsize=(10, 3.5))
    t0 = tel.t[0]
    shade_gate(ax, tel.t - t0, tel.gate)
    ax.step([c.utime * 1e-6 - t0 for c in log.chunks], [c.chunk.p_contact for c in log.chunks], where="post",
            lw=1.2, label="predicted contact probability $p_c$ (per chunk)")
    if truth:
        ax.plot([m.utime * 1e-6 - t0 for m in truth], [float(m.task_contact) for m in truth], lw=0.9, ls="--",
                label="emulator contact truth $c_t$")
    ax.set_ylim(-0.05, 1.05)
    ax.set_xlabel("firmware time [s]")
    ax.set_title(f"{arm} arm: the policy's p_c vs the task's contact truth; shaded: contact gate g = 1")
    ax.grid(alpha=0.3)
    ax.legend(loc="upper right", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def make_plots(log: hil_log.FirmwareLog, out_dir: str) -> list[str]:
    os.makedirs(out_dir, exist_ok=True)
    paths = []
    for arm, tel in sorted(log.telemetry.items()):
        if len(tel.t) < 2:
            continue
        paths.append(plot_wrench(tel, arm, os.path.join(out_dir, f"wrench_{arm.lower()}.png")))
        paths.append(plot_transitions(tel, arm, os.path.join(out_dir, f"transitions_{arm.lower()}.png")))
    return paths


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("log")
    ap.add_argument("--out", default=None, help="folder for the PNGs (default: beside the log)")
    a = ap.parse_args(argv)
    for p in make_plots(hil_log.read(a.log), a.out or os.path.dirname(os.path.abspath(a.log))):
        print(p)
    return 0

