"""``python -m screwgrasp`` runs the CLI."""

from screwgrasp.cli import main

main()
