"""Fixation maps, mean maps and important-frame sampling."""
