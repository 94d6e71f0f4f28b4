"""A chunk source that plays a program: joint-space segments with a desired wrench and a contact probability.

    python -m host_policy.runtime.program --program P.json      (or tools/program_policy.py)

The drive of the calibration and tuning tools (taohil.ftcalib, taohil.tuning): they plan in joint space (IK where
they need Cartesian targets) and hand this process a JSON program; it serves it over the same interface as any
policy (chunk_source.py: 30 Hz states in, 5 Hz chunks of K = 16 frames at 30 Hz out).

    {"model_id": "calib-poses", "segments": [
        {"duration": 2.0, "q": [7 joint targets, rad], "wrench": [6, N and N m], "p_contact": 0.0},
        {"duration": 1.0, "wrench": [0, 0, 10, 0, 0, 0], "wrench_shape": "step", "p_contact": [0.0, 1.0]}]}

Per segment, times from the first observed state (its q is the program's start):
  q          reached at the segment's end by a minimum-jerk move from the previous segment's q; absent = hold
  wrench     desired wrench F_d (controller frame, environment on tool); absent = the previous one;
             wrench_shape "step" (default: at the segment's start) or "minjerk" (a minimum-jerk ramp over it)
  p_contact  a value, or [start, end]: a linear ramp over the segment (gate g = [p_c >= eta] in the firmware)
After the last segment everything holds. Same first state -> same chunks, bit for bit.
"""
from __future__ import annotations

import argparse
import json
import sys

import numpy as np

from tao import chunk_t
from taohil.env import LCM_URL

from .chunk_source import FRAME_PERIOD_US, Policy, Prediction, serve
from .scripted import minjerk


class Program:
    """The program's q(t), F_d(t), p_c(t) [rad, N/Nm, -], t in seconds from the first state."""

    def __init__(self, spec: dict, q0):
        self.segments = []
        t, q, w, p = 0.0, np.asarray(q0, dtype=float), np.zeros(6), 0.0
        for i, seg in enumerate(spec["segments"]):
            dur = float(seg["duration"])
            if not dur > 0.0:
                raise ValueError(f"segment {i}: duration must be > 0, got {dur}")
            q1 = np.asarray(seg["q"], dtype=float) if seg.get("q") is not None else q
            w1 = np.asarray(seg["wrench"], dtype=float) if seg.get("wrench") is not None else w
            if q1.shape != (7,) or w1.shape != (6,):
                raise ValueError(f"segment {i}: q needs 7 values, wrench 6")
            pc = seg.get("p_contact", p if not isinstance(p, list) else p[1])
            pc = [float(pc[0]), float(pc[1])] if isinstance(pc, (list, tuple)) else [float(pc), float(pc)]
            shape = seg.get("wrench_shape", "step")
            if shape not in ("step", "minjerk"):
                raise ValueError(f"segment {i}: wrench_shape must be step or minjerk")
            self.segments.append((t, dur, q, q1, w, w1, shape, pc))
            t, q, w, p = t + dur, q1, w1, pc[1]
        self.t_end, self.q_end, self.w_end, self.p_end = t, q, w, p

    def _segment(self, t):
        for s in self.segments:
            if t < s[0] + s[1]:
                return s
        return None

    def q(self, t: float) -> np.ndarray:
        s = self._segment(t)
        if s is None:
            return self.q_end
        t0, dur, qa, qb = s[:4]
        return qa + minjerk((t - t0) / dur) * (qb - qa)

    def wrench(self, t: float) -> np.ndarray:
        s = self._segment(t)
        if s is None:
            return self.w_end
        t0, dur, _, _, wa, wb, shape, _ = s
        return wb if shape == "step" else wa + minjerk((t - t0) / dur) * (wb - wa)

    def p_contact(self, t: float) -> float:
        s = self._segment(max(t, 0.0))
        if s is None:
            return self.p_end
        t0, dur, pc = s[0], s[1], s[7]
        return pc[0] + (pc[1] - pc[0]) * min(max((t - t0) / dur, 0.0), 1.0)


class ProgramPolicy(Policy):
    num_frames = 16

    def __init__(self, spec: dict):
        self.spec = spec
        self.model_id = str(spec.get("model_id", "program"))
        self.prog = None
        self.t0_us = None

    def predict(self, state) -> Prediction:
        if self.prog is None:
            self.t0_us = state.utime
            self.prog = Program(self.spec, state.q)
        t_obs = (state.utime - self.t0_us) * 1e-6
        ts = t_obs + np.arange(self.num_frames) * FRAME_PERIOD_US * 1e-6
        return Prediction(q_target=np.stack([self.prog.q(t) for t in ts]),
                          wrench_d=np.stack([self.prog.wrench(t) for t in ts]),
                          p_contact=self.prog.p_contact(t_obs))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter, epilog=__doc__)
    ap.add_argument("--program", required=True, help="program JSON file")
    ap.add_argument("--arm", choices=["right", "left"], default="right")
    ap.add_argument("--tool", default=None, help="the tool the runner names (every chunk source gets it; a program's "
                    "joint targets are explicit, so it is not used)")
    ap.add_argument("--realtime", action="store_true", help="own 5 Hz clock (else: answer lockstep chunk requests)")
    ap.add_argument("--lcm", default=LCM_URL)
    a = ap.parse_args(argv)
    with open(a.program) as f:
        spec = json.load(f)
    Program(spec, np.zeros(7))  # refuse a malformed program before the episode starts
    arm = chunk_t.ARM_RIGHT if a.arm == "right" else chunk_t.ARM_LEFT
    print(f"[program_policy] {a.arm} arm, {len(spec['segments'])} segments", flush=True)
    serve(ProgramPolicy(spec), arm, a.lcm, realtime=a.realtime, log=lambda m: print(m, flush=True))
    return 0


if __name__ == "__main__":
    sys.exit(main())
