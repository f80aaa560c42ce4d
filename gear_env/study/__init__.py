"""The paper's study: its data, the sweeps, and the report of ``spurgear reproduce``."""
