"""Discovery shim: LeRobot 0.4.4 imports every distribution named `lerobot_policy_*` by that name.

Importing it registers lerobot_lfp's env (and, as they land, its policies) in any LeRobot CLI.
"""

import lerobot_lfp

lerobot_lfp.register()
