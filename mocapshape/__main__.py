"""``python -m mocapshape`` runs the command line."""

from mocapshape.cli import main

main()
