"""What the demonstration tests share (conftest.py's `gen` and the tests that read it)."""

TASKS = ("pump", "wipe", "peel", "cut", "blind_box")   # every task of sim_ode/scenes/tasks, with its expert
FORCE_TASKS = ("pump", "wipe", "peel", "cut")         # the tool presses in contact (the blind box grasps)
GRIPPER_TASKS = ("blind_box",)                         # the tool is the gripper
# The demo seeds every generation of the tests records: the blind box's draw one empty can (seed 2: fill 0.38)
# and one full (seed 3: 0.62), so its weighing test compares the two (seeds 0 and 1 both draw full cans).
SEEDS = (2, 3)
TASK = "pump"              # the one generated twice (Ray and in-process) and deliberately wrong once
# A wrong expert: the pump pressed with 35 N, past its 25 N force limit (tao_experts.pump --mistake too_hard).
TOO_HARD = """
[tasks.pump_too_hard]
task = "pump"
runner_args = ["--mistake", "too_hard"]
"""
