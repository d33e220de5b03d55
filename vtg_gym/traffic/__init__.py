"""Other road users: the ``Traffic`` protocol and ``empty`` traffic (``base``), the ``dynamic``
traffic of vehicles and pedestrians (``dynamic``), and the table of kinds by name (``kinds``)."""
