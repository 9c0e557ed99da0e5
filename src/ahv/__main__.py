"""``python -m ahv`` runs the command line."""

from ahv.cli import main

main()
