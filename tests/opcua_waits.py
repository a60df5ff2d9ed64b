"""Bounded waits of the OPC UA tests: every scenario and every poll ends by itself."""

from __future__ import annotations

import asyncio
from typing import Any


def run_bounded(coro: Any, timeout: float = 120.0) -> Any:
    """Run ``coro`` in a new event loop, cancelled after ``timeout`` seconds."""
    async def bounded() -> Any:
        return await asyncio.wait_for(coro, timeout)
    return asyncio.run(bounded())


async def wait_until(predicate: Any, timeout: float) -> bool:
    """Poll ``await predicate()`` every 50 ms until it is true (True) or ``timeout`` s pass."""
    loop = asyncio.get_running_loop()
    end = loop.time() + timeout
    while loop.time() < end:
        if await predicate():
            return True
        await asyncio.sleep(0.05)
    return False
