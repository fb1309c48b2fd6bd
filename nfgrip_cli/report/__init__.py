"""Rendering: Markdown tables, FLL, console tables, CSV and plots. Reads results, never makes them."""
