"""Mesh-stiffness models behind one interface, a registry of them by name, tooth faults."""
