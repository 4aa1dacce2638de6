"""Command-line interface (`medirl ...`)."""
