"""Demonstration data for the policy: recorded HIL episodes into LeRobot datasets (record: the recorder of
``make demos``), the §5 dataset schema (schema), the one observation builder used by training and the policy node
(observation), normalisation statistics (normalize), loading / filtering / splitting a LeRobot dataset and batching
it (dataset), and a synthetic set for tests and sizing (synthetic). Importing this package imports nothing heavy;
the submodules import what they need."""
