"""``agv bench fields``: success rates over seeded random obstacle fields (docs/benchmark.md).

- ``task``: one run (scenario text, mode) in a worker process, returned as a plain row;
- ``results``: ``results.csv``, appended row by row and read back for reruns;
- ``pools``: local processes or a Dask distributed cluster;
- ``engine``: the sweep itself (fields, pending runs, progress);
- ``stats``, ``report``, ``plots``: ``summary.md``, ``success_rate.png``, ``time_ratio.png``;
- ``command``: the command line's arguments and their checks.
"""
