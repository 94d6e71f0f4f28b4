"""The policy runtime: the chunk-source process interface (chunk_source.py) that every policy runs behind, and
its implementations: the scripted press (scripted.py, on position IK from arm_ik.py), the segment programs of the
calibration and tuning tools (program.py) and the learned policy's node (policy_node.py: a trained bundle behind
the same interface, torch or the C engine). Imports no torch."""
from .chunk_source import FRAME_PERIOD_US, NUM_JOINTS, NoChunk, Policy, Prediction, check_state, make_chunk, serve, stamp_utime

__all__ = ["FRAME_PERIOD_US", "NUM_JOINTS", "NoChunk", "Policy", "Prediction", "check_state", "make_chunk", "serve", "stamp_utime"]
