"""Self-contained HTML reports: figures embedded as base64 PNG, atomic writes, works offline."""

from webtension.report.figures import figure_png, new_figure
from webtension.report.files import atomic_write_bytes, atomic_write_text, write_csv, write_json

__all__ = [
    "atomic_write_bytes",
    "atomic_write_text",
    "figure_png",
    "new_figure",
    "write_csv",
    "write_json",
]
