"""``python -m medirl`` runs the CLI."""

from medirl.cli.main import main

main()
