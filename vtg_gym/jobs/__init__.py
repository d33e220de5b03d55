"""The run machinery that the collector and the benchmark share: building their envs (``envs``), the
episode process pool (``pool``) and the loop that drives it with a progress bar (``run_all``)."""
