"""Training: ``python -m agents.train --model NAME --data PATH --out DIR`` (see ``agents.train.config``)."""
