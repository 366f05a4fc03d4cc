"""One BLAS thread while the library's own small linear algebra runs in parallel work.

numpy and scipy ship OpenBLAS, which starts a thread per core for a large enough product
and leaves it spinning after. The library's matrices are small (18 x 18 loop Jacobians,
stacked regressors of a few thousand rows), and its parallel work already fills every core
(a sweep's threads or processes): BLAS threads then only compete with them and spin. The
identification loop measured 0.96 s wall and 1.60 s of CPU with OpenBLAS's threads, 0.71 s
and 0.70 s with one.

``one_blas_thread()`` limits every loaded BLAS to one thread for its body and restores
the setting after (threadpoolctl's ``threadpool_limits``). OpenBLAS's limit is process-wide,
so threadpoolctl lets one Python thread at a time control it: the outermost caller's thread
(a sweep's driver, whose worker threads then run inside its limit); a caller in another
thread meanwhile changes nothing, and nothing stays changed after the controlling caller
leaves. The user's own numpy calls in other threads run with one BLAS thread during ours,
never after.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

from threadpoolctl import threadpool_limits


@contextmanager
def one_blas_thread() -> Iterator[None]:
    """Run the body with one BLAS thread; the setting is restored after (nested calls
    and calls from other threads meanwhile included)."""
    with threadpool_limits(limits=1, user_api="blas"):
        yield
