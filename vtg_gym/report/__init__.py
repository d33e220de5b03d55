"""``python -m vtg_gym.report RUN_DIR [RUN_DIR ...] --out REPORT_DIR``: one self-contained HTML page
(and the same tables as markdown) from benchmark runs. See ``vtg_gym.report.build``."""
