"""``python -m webtension``: the command-line interface."""

from webtension.cli.main import main

if __name__ == "__main__":
    main()
