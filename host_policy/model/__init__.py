"""The TAO-Force network in torch (config, backbone, force encoders, fusion, DiT, policy), its weight file
(weights, export), the cffi binding of the C engine (c_backend) and random-weight fixtures."""
from .config import Fusion, PolicyConfig, tiny_config
from .policy import Runner, TaoForcePolicy, batch_obs

__all__ = ["Fusion", "PolicyConfig", "tiny_config", "TaoForcePolicy", "Runner", "batch_obs"]
