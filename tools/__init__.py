"""Development tools of the repository (not installed): import-linter contract types."""
