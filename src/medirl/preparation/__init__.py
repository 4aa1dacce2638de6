"""``medirl data prepare`` and ``medirl data stats|show`` as a library, above gaze and maps."""
