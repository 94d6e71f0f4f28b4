"""tests/core: the C core through its cffi binding (firmware/python/tao_firmware), against TAO_BUILD_DIR."""
import os

import pytest

from taohil.env import build_dir

BUILD = build_dir()
if not os.path.exists(os.path.join(BUILD, "firmware", "config", "libtao_core.so")):
    # built only together with the kinematics (tao_kin); said aloud in the summary instead of failing import
    pytest.skip(f"libtao_core.so not built in {BUILD} (needs tao_kin)", allow_module_level=True)
