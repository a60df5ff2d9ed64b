"""What every experiment receives: the seed, the run size and a progress callback.

Examples
--------
>>> ctx = RunContext(seed=7)
>>> float(ctx.rng("endless").normal()) == float(RunContext(seed=7).rng("endless").normal())
True
>>> float(ctx.rng("endless").normal()) == float(ctx.rng("fife").normal())
False
"""

from __future__ import annotations

import hashlib
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

__all__ = ["RunContext"]


@dataclass
class RunContext:
    """Settings shared by every experiment of one ``reproduce`` run.

    Parameters
    ----------
    seed : int
        Master seed; each experiment draws from its own stream (:meth:`rng`), so results do not
        depend on the order experiments run in.
    quick : bool
        Shorter simulated durations and coarser grids (tests); the numbers are less accurate.
    progress : callable, optional
        ``progress(message)`` is called as work advances (the CLI shows it).
    """

    seed: int = 0
    quick: bool = False
    progress: Callable[[str], None] | None = None

    def rng(self, stream: str) -> np.random.Generator:
        """An independent, reproducible random generator for the named stream.

        Parameters
        ----------
        stream : str
            Name of the stream (an experiment and its run).

        Returns
        -------
        numpy.random.Generator
        """
        digest = hashlib.sha256(stream.encode("utf-8")).digest()
        return np.random.default_rng([self.seed, int.from_bytes(digest[:8], "little")])

    def stream_seed(self, stream: str) -> int:
        """A reproducible integer seed for the named stream (for APIs that take an int).

        Parameters
        ----------
        stream : str
            Name of the stream.

        Returns
        -------
        int
            A seed in ``[0, 2**31)``.
        """
        return int(self.rng(stream).integers(0, 2**31 - 1))

    def say(self, message: str) -> None:
        """Report progress.

        Parameters
        ----------
        message : str
            What is being done now.
        """
        if self.progress is not None:
            self.progress(message)

    def scale(self, full: float, quick: float) -> float:
        """``full`` normally, ``quick`` in a quick run.

        Parameters
        ----------
        full, quick : float
            The two values.

        Returns
        -------
        float
        """
        return quick if self.quick else full
