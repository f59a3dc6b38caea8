"""Executors of the benchmark matrix: each runs a list of tasks and hands every record to a sink.

- :mod:`.process_pool` (``executor="process"``): isolated worker processes on this machine.
- :mod:`.dask_cluster` (``executor="dask"``): the same tasks on a ``dask.distributed`` cluster.
- :mod:`.isolated`: the isolated worker process both use, and the deadlines that turn a hang into a
  ``time_limit`` record and a crash into an ``error`` record.
"""
