"""The ``webtension`` command line (typer)."""
