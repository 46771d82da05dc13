"""The ``trocar`` command line (typer). The top layer: it may import every other package."""
