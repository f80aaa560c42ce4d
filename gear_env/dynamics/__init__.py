"""Exact piecewise-LTI propagation, simulation results, energy balance."""
