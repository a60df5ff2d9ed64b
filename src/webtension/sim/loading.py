"""Reading a line: a TOML file, or a built-in line by name."""

from __future__ import annotations

from pathlib import Path

from webtension.errors import ParameterError
from webtension.io.bounded import read_input_text
from webtension.sim.guards import check_dancer_strokes
from webtension.sim.line import Line, builtin_line_path, list_lines
from webtension.sim.schema import parse_line

__all__ = ["load_line"]


def load_line(name_or_path: str | Path) -> Line:
    """Read a line from a TOML file, or a built-in line by name.

    Parameters
    ----------
    name_or_path : str or Path
        A path to a ``.toml`` file, or the name of a built-in line (``"osu"``, ``"fife"``).

    Returns
    -------
    Line
        The validated line.

    Raises
    ------
    ParameterError
        The file is missing or invalid, or a dancer's stroke would shorten a span to zero
        (:func:`webtension.sim.guards.check_dancer_strokes`).
    """
    text_name = str(name_or_path)
    path = Path(text_name)
    if not path.suffix and not path.exists() and text_name in list_lines():
        path = builtin_line_path(text_name)
    if not path.exists():
        raise ParameterError("line", text_name, f"an existing TOML file or one of the built-in "
                             f"lines {list_lines()}")
    text = read_input_text(path, "line")  # no /dev/zero, FIFO, 2 GB or binary file
    line = parse_line(text, filename=path.name, path=str(path))
    return check_dancer_strokes(line)  # spans stay positive over every dancer's stroke
