"""Support for every layer: argument checks, memory budget, atomic outputs, BLAS threads,
figures. Imports nothing of the package above it."""
