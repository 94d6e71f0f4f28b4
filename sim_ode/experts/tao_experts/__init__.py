"""tao_experts: the scripted experts of the paper's tasks (issue 16), one module per task (pump.py, wipe.py, ...),
each a host_policy.runtime ``Policy`` that plans from the emulator's privileged ground truth (TAO_SIM_TRUTH) and
acts only through the chunk interface the learned policy uses. Shared plumbing: common.py.

    python -m tao_experts.pump --seed 3          (tools/hil_run.py --task pump runs it by itself)
"""
EXPERTS = ("pump", "wipe", "peel", "cut", "blind_box")  # task name -> module tao_experts.<task>
