"""Datasets: one interface for videos, frames, fixations and metadata."""
