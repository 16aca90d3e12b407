"""Transmission synthesis (issue 17): docs/synthesis.md."""
