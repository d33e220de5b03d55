"""Other road users: the ``Traffic`` protocol and ``empty`` traffic (``base``), and the ``dynamic``
traffic of vehicles and pedestrians (``dynamic``), which registers itself in ``TRAFFIC_KINDS`` here."""

from vtg_gym.traffic import dynamic as _dynamic  # noqa: F401  (registers "dynamic")
