"""Writing tool results into a firmware config TOML without losing its comments, and validating the result with
the firmware's own loader (firmware/config through tao_firmware), so a file a tool writes is one the firmware
accepts.

    text = set_keys(text, "arm.right.ftcomp", {"tool_mass": 0.26, "bias_sensor": [...]}, "calibrated: ...")
    validate(text)        # ConfigError naming the field, as the firmware would

A key is replaced where the table already has it (a multi-line array included); otherwise it is added under the
table's header; a missing table is appended at the end of the file ([arm.<name>.<stage>] overrides
[common.<stage>] for that arm, config/default.toml).
"""
from __future__ import annotations

import math
import re
import tomllib


def fmt(v) -> str:
    """A TOML value: numbers with 10 significant digits (far below any sensor's resolution), lists inline."""
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(fmt(x) for x in v) + "]"
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if not math.isfinite(v):
            raise ValueError(f"not a finite number: {v}")
        s = f"{v:.10g}"
        return s if any(c in s for c in ".en") else s + ".0"
    return '"' + str(v).replace("\\", "\\\\").replace('"', '\\"') + '"'


def _code(line: str) -> str:
    """A line without its strings' contents and its comment (what brackets and '#' mean in TOML code)."""
    return re.sub(r'"[^"]*"', '""', line).split("#", 1)[0]


def _value_end(lines: list[str], i: int) -> int:
    """Index after the last line of the value that starts on line i (an array may span lines)."""
    depth = 0
    for j in range(i, len(lines)):
        code = _code(lines[j]).split("=", 1)[1] if j == i else _code(lines[j])
        depth += code.count("[") - code.count("]")
        if depth <= 0:
            return j + 1
    return len(lines)


def set_keys(text: str, table: str, values: dict, comment: str | None = None) -> str:
    """`text` with `table`.key = value for every item (see the module doc). Comments elsewhere are kept."""
    lines = text.splitlines()
    header = re.compile(r"^\s*\[\s*" + re.escape(table).replace(r"\.", r"\s*\.\s*") + r"\s*\]\s*(#.*)?$")
    start = next((i for i, ln in enumerate(lines) if header.match(ln)), None)
    if start is None:
        lines += ["", f"[{table}]" + (f"  # {comment}" if comment else "")]
        start = len(lines) - 1
    end = next((i for i in range(start + 1, len(lines)) if re.match(r"^\s*\[", lines[i])), len(lines))
    ins = start + 1  # new keys go under the header, in the order given
    for key, v in values.items():
        new = f"{key} = {fmt(v)}"
        at = next((i for i in range(start + 1, end) if re.match(r"^\s*" + re.escape(key) + r"\s*=", lines[i])), None)
        if at is None:
            lines.insert(ins, new)
            ins += 1
            end += 1
        else:
            stop = _value_end(lines, at)
            old_comment = lines[at].split("#", 1)[1] if _code(lines[at]) != re.sub(r'"[^"]*"', '""', lines[at]) else None
            lines[at:stop] = [new + (f"  #{old_comment}" if old_comment else "")]
            end -= stop - at - 1
    out = "\n".join(lines) + "\n"
    tomllib.loads(out)  # the edit itself must leave valid TOML
    return out


def validate(text: str):
    """The firmware loader's verdict (tao_firmware.load_config): the parsed tao_config_t, or ConfigError."""
    from tao_firmware import load_config
    return load_config(text=text)


STAGES = ("admittance", "gate", "ftcomp", "refproc", "safety", "dls")
ARMS = ("right", "left")


def current_values(config_text: str, stage: str, key: str, arm: str = "right"):
    """One arm's value of stage.key as the firmware's loader resolves it ([arm.<arm>.*] over [common.*],
    zeta -> D, "urdf" -> the URDF's number): a float or a list of floats."""
    cfg = validate(config_text)
    v = getattr(getattr(cfg.arm[ARMS.index(arm)], stage), key)
    try:
        return [float(x) for x in v]
    except TypeError:
        return float(v)


def apply_overrides(config_text: str, overrides: list[str], arm: str = "right", who: str = "a tool") -> str:
    """--set stage.key=v | stage.key=[v0, v1, ...] | stage.key[i]=v, each written into [arm.<arm>.<stage>];
    the result is validated by the firmware's loader (ConfigError names the field)."""
    for ov in overrides:
        m = re.fullmatch(r"\s*(\w+)\.(\w+)(?:\[(\d+)\])?\s*=\s*(.+)", ov)
        if not m or m.group(1) not in STAGES:
            raise ValueError(f"--set {ov!r}: expected <stage>.<key>[=|[i]=]<value>, stage one of {STAGES}")
        stage, key, idx, val = m.group(1), m.group(2), m.group(3), m.group(4)
        value = tomllib.loads(f"v = {val}")["v"]
        if idx is not None:
            vec = current_values(config_text, stage, key, arm)
            if not isinstance(vec, list) or int(idx) >= len(vec):
                raise ValueError(f"--set {ov!r}: {stage}.{key} is not a vector with an element {idx}")
            vec[int(idx)] = float(value)
            value = vec
        config_text = set_keys(config_text, f"arm.{arm}.{stage}", {key: value}, who)
    validate(config_text)
    return config_text
