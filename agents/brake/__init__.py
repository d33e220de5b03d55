"""The brake watch: a classifier that says "brake hard now" from the camera, beside a trajectory model.

A trajectory model trained to regress the expert's plan averages the futures it cannot tell apart: before
a walker who may step out, half "drive on" and half "stop" is a plan that slows to 7 m/s and hits at
speed (``experiments/results/reaction_time/``). A classifier trained with cross-entropy on the same
question does not average: it gives the probability of the stop, and a threshold turns it into a
decision (the brake classifier of LAV, Chen & Kraehenbuehl 2022). ``agents.brake.model`` holds the
network, ``agents.brake.labels`` the target, ``agents.brake.train`` its training and
``agents.brake.watch`` its use in the closed loop.
"""
