"""``ahv.gym``: the flexible air-breathing hypersonic vehicle as a Gymnasium environment (extra ``ahv[gym]``).

Importing it registers ``ahv/FlexibleAHV-v0``::

    import gymnasium
    import ahv.gym  # noqa: F401 - registers the environment

    env = gymnasium.make("ahv/FlexibleAHV-v0")                      # a single environment
    envs = gymnasium.make_vec("ahv/FlexibleAHV-v0", num_envs=64,
                              vectorization_mode="vector_entry_point")  # all 64 in one compiled call

(``gymnasium.make("ahv.gym:ahv/FlexibleAHV-v0")`` imports it too.) The environment: :mod:`ahv.gym.env`;
the batched one: :mod:`ahv.gym.vector`; the task, spaces and reward: :mod:`ahv.gym.task`; reference
policies: :mod:`ahv.gym.policies`; docs/gym.md.
"""

from __future__ import annotations

try:
    import gymnasium
except ImportError as exc:  # pragma: no cover - the extra is not installed
    raise ImportError("ahv.gym needs gymnasium: pip install 'ahv[gym]'") from exc

ENV_ID = "ahv/FlexibleAHV-v0"
"""The environment's id."""

__all__ = ["ENV_ID"]


def register() -> None:
    """Register :data:`ENV_ID` with Gymnasium (idempotent)."""
    if ENV_ID in gymnasium.registry:
        return
    gymnasium.register(
        id=ENV_ID,
        entry_point="ahv.gym.env:FlexibleAHVEnv",
        vector_entry_point="ahv.gym.vector:FlexibleAHVVectorEnv",
    )


register()
