"""``python -m vtg_gym.collect``: record expert driving with AddNoise perturbations into a dataset.

The expert (``vtg_gym.expert``) drives random routes in every requested condition (town x vehicle x
traffic x weather) while ``vtg_gym.wrappers.AddNoise`` perturbs its steering every 6 s, so the data
holds recoveries from off-centre and off-orientation errors (paper section V-A1). Each episode is one
``.npz`` of the episode store (``vtg_gym.dataset``), written atomically by the worker that drove it:
an interrupted run (Ctrl-C, a killed worker or collector) loses only the episodes in progress, and
``--resume`` records exactly the missing ones. ``--minari-id`` exports the result to Minari at the end
(``vtg_gym.dataset.minari_export``). See ``python -m vtg_gym.collect --help``.
"""

from vtg_gym.collect.plan import CollectConfig, EpisodeSpec

__all__ = ["CollectConfig", "EpisodeSpec", "main"]


def main(argv=None) -> int:
    from vtg_gym.collect.cli import main as _main

    return _main(argv)
