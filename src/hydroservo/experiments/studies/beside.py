"""One computation beside this process: :class:`Beside` runs a function in a forked process
while the caller goes on (:func:`hydroservo.experiments.studies.reproduction.run_studies`
computes there its analyses that run no simulation and, with a warm cache, the printed PID's
single run at 1 µs, :func:`~hydroservo.experiments.studies.reproduction.beside_simulations`,
while the other simulations run here)."""

from __future__ import annotations

__all__ = ["Beside"]


class Beside:
    """``fn()`` computed in a forked process while this one goes on (:meth:`result` waits for it),
    or here, at :meth:`result`, where ``fork`` is not available or the process fails to start or
    dies (``elsewhere`` then says which). The package's batches run on a pool of Python threads
    that a forked child replaces with its own (:func:`hydroservo.simulation.kernel.run_threaded`),
    so ``fn`` may simulate (the report's
    :func:`~hydroservo.experiments.studies.reproduction.beside_simulations` does)."""

    def __init__(self, fn, enabled: bool = True):
        import multiprocessing

        self.fn, self.future, self.pool, self.elsewhere = fn, None, None, False
        if enabled and "fork" in multiprocessing.get_all_start_methods():
            from concurrent.futures import ProcessPoolExecutor

            try:
                self.pool = ProcessPoolExecutor(max_workers=1, mp_context=multiprocessing.get_context("fork"))
                self.future = self.pool.submit(fn)
            except OSError:
                self.future = None

    def result(self):
        from concurrent.futures.process import BrokenProcessPool

        try:
            if self.future is not None:
                try:
                    out = self.future.result()
                    self.elsewhere = True
                    return out
                except BrokenProcessPool:
                    pass
            return self.fn()
        finally:
            if self.pool is not None:
                self.pool.shutdown()
