"""``python -m trocar``: the ``trocar`` command."""

from trocar.cli.app import main

main()
