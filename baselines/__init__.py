"""Linearised analysis and classical controllers for the gearbox, with python-control.

``baselines.linear``: the averaged model as ``control.ss`` and its modes;
``baselines.controllers``: zero, LQR, harmonic feed-forward and periodic LQR policies;
``baselines.evaluate``: the evaluation protocol shared with the agents.
"""
