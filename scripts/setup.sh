#!/usr/bin/env bash
# One-shot, idempotent set-up for a fresh Debian 12 machine: the apt packages in deps/apt.txt and a
# Python venv (.venv) with the pinned versions in deps/requirements.txt, and the project's own packages
# installed editable into it (pyproject.toml). Re-running is cheap: it only installs what is missing, rebuilds
# the venv when the requirements file changed and re-installs the project when pyproject.toml changed.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
cd "$root"

# A venv may be a hard-linked copy of another checkout's (cp -al): files in it are replaced, never rewritten in
# place, so the other copy does not change under it.
write_stamp() { printf '%s\n' "$1" > "$2.tmp.$$" && mv -f "$2.tmp.$$" "$2"; }

sudo_cmd=()
if [ "$(id -u)" -ne 0 ]; then sudo_cmd=(sudo); fi

# --- apt ---------------------------------------------------------------------------------------
mapfile -t pkgs < <(sed -e 's/#.*//' -e '/^\s*$/d' deps/apt.txt deps/apt-*.txt 2>/dev/null | tr -d ' ' | sort -u)
missing=()
for p in "${pkgs[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ "${#missing[@]}" -gt 0 ]; then
  echo "[setup] apt: installing ${missing[*]}"
  export DEBIAN_FRONTEND=noninteractive
  "${sudo_cmd[@]}" apt-get update -qq
  mkdir -p build
  "${sudo_cmd[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}" >build/apt-install.log 2>&1 \
    || { tail -30 build/apt-install.log; exit 1; }
else
  echo "[setup] apt: all ${#pkgs[@]} packages present"
fi

# --- Python venv ---------------------------------------------------------------------------------
venv="$root/.venv"
stamp="$venv/.requirements.sha256"
want="$(cat deps/requirements*.txt | sha256sum | cut -d' ' -f1)"
if [ ! -x "$venv/bin/python" ] || [ "$(cat "$stamp" 2>/dev/null)" != "$want" ]; then
  echo "[setup] venv: installing pinned requirements into .venv (torch is large: a minute or two)"
  py="${PYTHON:-python3}"
  [ -x "$venv/bin/python" ] || "$py" -m venv "$venv"
  "$venv/bin/python" -m pip install -q --upgrade pip
  "$venv/bin/python" -m pip install -q --progress-bar off $(for f in deps/requirements*.txt; do printf -- '-r %s ' "$f"; done)
  write_stamp "$want" "$stamp"
else
  echo "[setup] venv: up to date"
fi

# --- the project's own Python packages (pyproject.toml), editable, and the LCM bindings' .pth ---------------
# Editable: a change to a module needs no reinstall; only pyproject.toml (or a venv copied from another
# checkout, whose install points there) does. The .pth finds the bindings lcm-gen writes at build time
# (taohil/env.py), so this step needs no build.
stamp="$venv/.editable.sha256"
want="$( (cat pyproject.toml; echo "$root") | sha256sum | cut -d' ' -f1)"
installed_here() {  # every package importable from this checkout (not from the one a copied venv came from),
  # and the .pth naming this checkout's build; -I: not found through the working directory
  "$venv/bin/python" -I - "$root" <<'PY'
import importlib.util, os, sys, sysconfig
root = sys.argv[1]
specs = [importlib.util.find_spec(n) for n in ("taohil", "tao_firmware", "taocan", "host_policy", "tao_experts")]
if not all(s and s.origin and s.origin.startswith(root + os.sep) for s in specs):
    sys.exit(1)
from taohil.env import LCMTYPES_PTH, lcmtypes_pth_line
pth = os.path.join(sysconfig.get_paths()["purelib"], LCMTYPES_PTH)
sys.exit(0 if os.path.exists(pth) and open(pth).read().endswith(lcmtypes_pth_line()) else 1)
PY
}
if [ "$(cat "$stamp" 2>/dev/null)" != "$want" ] || ! installed_here; then
  echo "[setup] venv: editable install of taohil, tao_firmware, taocan, host_policy, tao_experts (pyproject.toml)"
  mkdir -p build
  "$venv/bin/python" -m pip install --no-deps --no-build-isolation -e "$root" >build/pip-editable.log 2>&1 \
    || { tail -30 build/pip-editable.log; exit 1; }
  "$venv/bin/python" -m taohil.env install-lcmtypes-pth >/dev/null
  installed_here || { echo "[setup] editable install did not take: see build/pip-editable.log"; exit 1; }
  write_stamp "$want" "$stamp"
else
  echo "[setup] venv: project packages installed (editable)"
fi

# --- component hooks (e.g. the kernel the QEMU vcan harness boots) --------------------------------
for hook in scripts/setup.d/*.sh; do
  [ -f "$hook" ] || continue
  echo "[setup] $(basename "$hook")"
  bash "$hook"
done
