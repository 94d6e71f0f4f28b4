"""Training records: CSV files (one row per step, per validation, per epoch) and the loss-curve PNG.

Resuming a run truncates each CSV to the rows up to the checkpoint's step, so a resumed run's files equal an
uninterrupted run's.
"""
from __future__ import annotations

import csv
import os

STEP_FIELDS = ("step", "epoch", "lr", "loss", "act", "force", "contact", "grad_norm", "samples_per_s")
EVAL_FIELDS = ("step", "epoch", "train_loss", "train_act", "train_force", "train_contact", "val_act",
               "val_force_contact", "val_contact_bce", "val_contact_acc", "val_q_mse_rad2", "val_gripper_mse_m2",
               "val_f_mse_contact_N2", "val_frames", "val_contact_frames")


class CsvLog:
    def __init__(self, path: str, fields):
        self.path, self.fields = path, tuple(fields)
        self._f = None

    def truncate_after(self, step: int) -> None:
        """Keep the rows with step <= `step` (a resumed run continues after its checkpoint; 0: none)."""
        if not os.path.exists(self.path):
            return
        if step == 0:
            os.remove(self.path)
            return
        with open(self.path, newline="") as f:
            rows = [r for r in csv.DictReader(f) if int(r["step"]) <= step]
        self._write_all(rows)

    def _write_all(self, rows) -> None:
        with open(self.path, "w", newline="") as f:
            w = csv.DictWriter(f, self.fields)
            w.writeheader()
            w.writerows(rows)

    def append(self, row: dict) -> None:
        if self._f is None:
            new = not os.path.exists(self.path) or os.path.getsize(self.path) == 0
            self._f = open(self.path, "a", newline="")
            self._w = csv.DictWriter(self._f, self.fields)
            if new:
                self._w.writeheader()
        self._w.writerow({k: _fmt(row.get(k, "")) for k in self.fields})
        self._f.flush()

    def close(self) -> None:
        if self._f is not None:
            self._f.close()
            self._f = None


def _fmt(v):
    return f"{v:.7g}" if isinstance(v, float) else v


def read_csv(path: str) -> list[dict]:
    if not os.path.exists(path):
        return []
    with open(path, newline="") as f:
        return [{k: float(v) if v not in ("", None) else float("nan") for k, v in r.items()} for r in csv.DictReader(f)]


def plot_losses(run_dir: str, title: str) -> str:
    """loss.png: the training terms per step (raw and a running mean) and the validation terms per evaluation."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    steps, evals = read_csv(os.path.join(run_dir, "steps.csv")), read_csv(os.path.join(run_dir, "eval.csv"))
    fig, axes = plt.subplots(1, 3, figsize=(15, 4))
    if steps:
        s = np.array([r["step"] for r in steps])
        for key, ax in (("act", axes[0]), ("force", axes[1]), ("contact", axes[2])):
            y = np.array([r[key] for r in steps])
            ax.plot(s, y, alpha=0.25, lw=0.7, label=f"train {key} (step)")
            n = max(1, len(y) // 50)
            ax.plot(s, np.convolve(y, np.ones(n) / n, mode="same"), lw=1.5, label=f"train {key} (mean of {n})")
    if evals:
        e = np.array([r["step"] for r in evals])
        axes[0].plot(e, [r["val_act"] for r in evals], "o-", label="val act")
        axes[1].plot(e, [r["val_force_contact"] for r in evals], "o-", label="val force (contact frames)")
        axes[2].plot(e, [r["val_contact_bce"] for r in evals], "o-", label="val contact BCE")
        ax2 = axes[2].twinx()
        ax2.plot(e, [r["val_contact_acc"] for r in evals], "s--", color="k", label="val contact accuracy")
        ax2.set_ylim(0, 1.05)
        ax2.set_ylabel("accuracy")
    for ax, t in zip(axes, ("action flow matching (eq. 5)", "force flow matching, c_t F* (eq. 6)",
                            "contact BCE (eq. 7)")):
        ax.set_title(t)
        ax.set_xlabel("step")
        ax.set_yscale("log")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    fig.suptitle(title)
    fig.tight_layout()
    path = os.path.join(run_dir, "loss.png")
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path
