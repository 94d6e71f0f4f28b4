"""The policy runtime: the chunk-source process interface (chunk_source.py) that every policy runs behind, and
its implementations: the scripted press (scripted.py, on position IK from arm_ik.py); the learned policy's node
comes next. Imports no torch."""
from .chunk_source import FRAME_PERIOD_US, NUM_JOINTS, Policy, Prediction, check_state, make_chunk, serve, stamp_utime

__all__ = ["FRAME_PERIOD_US", "NUM_JOINTS", "Policy", "Prediction", "check_state", "make_chunk", "serve", "stamp_utime"]
