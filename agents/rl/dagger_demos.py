"""imitation's ``DAggerTrainer`` with its demonstrations kept at the observation space's dtype
(read through :func:`agents.rl.demos.load`).

imitation 1.0.1 saves each round's trajectories through HuggingFace ``datasets`` and reads them back as
float64, then keeps every round's trajectories and their flattened transitions (obs and next_obs) in
memory. With the flat camera vector (``vtg_gym.wrappers.flat_camera``, 13,204 floats at 44 x 100) that
is about 0.3 MB per expert label: the camera DAgger of ``experiments/results/rl`` reached 20.4 GB and was
killed at about 36k labels on a 24 GB machine. Cast back to the space's float32, the same labels take
half; the values are the ones the expert labelled (float32 to float64 and back is exact).
"""

from __future__ import annotations

from imitation.algorithms import dagger
from imitation.data import rollout, types

from agents.rl import demos


class SpaceDtypeDAggerTrainer(dagger.DAggerTrainer):
    """A ``DAggerTrainer`` whose loaded demonstrations have the venv's observation dtype."""

    def _load_all_demos(self) -> tuple[types.Transitions, list[int]]:
        dtype = self.venv.observation_space.dtype
        num_demos_by_round = []
        for round_num in range(self._last_loaded_round + 1, self.round_num + 1):
            paths = self._get_demo_paths(self._demo_dir_path_for_round(round_num))
            for p in paths:
                self._all_demos.extend(demos.load(p, dtype))
            num_demos_by_round.append(len(paths))
        return rollout.flatten_trajectories(self._all_demos), num_demos_by_round
