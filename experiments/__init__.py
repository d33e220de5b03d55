"""Scripts that regenerate the paper's offline tables and figures and measure speed.

Run them from the repository root as modules, e.g. ``python -m experiments.table2 --data DATA``.
"""
