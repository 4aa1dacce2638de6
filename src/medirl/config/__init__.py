"""The root config (every section under one strict model), the training section and run folders.

The config base (:mod:`medirl.core.config`) is on the ground floor; this package composes the
sections of the floors below it, so only training, experiments and the CLI import it.
"""
