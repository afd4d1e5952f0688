"""lerobot-train's main, with each rank's weights written after every optimizer step: what
tests/test_train_smoke.py launches under `accelerate launch` to compare the ranks' weights.

LeRobot saves the main process's checkpoint only; this file observes lerobot-train's own `update_policy` (the step
runs unchanged) and writes `rank<N>.safetensors` into $LFP_RANK_WEIGHTS, N being the rank's process index."""

import os
from pathlib import Path

from lerobot.scripts import lerobot_train
from safetensors.torch import save_file

step = lerobot_train.update_policy


def update_and_write(*args, **kwargs):
    out = step(*args, **kwargs)
    policy = kwargs.get("policy", args[1] if len(args) > 1 else None)
    accelerator = kwargs["accelerator"]
    weights = accelerator.unwrap_model(policy).state_dict()
    folder = Path(os.environ["LFP_RANK_WEIGHTS"])
    folder.mkdir(parents=True, exist_ok=True)
    save_file({k: v.detach().cpu().contiguous() for k, v in weights.items()},
              str(folder / f"rank{accelerator.process_index}.safetensors"))
    return out


lerobot_train.update_policy = update_and_write

if __name__ == "__main__":
    lerobot_train.main()
