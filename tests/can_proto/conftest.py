"""Shared fixtures of the can_proto tests: the built helper programs (TAO_BUILD_DIR, default build/release)."""
import os
import subprocess

import pytest

from taohil.env import build_dir

BUILD = build_dir()


def built(name: str) -> str:
    path = os.path.join(BUILD, "can_proto", "tests", name)
    if not os.access(path, os.X_OK):
        pytest.fail(f"{path} not built: build can_proto first (cmake --build {BUILD})")
    return path


class CodecCli:
    """The C codec behind a pipe (can_codec_cli): one request line in, one answer line out."""

    def __init__(self):
        self.p = subprocess.Popen([built("can_codec_cli")], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)

    def ask(self, line: str) -> str:
        self.p.stdin.write(line + "\n")
        self.p.stdin.flush()
        return self.p.stdout.readline().strip()

    def close(self):
        self.p.stdin.close()
        self.p.wait(timeout=10)


@pytest.fixture
def codec():
    c = CodecCli()
    yield c
    c.close()


@pytest.fixture
def vm_check():
    return built("can_vm_check")
