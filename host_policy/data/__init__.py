"""Demonstration data: ``record`` turns recorded HIL episodes into LeRobot datasets (CONTRACTS.md §5)."""
