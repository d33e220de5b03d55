"""Learning agents for vtg_gym: VTGNet and its ablations, the offline baselines, CILRS / CILRS++,
their training (``python -m agents.train``), open-loop evaluation (``python -m agents.evaluate``),
metrics, and the rolling-buffer planner for closed-loop driving. See ``agents/README.md``."""
