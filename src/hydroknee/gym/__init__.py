"""A Gymnasium environment on the simulator's own loop: ``hydroknee/KneeExo-v0``.

Importing this package registers the environment::

    import gymnasium
    import hydroknee.gym  # noqa: F401  (registers hydroknee/KneeExo-v0)

    env = gymnasium.make("hydroknee/KneeExo-v0", preset="physical")

(or, without the import, ``gymnasium.make("hydroknee.gym:hydroknee/KneeExo-v0")``).
Needs the optional dependency ``gymnasium`` (``pip install 'hydroknee[gym]'``).

Modules: :mod:`.env` (the environment), :mod:`.spaces` (channels, scales, bounds),
:mod:`.kernel` (the compiled step on the simulator's kernels), :mod:`.episode` (the
scenario and each episode's arrays), :mod:`.randomize` (domain randomisation from the
sweep's distributions), :mod:`.policies` (the built-in laws as policies).
``docs/gym.md`` documents it.
"""

from __future__ import annotations

from ..optional import require

gymnasium = require("gymnasium", "hydroknee.gym")

#: The environment's id.
ENV_ID = "hydroknee/KneeExo-v0"

if ENV_ID not in gymnasium.registry:
    gymnasium.register(id=ENV_ID, entry_point="hydroknee.gym.env:KneeExoEnv")

from .env import KneeExoEnv  # noqa: E402

__all__ = ["ENV_ID", "KneeExoEnv"]
