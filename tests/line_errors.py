"""A line file refused with file, line and key: the shared assertion of the schema tests."""

from __future__ import annotations

import pytest

from webtension.errors import ParameterError
from webtension.sim import parse_line


def assert_refused(text: str, key: str, allowed: str, *, filename: str = "osu.toml",
                   line_no: int | None = None) -> str:
    """Parse ``text``; assert the error names ``filename``, the line of ``key`` (its last
    occurrence at the start of a line unless ``line_no`` is given), ``key`` and ``allowed``."""
    if line_no is None:
        line_no = max(i for i, ln in enumerate(text.splitlines(), 1) if ln.startswith(key + " "))
    with pytest.raises(ParameterError) as info:
        parse_line(text, filename=filename)
    msg = str(info.value)
    assert msg.startswith(f"{filename}:{line_no} ["), msg
    assert f"] {key}:" in msg and allowed in msg, msg
    return msg
