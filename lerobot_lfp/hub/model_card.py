"""The model card of a pushed policy: its type, its training data and its measured results.

The policy class writes the head of the card (its `generate_model_card` calls `card_head`, which names the
lerobot_lfp type);
the results come from lerobot-eval's `eval_info.json` when one is given, and the card says so when none is.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

from lerobot_lfp.hub.errors import HubError


def card_head(dataset_repo_id: str, model_type: str, license: str | None, tags: list[str] | None):
    """The card LeRobot's template would write, naming the plugin type (the template says "Model type not
    recognized" for plugin types)."""
    from huggingface_hub import ModelCard, ModelCardData

    data = ModelCardData(license=license or "apache-2.0", library_name="lerobot", pipeline_tag="robotics",
                         tags=sorted(set(tags or []) | {"robotics", "lerobot", "lerobot_lfp", model_type}),
                         model_name=model_type, datasets=dataset_repo_id)
    body = (f"# {model_type} (lerobot_lfp)\n\nPolicy type `{model_type}` from lerobot_lfp (Learning Latent Plans "
            f"from Play, Lynch et al. 2019), trained on `{dataset_repo_id}`. Load it with `--policy.path` once "
            "the `lerobot_policy_lfp` package is installed.\n")
    return ModelCard(f"---\n{data.to_yaml()}\n---\n\n{body}")


def training_dataset(folder: Path, override: str | None = None) -> str:
    """The dataset repo id the policy was trained on: `override`, else the folder's train_config.json."""
    if override:
        return override
    from lerobot_lfp.evaluation.runner import trained_dataset

    repo_id = trained_dataset(folder).get("repo_id")
    if repo_id:
        return str(repo_id)
    raise HubError(f"{folder} has no train_config.json naming its dataset; pass --dataset-repo-id USER/NAME so the "
                   "model card can name the training data")


def results_markdown(eval_info: Path | None) -> str:
    """The card's results section, from lerobot-eval's eval_info.json (or a note that none were supplied)."""
    if eval_info is None:
        return "## Results\n\nNo evaluation results were supplied with this upload.\n"
    try:
        info = json.loads(Path(eval_info).read_text())
        overall = info["overall"]
        pc, n = float(overall["pc_success"]), int(overall["n_episodes"])
    except (OSError, json.JSONDecodeError, KeyError, TypeError, ValueError) as e:
        raise HubError(f"--eval-info {eval_info}: expected lerobot-eval's eval_info.json with "
                       f"overall.pc_success and overall.n_episodes ({type(e).__name__}: {e})") from None
    lines = ["## Results", "", f"Measured with `lerobot-eval` (`{Path(eval_info).name}`): **{_pc(pc)} success over "
             f"{n} episodes**.", ""]
    groups = info.get("per_group") or {}
    if groups:
        lines += ["| group | success | episodes |", "|---|---|---|"]
        lines += [f"| {g} | {_pc(float(v.get('pc_success', math.nan)))} | {int(v.get('n_episodes', 0))} |"
                  for g, v in sorted(groups.items())]
        lines.append("")
    return "\n".join(lines)


def _pc(value: float) -> str:
    return "n/a" if math.isnan(value) else f"{value:.1f}%"


def policy_model_card(folder: Path, eval_info: Path | None = None, dataset_repo_id: str | None = None) -> str:
    """README.md text for the policy in `folder`."""
    import lerobot_lfp

    lerobot_lfp.register()
    from lerobot.configs.policies import PreTrainedConfig
    from lerobot.policies.factory import get_policy_class
    from lerobot.policies.pretrained import PreTrainedPolicy

    config = json.loads((Path(folder) / "config.json").read_text())
    policy_type = config["type"]
    dataset = training_dataset(folder, dataset_repo_id)
    cfg = PreTrainedConfig.from_pretrained(str(folder))
    cfg.device = "cpu"  # only to write the card: loading also proves the weights match the config
    policy: PreTrainedPolicy = get_policy_class(policy_type).from_pretrained(str(folder), config=cfg)
    card = policy.generate_model_card(dataset, policy_type, config.get("license"), config.get("tags"))
    return f"{str(card).rstrip()}\n\n{results_markdown(eval_info)}"
