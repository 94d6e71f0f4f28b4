"""Sizes and helpers of the data and training tests (tests/host_policy/test_dataset.py, test_training.py)."""
import os

TINY_EPISODES_PER_TASK = 3  # per task: 1 validation + 2 training episodes
TINY_FRAMES = 48  # per episode (1.6 s at 30 Hz): every episode holds an approach, a contact and a retreat
TINY_IMAGE_HW = (24, 32)  # camera resolution [px]; the tiny preset's model sees 16x16
FAILED_EVERY = 7  # episodes 6 and 13 are flagged failed: the filter must drop them


def write_tiny_dataset(root: str) -> str:
    os.environ.setdefault("SVT_LOG", "1")  # SVT-AV1's banner on every episode adds nothing to a test log
    from host_policy.data.synthetic import write_dataset
    return write_dataset(root, TINY_EPISODES_PER_TASK, TINY_FRAMES, TINY_IMAGE_HW, seed=3, failed_every=FAILED_EVERY)
