"""Robustness campaigns: thousands of Monte Carlo runs over grids of scenario keys, on Dask.

A campaign file (:mod:`runtime.campaign.spec`) names a scenario, the controllers to
compare, the number of draws, a root seed, the distributions of ``[vary]`` (one value
per draw) and the values of ``[grid]`` (full factorial), each by the scenario's own
dotted keys (:mod:`runtime.campaign.overrides`). :mod:`runtime.campaign.plan` turns it
into draws with seeds keyed by (grid point, draw), every controller running the same
draw; :mod:`runtime.campaign.execute` runs the missing ones on a Dask cluster
(:mod:`runtime.campaign.cluster`: local on 127.0.0.1, or an existing scheduler) through
:mod:`runtime.campaign.worker`, flushes rows in batches (:mod:`runtime.campaign.store`)
and writes runs.parquet, summary.json (:mod:`runtime.campaign.summary`) and report.html
(:mod:`runtime.campaign.report`). The command is ``formation campaign``.
"""
