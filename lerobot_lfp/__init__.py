"""lerobot_lfp: Learning Latent Plans from Play (Lynch et al., CoRL 2019) as a LeRobot plugin.

Importing this package is cheap. `lerobot_lfp.register()` (called by the `lerobot_policy_lfp`
discovery shim that LeRobot's CLIs import) registers the playground env with LeRobot and gymnasium.
"""

from __future__ import annotations

import os

__version__ = "0.1.0"

# Headless rendering: MuJoCo picks its GL backend when it is first imported, so choose it here, before
# any submodule imports mujoco, unless the user chose one or a display is there.
if "MUJOCO_GL" not in os.environ and not os.environ.get("DISPLAY") and not os.environ.get("WAYLAND_DISPLAY"):
    os.environ["MUJOCO_GL"] = "egl"
    os.environ.setdefault("PYOPENGL_PLATFORM", "egl")


def register() -> None:
    """Register the playground env and the lmp / gcbc / bc / mtbc / mpc policy types with LeRobot."""
    from lerobot_lfp.envs import configuration_playground  # noqa: F401  (registers on import)
    from lerobot_lfp.envs.registration import register_gym_envs
    from lerobot_lfp.policies.bc import configuration_bc  # noqa: F401
    from lerobot_lfp.policies.common import processor_lfp  # noqa: F401  (the lfp_stack_goal step)
    from lerobot_lfp.policies.gcbc import configuration_gcbc  # noqa: F401
    from lerobot_lfp.policies.lmp import configuration_lmp  # noqa: F401
    from lerobot_lfp.policies.mpc import configuration_mpc  # noqa: F401
    from lerobot_lfp.policies.mtbc import configuration_mtbc  # noqa: F401

    register_gym_envs()
