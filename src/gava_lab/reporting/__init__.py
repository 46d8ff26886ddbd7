"""Tables and plots for the notebooks (``notebooks/*.py``), importable from scripts.

- :mod:`~gava_lab.reporting.tables`: plain RMSE tables from metric dicts (used by training).
- :mod:`~gava_lab.reporting.paper`: the paper's reported Table I / Table II numbers, as data.
- :mod:`~gava_lab.reporting.compare`: run selection, measured beside reported, the paper's
  5 s improvement over the best baseline.
- :mod:`~gava_lab.reporting.runinfo`: config facts of run directories (thresholds, AV
  penetration, overrides) and comparable-run selection.
- :mod:`~gava_lab.reporting.groups`: errors per speed bin / automation type, paired gains.
- :mod:`~gava_lab.reporting.data_efficiency`: GAVA and GAVA (-VM) against the share of the
  training vehicles (notebook 06, the claims ledger's row of ours).
- :mod:`~gava_lab.reporting.plots`, :mod:`~gava_lab.reporting.sector` (Fig. 1),
  :mod:`~gava_lab.reporting.scenes` (Fig. 3), :mod:`~gava_lab.reporting.study` (Optuna).
- :mod:`~gava_lab.reporting.explorer`: the interactive scene explorer (notebook 07);
  :mod:`~gava_lab.reporting.calibration`: coverage and reliability figures (notebook 08).
- :mod:`~gava_lab.reporting.outputs`: atomic PNG/CSV/markdown writing, missing-piece notes.
- :mod:`~gava_lab.reporting.experiments`: the tables' experiments and the commands that produce
  each notebook's runs, read from `conf/`.
- :mod:`~gava_lab.reporting.notebooks`: headless execution with parameters (and its CLI).

Submodules are imported on demand (``from gava_lab.reporting import plots``) so that importing
the package stays cheap.
"""
