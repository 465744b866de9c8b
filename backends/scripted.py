"""A scripted robot for tests: the ideal kinematic robot whose foot loads a script decides.

Unit tests of a behaviour often need a load profile that the terrain model would not give on
cue — a probe whose force drops at a chosen instant, a foot that never touches. The script
receives the backend time, the feet's world positions and the loads the kinematic model
computed, and returns the loads the robot should sense. Everything else (the body and feet
going where commanded, ground truth) is the kinematic backend's.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from bt_probe.backends.kinematic import KinematicBackend
from bt_probe.model.testbed import Testbed

#: script(time_s, feet_world (n x 3), model_loads (n,)) -> loads (n,) in N
LoadScript = Callable[[float, np.ndarray, np.ndarray], np.ndarray]


class ScriptedBackend(KinematicBackend):
    """KinematicBackend with the sensed foot loads replaced by `script`'s."""

    name = "scripted"

    def __init__(self, testbed: Testbed, script: LoadScript, seed: int = 0) -> None:
        super().__init__(testbed, seed=seed)
        self.script = script

    def _settle(self) -> None:
        super()._settle()
        scripted = np.asarray(
            self.script(self._time, self.feet_world(), self.loads.copy()), dtype=float
        )
        if scripted.shape != self.loads.shape:
            raise ValueError(
                f"load script returned shape {scripted.shape}, expected {self.loads.shape}"
            )
        self.loads = scripted
