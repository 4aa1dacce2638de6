"""Loaders for the published driver-attention datasets."""
