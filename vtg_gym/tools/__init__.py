"""Command-line tools that show the suite rather than make it up: each is ``python -m vtg_gym.tools.<name>``.

* ``demo``: the Quickstart's main job (``make demo``): a small expert dataset, its check, a short benchmark
  and the pictures, end to end.
* ``pictures``: each town from above with a route, and camera and chase views.
* ``traffic_video``: a GIF and PNG frames of a drive in dynamic traffic.
* ``weather_contact_sheet``: one viewpoint in the five weathers and both towns.
* ``write_urdfs``: the vehicle URDFs rewritten from their specs (after changing one).

Nothing in the library imports them (the top layer of the README's Architecture).
"""
