"""Change the admittance and gate gains of a running firmware over LCM (tao.gains_t on TAO_GAINS_<ARM>). Front
end: tools/set_gains.py.

    tools/set_gains.py --config out/tune/autotune/tuned.toml            the tuned gains, ramped in over 0.5 s
    tools/set_gains.py --set admittance.D[2]=400 --set gate.eta=0.6 --ramp 1.0
    tools/set_gains.py --at 7.0 --set admittance.K[2]=300                once the firmware's clock reaches 7 s

The message carries the whole set (M, D, K per axis, gate eta and blend_time): the values of --config's arm as
the firmware's loader reads them (default config/default.toml), with the --set overrides; they are validated
here with that same loader before anything is sent, and again by the core, which ramps them in (quintic
smoothstep over --ramp seconds, the admittance's state kept: firmware/core/include/tao/gains.h) or refuses
them whole. The firmware answers on TAO_EVENT ("gains seq N accepted / refused: <field>: <bound>"); this tool
waits for that answer (--wait) and exits 0 accepted, 3 refused, 4 no answer.
--unchecked skips the local validation and writes the --set values straight into the message (the firmware's
own check is then the only one: how its refusals are tested).
LCM is loopback-only: run it inside the firmware's network namespace (tools/hil_run.py --with "...") or on the
robot's host.
"""
from __future__ import annotations

import argparse
import os
import re
import sys
import time

import lcm
from tao import event_t, gains_t, state_t

from . import config_edit
from .env import LCM_URL
from .episode import DEFAULT_CONFIG

ARM_CH = {"right": "RIGHT", "left": "LEFT"}


def gains_message(config_text: str, arm: str, ramp_s: float, seq: int, source: str) -> gains_t:
    """The gains of `arm` in a config (validated by the firmware's loader) as a tao.gains_t."""
    cfg = config_edit.validate(config_text)
    p = cfg.arm[config_edit.ARMS.index(arm)]
    m = gains_t()
    m.utime = time.monotonic_ns() // 1000
    m.seq = seq
    m.arm = config_edit.ARMS.index(arm)
    m.M = [float(v) for v in p.admittance.M]
    m.D = [float(v) for v in p.admittance.D]
    m.K = [float(v) for v in p.admittance.K]
    m.eta = float(p.gate.eta)
    m.blend_time = float(p.gate.blend_time)
    m.ramp_s = float(ramp_s)
    m.source = source
    return m


def patch_message(m: gains_t, overrides: list[str]) -> None:
    """--set values written into the message as given, unchecked: admittance.M|D|K[i], gate.eta|blend_time."""
    for ov in overrides:
        g = re.fullmatch(r"\s*(admittance\.(M|D|K)\[(\d)\]|gate\.(eta|blend_time))\s*=\s*(\S+)\s*", ov)
        if not g:
            raise ValueError(f"--unchecked --set {ov!r}: admittance.M|D|K[i]=v or gate.eta|blend_time=v")
        v = float(g.group(5))  # "nan", "inf" included
        if g.group(2):
            getattr(m, g.group(2))[int(g.group(3))] = v
        else:
            setattr(m, g.group(4), v)


def send(m: gains_t, arm: str, url: str = LCM_URL, at_s: float | None = None, period_s: float = 1e-3,
         wait_s: float = 2.0, log=print, seq: int | None = None) -> int:
    """Publish (after the firmware's clock passed at_s, if given) and wait for the firmware's verdict. seq None:
    the wall clock [us] when it is sent, so changes sent one after another are in order."""
    lc = lcm.LCM(url)
    verdict: list[str] = []
    now = [None]

    def on_event(_ch, data):
        e = event_t.decode(data)
        if f"gains seq {m.seq} " in e.text:
            verdict.append(e.text)

    def on_state(_ch, data):
        now[0] = state_t.decode(data).cycle * period_s

    lc.subscribe("TAO_EVENT", on_event)
    sub = lc.subscribe(f"TAO_STATE_{ARM_CH[arm]}", on_state)
    if at_s is not None:
        log(f"[set_gains] waiting for firmware time {at_s:g} s")
        while now[0] is None or now[0] < at_s:
            lc.handle_timeout(50)
    lc.unsubscribe(sub)
    m.seq = seq if seq is not None else time.time_ns() // 1000
    m.utime = time.monotonic_ns() // 1000
    lc.publish(f"TAO_GAINS_{ARM_CH[arm]}", m.encode())
    log(f"[set_gains] sent seq {m.seq} on TAO_GAINS_{ARM_CH[arm]}" + (f" at firmware time {now[0]:.3f} s"
                                                                       if now[0] is not None else ""))
    t_end = time.monotonic() + wait_s
    while not verdict and time.monotonic() < t_end:
        lc.handle_timeout(50)
    if not verdict:
        log(f"[set_gains] no answer from the firmware within {wait_s:g} s")
        return 4
    log(f"[set_gains] {verdict[0]}")
    return 0 if " accepted" in verdict[0] else 3


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter, epilog=__doc__)
    ap.add_argument("--config", default=DEFAULT_CONFIG, help="config whose gains to send (e.g. a tuned.toml)")
    ap.add_argument("--set", action="append", default=[], help="override, e.g. admittance.D[2]=400, gate.eta=0.6")
    ap.add_argument("--arm", choices=list(ARM_CH), default="right")
    ap.add_argument("--ramp", type=float, default=0.5, help="ramp time [s]")
    ap.add_argument("--at", type=float, default=None, help="send once the firmware's time passes this [s]")
    ap.add_argument("--seq", type=int, default=None, help="sequence number (default: wall clock [us] at sending)")
    ap.add_argument("--wait", type=float, default=2.0, help="wait this long for the firmware's answer [s]")
    ap.add_argument("--unchecked", action="store_true", help="send the --set values without checking them here")
    ap.add_argument("--lcm", default=LCM_URL)
    a = ap.parse_args(argv)
    try:
        text = open(a.config).read()
        if not a.unchecked:
            text = config_edit.apply_overrides(text, a.set, arm=a.arm, who="tools/set_gains.py")
        cfg = config_edit.validate(text)
        m = gains_message(text, a.arm, a.ramp, 0, f"tools/set_gains.py {os.path.basename(a.config)}")
        if a.unchecked:
            patch_message(m, a.set)
    except ValueError as e:  # ConfigError included: nothing is sent
        print(f"set_gains: {e}", file=sys.stderr)
        return 2
    return send(m, a.arm, a.lcm, a.at, float(cfg.dt), a.wait, log=lambda s: print(s, flush=True), seq=a.seq)

