"""Campaigns: ``usv sweep``, a grid and/or Monte Carlo of any scenario, each case run in
process on a pool of local processes or a Dask cluster.

- ``grid``: the ``--set`` axes, ``--vary`` distributions, ``--threshold`` (parsing only);
- ``cases``: a case is the scenario's raw data with dotted-key overrides, ``case_id`` its
  hash; running one case (the worker's function);
- ``engines``: ``local`` (worker processes) and ``dask`` (``dask.distributed``);
- ``store``: ``results.csv`` appended as cases finish, ``results.parquet``, resume;
- ``report``: ``sweep.json`` statistics, heatmaps and histograms;
- ``progress``: a tqdm bar on a terminal, plain lines otherwise;
- ``cli``: the ``usv sweep`` command.
"""
