"""TAO-Force policy (paper Sec. IV-B), by role:

- ``host_policy.model``: the network in torch, its weight file and the cffi binding of its C twin (``cengine/``);
- ``host_policy.runtime``: the chunk-source process interface any policy runs behind (LCM states in, chunks out)
  and its scripted implementation.

Nothing is imported here: ``host_policy.runtime`` must not pull in torch.
"""
