"""Training of the base policy and of every adapted variant (paper Sec. IV-C): configs/ (one TOML per variant,
presets for tests and GPUs), config (their schema), trainer (the loop, DDP, checkpoints, validation), dropout
(force-attentive modality dropout), metrics (CSV, loss curves), export (weight file + stats + manifest with the
C-vs-torch parity), suite (every variant in order: `make train`). Command line: `python -m host_policy.train`."""
