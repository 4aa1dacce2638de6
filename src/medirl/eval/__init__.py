"""Saliency and scanpath metrics, baselines and aggregation."""
