# Copyright 2026 The redelta authors
# SPDX-License-Identifier: Apache-2.0
"""Where evaluations run: in this process (:class:`SerialExecutor`) or on a Dask cluster
(:class:`DaskExecutor`: an embedded LocalCluster of single-threaded worker processes, or an
existing scheduler, used as it is).

Work goes out in batches (a list of items per Dask task, :func:`batches`; by default of
shrinking lengths, :func:`guided_sizes`) and comes back in the order it went out, whichever
worker ran it and whenever it finished, so a search's results do not depend on the
scheduling.  The task is sent to the workers once per run (scattered), not with every batch.
"""

import math
import os

from .evaluation import evaluate_batch

GUIDED_SHARE = 2        # a batch takes 1 / (GUIDED_SHARE * workers) of the items left


def batches(items, sizes):
    """``items`` cut into consecutive lists of the lengths ``sizes`` (their sum: len(items))."""
    out, start = [], 0
    for size in sizes:
        out.append(items[start:start + size])
        start += size
    return out


def fixed_sizes(count, size):
    """Batch lengths of ``size`` for ``count`` items (the last one shorter)."""
    return [min(size, count - start) for start in range(0, count, size)]


def guided_sizes(count, workers):
    """Batch lengths for ``count`` items on ``workers`` workers, each batch
    ceil(remaining / (GUIDED_SHARE * workers)) items (guided self-scheduling): large batches
    first, where a task's overhead counts, then ever smaller ones down to single items, so
    that the last tasks of a generation (a feasible design costs far more than one rejected
    early) end at about the same time on every worker.
    """
    sizes, left = [], count
    while left > 0:
        sizes.append(max(1, math.ceil(left / (GUIDED_SHARE * max(workers, 1)))))
        left -= sizes[-1]
    return sizes


class SerialExecutor:
    """Every batch in this process, one after the other (tests, benchmarks, one core)."""

    workers = 1
    address = 'in-process'

    def __init__(self, batch_size=None):
        self.batch_size = batch_size

    def sizes(self, count):
        """The batch lengths of a call with ``count`` items (all in one without a size)."""
        return fixed_sizes(count, self.batch_size or max(count, 1))

    def run(self, function, task, items):
        """[function(task, batch) for each batch], flattened: one result per item, in order."""
        items = list(items)
        return [result for batch in batches(items, self.sizes(len(items)))
                for result in function(task, batch)]

    def evaluate(self, task, designs):
        """[(record, timings)] of ``designs`` (:func:`..evaluation.evaluate_batch`)."""
        return self.run(evaluate_batch, task, designs)

    def close(self):
        """Nothing to release."""

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


class DaskExecutor(SerialExecutor):
    """Batches as Dask tasks.  ``scheduler``: the address of a running scheduler
    (``tcp://host:8786``), whose workers must have redelta installed; otherwise an embedded
    LocalCluster of ``workers`` processes (default: one per core) with one thread each.
    ``batch_size`` None: :func:`guided_sizes` per call.
    """

    def __init__(self, scheduler=None, workers=None, batch_size=None):
        import logging

        from dask.distributed import Client, LocalCluster
        super().__init__(batch_size)
        # the scheduler and the nannies live in this process: their news is not the user's
        logging.getLogger('distributed').setLevel(logging.ERROR)
        self.cluster = None
        if scheduler:
            self.client = Client(scheduler)
        else:
            count = workers if workers else (os.cpu_count() or 1)
            if count < 1:
                raise ValueError(f'--workers: expected at least 1, got {count}')
            # no dashboard; the scheduler's HTTP endpoints on a free port, not 8787, so that
            # several clusters on one machine do not contend for it
            self.cluster = LocalCluster(n_workers=count, threads_per_worker=1, processes=True,
                                        dashboard_address=None, silence_logs=logging.ERROR,
                                        scheduler_kwargs={'dashboard_address': ':0'})
            self.client = Client(self.cluster)
            self.client.wait_for_workers(count)
        self.address = self.client.scheduler.address
        self._scattered = {}

    @property
    def workers(self):
        """The workers the scheduler has now."""
        return max(len(self.client.scheduler_info()['workers']), 1)

    def _shared(self, task):
        """The task on every worker, sent once (Dask futures, keyed by the object)."""
        key = id(task)
        if key not in self._scattered:
            self._scattered[key] = (task, self.client.scatter(task, broadcast=True,
                                                              hash=False))
        return self._scattered[key][1]

    def sizes(self, count):
        """The batch lengths of a call with ``count`` items (without a size: guided_sizes)."""
        if self.batch_size:
            return fixed_sizes(count, self.batch_size)
        return guided_sizes(count, self.workers)

    def run(self, function, task, items):
        items = list(items)
        if not items:
            return []
        shared = self._shared(task)
        futures = [self.client.submit(function, shared, batch, pure=False)
                   for batch in batches(items, self.sizes(len(items)))]
        return [result for batch in self.client.gather(futures) for result in batch]

    def close(self):
        self._scattered.clear()
        self.client.close()
        if self.cluster is not None:
            self.cluster.close()
