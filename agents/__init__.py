"""Stable-Baselines3 agents for SpurGear-v0 (torch and stable-baselines3 live here only)."""
