"""What the demonstration tests share (conftest.py's `gen` and the tests that read it)."""

TASKS = ("pump", "wipe")   # the tasks with a scene and an expert today
TASK = "pump"              # the one generated twice (Ray and in-process) and deliberately wrong once
# A wrong expert: the pump pressed with 35 N, past its 25 N force limit (tao_experts.pump --mistake too_hard).
TOO_HARD = """
[tasks.pump_too_hard]
task = "pump"
runner_args = ["--mistake", "too_hard"]
"""
