"""taohil: the Python plumbing of the HIL stack that tools, tests and benches share (see env.py)."""
