"""One BLAS thread for optnano's small dense problems.

The tuner's linear algebra works on matrices of a few tens of rows (sampled plants, closed-loop
poles, the verifier's responses), thousands of times per solve.  A multi-threaded BLAS splits
each of them across the cores and spins its threads between calls: on this project's 2-core
machine that cost the tuner up to twice its CPU time and made it slower, not faster.
:func:`one_blas_thread` limits every BLAS library loaded in the process (through threadpoolctl)
for the duration of a block and restores the previous limits after it.
"""

from __future__ import annotations

from contextlib import contextmanager
from typing import Iterator

from threadpoolctl import ThreadpoolController

__all__ = ["one_blas_thread"]

_CONTROLLER: ThreadpoolController | None = None


def _controller() -> ThreadpoolController:
    """The process's thread-pool controller (built once: it inspects the loaded libraries)."""
    global _CONTROLLER
    if _CONTROLLER is None:
        _CONTROLLER = ThreadpoolController()
    return _CONTROLLER


@contextmanager
def one_blas_thread() -> Iterator[None]:
    """Run the block with every loaded BLAS limited to one thread (previous limits restored)."""
    with _controller().limit(limits=1, user_api="blas"):
        yield
