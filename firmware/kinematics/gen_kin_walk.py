#!/usr/bin/env python3
"""Generate the firmware's specialised FK + Jacobian walk (a C++ header) from the URDF: build time only, never
committed. Used by src/kin.cpp for chains that have the URDF's structure.

The chain of each arm is known at build time, so the walk is written out straight-line per arm (base -> 7 x
(origin, Rz(q)) -> flange), per arm for flange -> sensor and per arm x tool for sensor -> tool:
  - every product with an exact 0 of the URDF (most origin rotations are rotations about one axis, most origin
    translations lie on one axis, the sensor and tool mounts are identities or z turns) is left out, a factor
    of exactly +-1 is not multiplied, and the +z joint axes take the two-column rotation (no general 3x3/4x4
    product anywhere);
  - the remaining numbers are read from the chain at run time, and a chain is only walked here when its exact
    0 / +-1 entries are still those (the generated *_ok functions): an edited chain takes the generic walk;
  - sums keep the order of kin.cpp's generic walk (rows 0 and 1 of a 3x3 product left to right, row 2 as
    x0 + (x1 + x2)); a left-out term is an exact +-0, so the results are the generic walk's bit for bit (up to
    the sign of an exactly-zero result), which test_kin_walk.cpp checks.
An arm with a joint axis other than +z gets no specialised walk (its *_ok is false).

    gen_kin_walk.py --robot urdf/g1_dual_arm.urdf --tools urdf/tools -o <build>/generated/tao_kin_walk.h
"""
import os
import sys

# Run as a script, so its own folder (with gen_kin_table.py) is on the path.
from gen_kin_table import ARMS, ROOT, TOOLS, c_num, chain, generate  # the same numbers as the table


class Sym:
    """A scalar of the generated code: its C++ text, and its exact value when it is known at build time (a
    number of the chain, which the code reads at run time, or a literal 0)."""

    def __init__(self, code, value=None):
        self.code, self.value = code, value


ZERO = Sym("0.0", 0.0)
# exact values the walk relies on -> their bit patterns (a +0.0 in the table is "0.0", c_num never writes -0.0)
BITS = {0.0: "0x0000000000000000ull", 1.0: "0x3FF0000000000000ull", -1.0: "0xBFF0000000000000ull"}


def par(x):
    """x's code as an operand: compound expressions in parentheses, so the generated order is the written one."""
    return f"({x.code})" if " " in x.code else x.code


class NotSpecialisable(Exception):
    pass


class Walk:
    """Straight-line code of one function, and the exact entries of the chain it relies on."""

    def __init__(self, prefix):
        self.prefix, self.lines, self.relies, self.n = prefix, [], {}, 0  # prefix: of its temporaries

    def field(self, code, value):
        c_num(value)  # a non-finite number of the URDF: refused with a message, as by the table
        return Sym(code, float(value))

    def var(self, sym, force=False):
        if not force and (sym.value is not None or " " not in sym.code):
            return sym  # a chain number, a literal or a variable already
        name = f"{self.prefix}{self.n}"
        self.n += 1
        self.lines.append(f"const double {name} = {sym.code};")
        return Sym(name)

    def rely(self, sym):
        self.relies[sym.code] = sym.value

    def mul(self, a, b):
        """a * b, or None for an exact 0 (left out); an exact +-1 factor is not multiplied."""
        for x, y in ((a, b), (b, a)):
            if x.value is not None and x.value in BITS:
                if x.code != ZERO.code:
                    self.rely(x)
                if x.value == 0.0:
                    return None
                return y if x.value == 1.0 else Sym(f"-{par(y)}")
        return Sym(f"{par(a)} * {par(b)}")

    @staticmethod
    def sum3(row, t):
        """x0 + x1 + x2 in the generic walk's order for this row of a 3x3 product, exact zeros left out."""
        kept = [x for x in t if x is not None]
        if not kept:
            return ZERO
        if len(kept) == 1:
            return kept[0]
        if len(kept) == 2:
            return Sym(f"{par(kept[0])} + {par(kept[1])}")
        a, b, c = (par(x) for x in kept)
        return Sym(f"({a} + {b}) + {c}" if row < 2 else f"{a} + ({b} + {c})")

    @staticmethod
    def add(a, b):
        """a + b; None or ZERO is an exact 0 (left out)."""
        a, b = (None if x is ZERO else x for x in (a, b))
        if a is None:
            return b if b is not None else ZERO
        return a if b is None else Sym(f"{par(a)} + {par(b)}")

    @staticmethod
    def sub(a, b):
        """a - b; None or ZERO is an exact 0 (left out)."""
        a, b = (None if x is ZERO else x for x in (a, b))
        if b is None:
            return a if a is not None else ZERO
        return Sym(f"-{par(b)}") if a is None else Sym(f"{par(a)} - {par(b)}")

    def compose(self, R, p, pose, T):
        """T = T * F for the chain pose `pose` (C++ text) with the values of T (4x4): p += R v, then R = R O."""
        v = [self.field(f"{pose}.p[{k}]", T[k, 3]) for k in range(3)]
        O = [[self.field(f"{pose}.R[{3 * m + k}]", T[m, k]) for k in range(3)] for m in range(3)]
        p = [self.var(self.add(p[i], self.sum3(i, [self.mul(R[i][m], v[m]) for m in range(3)]))) for i in range(3)]
        R = [[self.var(self.sum3(i, [self.mul(R[i][m], O[m][k]) for m in range(3)])) for k in range(3)]
             for i in range(3)]
        return R, p

    def checks(self):
        """C++ expression, true when the chain still has every exact entry this code left out or did not
        multiply by."""
        if not self.relies:
            return "true"
        terms = [f"(bits({code}) ^ {BITS[value]})" for code, value in self.relies.items()]
        return "(" + " |\n          ".join(terms) + ") == 0"


POSE = [f"R{k}" for k in range(9)] + [f"p{i}" for i in range(3)]  # the walked pose T, mutable locals


def pose_in():
    return [[Sym(f"R{3 * i + k}") for k in range(3)] for i in range(3)], [Sym(f"p{i}") for i in range(3)]


def pose_out(w, R, p, declare=False):
    """Store the result into the pose locals (declaring them for the flange). Every value is computed before the
    first store (one may still read a local), and a local that keeps its value is not stored."""
    vals = []
    for d, v in zip(POSE, [R[i][k] for i in range(3) for k in range(3)] + p):
        if v.code != d and not v.code.startswith(w.prefix):
            v = w.var(v, force=True)
        vals.append((d, v))
    if declare:
        w.lines += [f"double {d} = {v.code};" for d, v in vals]
    else:
        w.lines += [f"{d} = {v.code};" for d, v in vals if v.code != d]


def flange_walk(ch):
    """base -> flange of one arm; z[j], o[j] for the Jacobian; declares the pose locals."""
    w = Walk("t")
    # every joint's cos/sin first: independent of the chain, so they overlap with each other and the walk
    w.lines += [f"const double c{j + 1} = std::cos(q[{j}]), s{j + 1} = std::sin(q[{j}]);" for j in range(7)]
    Tb = ch["T_base_armbase"]
    R = [[w.field(f"c.T_base_armbase.R[{3 * i + k}]", Tb[i, k]) for k in range(3)] for i in range(3)]
    p = [w.field(f"c.T_base_armbase.p[{i}]", Tb[i, 3]) for i in range(3)]
    for j, jt in enumerate(ch["joints"]):
        w.lines.append(f"// joint {j + 1}: T = T * origin; its axis and origin in base; T = T * Rz(q{j + 1})")
        R, p = w.compose(R, p, f"c.joint[{j}].origin", jt["T"])
        a = [w.field(f"c.joint[{j}].axis[{k}]", jt["axis"][k]) for k in range(3)]
        z = [w.sum3(i, [w.mul(R[i][m], a[m]) for m in range(3)]) for i in range(3)]
        if list(jt["axis"]) != [0.0, 0.0, 1.0]:
            raise NotSpecialisable(f"joint {j + 1} axis {list(jt['axis'])}")
        w.lines += [f"z[{j}][{i}] = {z[i].code};" for i in range(3)]
        w.lines += [f"o[{j}][{i}] = {p[i].code};" for i in range(3)]
        cq, sq = Sym(f"c{j + 1}"), Sym(f"s{j + 1}")
        for i in range(3):  # columns 0 and 1 turn about z; column 2 stays
            r0, r1 = R[i][0], R[i][1]
            R[i][0] = w.var(w.add(w.mul(cq, r0), w.mul(sq, r1)))
            R[i][1] = w.var(w.sub(w.mul(cq, r1), w.mul(sq, r0)))
    w.lines.append("// the flange pose")
    pose_out(w, R, p, declare=True)
    return w


def fixed_walk(prefix, pose, T):
    """T = T * F for one fixed pose of the chain (flange -> sensor, sensor -> tool)."""
    w = Walk(prefix)
    R, p = pose_in()
    R, p = w.compose(R, p, pose, T)
    pose_out(w, R, p)
    return w


def block(w, indent):
    return [indent + line for line in w.lines]


def arm_walk(arm, ch):
    """C++ of one arm: <arm>_ok(c, frame) (the structure the walk relies on) and <arm>(...) (the walk)."""
    fw = flange_walk(ch["none"])
    sw = fixed_walk("u", "c.T_flange_sensor", ch["none"]["T_flange_sensor"])
    tw = {t: fixed_walk("v", "c.T_sensor_tool", ch[t]["T_sensor_tool"]) for t in TOOLS}
    out = [f"// {arm} arm: true when `c` still has the exact entries the walk below leaves out or does not",
           "// multiply by, for `frame` (and c.tool's tool frame).",
           f"inline bool {arm}_ok(const tao_kin_chain_t &c, tao_frame_t frame) {{",
           f"  if (!({fw.checks()})) return false;",
           "  if (frame == TAO_FRAME_FLANGE) return true;",
           f"  if (!({sw.checks()})) return false;",
           "  if (frame == TAO_FRAME_SENSOR) return true;",
           "  switch (c.tool) {", *[f"    case TAO_TOOL_{t.upper()}: return {tw[t].checks()};" for t in TOOLS],
           "    default: return false;", "  }", "}", "",
           f"// {arm} arm: base -> flange -> sensor -> tool; z[j], o[j]: joint j's axis and origin in base.",
           f"inline void {arm}(const tao_kin_chain_t &c, const double *q, tao_frame_t frame, tao_pose_t &T,",
           "                 double z[TAO_KIN_NJ][3], double o[TAO_KIN_NJ][3]) {",
           *block(fw, "  "),
           "  if (frame != TAO_FRAME_FLANGE) {  // flange -> F/T sensor", *block(sw, "    "), "  }",
           "  if (frame == TAO_FRAME_TOOL) {  // sensor -> tool centre point", "    switch (c.tool) {"]
    for t in TOOLS:
        out += [f"      case TAO_TOOL_{t.upper()}: {{", *block(tw[t], "        "), "        break;", "      }"]
    out += ["      default:", "        break;", "    }", "  }",
            *[f"  T.{d[0]}[{d[1:]}] = {d};" for d in POSE], "}", ""]
    return out


def emit(robot, tools_dir, sources):
    out = ["/* GENERATED by firmware/kinematics/gen_kin_walk.py from:",
           *[f" *   {os.path.relpath(os.path.abspath(s), ROOT)}" for s in sources],
           " * Do not edit; the URDF is the source of truth. Included by src/kin.cpp only. */",
           "#ifndef TAO_KIN_WALK_H", "#define TAO_KIN_WALK_H", "#include <cmath>", "#include <cstdint>",
           "#include <cstring>", "", '#include "tao/kin.h"', "", "namespace tao_kin_walk {", "",
           "inline std::uint64_t bits(double x) {", "  std::uint64_t u;", "  std::memcpy(&u, &x, sizeof u);",
           "  return u;", "}", ""]
    dispatch = []
    for arm in ARMS:
        ch = {tool: chain(robot, tools_dir, arm, tool) for tool in TOOLS}
        try:
            out += arm_walk(arm, ch)
        except NotSpecialisable as e:
            out += [f"// {arm} arm: no specialised walk ({e})", ""]
            dispatch.append(f"    case TAO_ARM_{arm.upper()}: return false;")
            continue
        dispatch.append(f"    case TAO_ARM_{arm.upper()}:\n      if (!{arm}_ok(c, frame)) return false;\n"
                        f"      {arm}(c, q, frame, T, z, o);\n      return true;")
    out += ["// Walk `c` to `frame` when it has the URDF's structure: T_base_frame, z[j], o[j]. false: not walked",
            "// (an edited chain, or an arm without a specialised walk); the caller takes the generic walk.",
            "inline bool walk(const tao_kin_chain_t &c, const double *q, tao_frame_t frame, tao_pose_t &T,",
            "                 double z[TAO_KIN_NJ][3], double o[TAO_KIN_NJ][3]) {",
            "  switch (c.arm) {", *dispatch, "    default: return false;", "  }", "}", "",
            "}  // namespace tao_kin_walk", "#endif /* TAO_KIN_WALK_H */", ""]
    return "\n".join(out)


def main(argv=None):
    return generate(argv, emit, __doc__.splitlines()[0], "gen_kin_walk")


if __name__ == "__main__":
    sys.exit(main())
