"""Benchmark sweeps (``envmanip bench``, `docs/contract.md` section 6): scenes x strategies x walk
planners x costs x seeds, each run in a fresh process, the rows recorded as the runs end, and
a report (with how the runs kept their time limits).

- `runs`: the run matrix (`RunSpec`), a run's row (`RunRow`), solving one run in-process.
- `worker`: the process of one run.
- `executors`: where runs execute (local processes, or a Dask cluster), time limits, crashes.
- `results`: ``results.json`` / ``results.csv`` and the plans, rewritten as each run ends.
- `sweep`: runs what is not recorded yet (``--resume``) and records each row as its run ends
  (the walk efficiency comes with the plan, `envmanip_tamp.plan.walk_bound`).
- `summary`, `plots`, `report`: statistics, PNG plots, ``report.md`` and ``report.html``.
"""
