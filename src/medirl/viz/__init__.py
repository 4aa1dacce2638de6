"""Visualisation: overlays, plots and pictures for people to check."""
