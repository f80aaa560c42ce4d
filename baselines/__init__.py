"""Linearised analysis and classical controllers with python-control (to come, issue 5)."""
