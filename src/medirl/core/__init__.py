"""The ground floor: the config base, the basic data types, the driving tasks and the patch grid.

It imports nothing else of medirl; every other package stands on it (docs/architecture.md).
"""
