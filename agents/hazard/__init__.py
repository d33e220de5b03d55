"""The hazard watch: find the walkers and vehicles in the camera image, and brake for those in the plan's path.

VTGNet's plan hedges before a walker who steps out (it slows to about 7 m/s where the expert stops), and a
classifier of "brake now" on the same fixed trunk sees no more than the plan (``agents.brake``). The
simulator labels every pixel for free (``python -m vtg_gym.collect --semantic``), so a small network
trained on those labels from scratch, at the camera's own 88x200, can say where the road users are
(``agents.hazard.model``). Their lowest cells lie on the ground: with the camera's pose on the vehicle they
give a position on the road (``agents.hazard.ground``), and one inside the corridor the plan's path sweeps,
nearer than the distance the vehicle needs to stop (``agents.hazard.corridor``), makes the vehicle brake
(``agents.hazard.watch``: an automatic emergency brake). ``agents.hazard.train`` trains the network.
"""
