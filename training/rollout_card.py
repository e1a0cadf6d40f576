"""The dataset card of an expert rollout: env, expert version, seeds and success table.

A card has a JSON form (kept in the Minari metadata under
:data:`~training.rollout_store.CARD_KEY`) and a Markdown form (the dataset folder's
``README.md`` and, without its title, the Minari ``description`` that ``minari show``
prints).
"""

from __future__ import annotations

import math
from typing import Any

from training.rollout_episode import FAILURE_CLASSES, INFO_KEYS, STRING_INFO_KEYS
from training.rollouts import RolloutConfig

#: Version of the card's JSON layout.
CARD_FORMAT = 1
#: How the string info keys are stored (the card says it too).
STRING_ENCODING = (
    "variable-length UTF-8 HDF5 strings ('' for none); Minari reads them back as bytes: "
    "training.rollout_store.decode_strings(episode.infos[key]) gives str"
)


def _json_safe(value: Any) -> Any:
    """``value`` with NaN and infinities as ``None`` (strict JSON)."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _json_safe(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_json_safe(v) for v in value]
    return value


def dataset_card(
    dataset_id: str, config: RolloutConfig, summary: dict[str, Any], version: str
) -> dict[str, Any]:
    """The card's JSON form.

    Args:
        dataset_id: Minari id.
        config: The rollout.
        summary: The run's report (:func:`training.rollouts.summarize`).
        version: The dmg-gym version that recorded it.

    Returns:
        ``env_id``, ``env_kwargs`` (the ``gym.make`` keyword arguments), ``expert`` (policy,
        dmg-gym version, options), ``seeds`` (episode ``i`` resets with ``first + i``),
        ``summary`` (the success table), ``info_keys`` with the string keys and their
        encoding, and the config as ``dmg-gym rollouts`` took it.
    """
    return _json_safe(
        {
            "format": CARD_FORMAT,
            "dataset_id": dataset_id,
            "env_id": config.env_id,
            "env_kwargs": config.env_kwargs(),
            "expert": {
                "policy": "planners.expert.DmgExpertPolicy",
                "dmg_gym_version": version,
                "lookahead": config.lookahead,
                "push": "scripted" if config.push_policy is None else "learned",
                "push_policy": config.push_policy,
            },
            "seeds": {
                "first": config.seed,
                "episodes": config.episodes,
                "rule": "episode i resets with seed first + i",
                "list": [config.seed + i for i in range(config.episodes)],
            },
            "summary": summary,
            "info_keys": list(INFO_KEYS),
            "string_info_keys": list(STRING_INFO_KEYS),
            "string_encoding": STRING_ENCODING,
            "units": "SI (m, rad, s, N)",
            "config": config.to_dict(),
        }
    )


def _fmt(x: Any, spec: str = ".1f") -> str:
    return "–" if x is None else format(x, spec)


def card_markdown(card: dict[str, Any], title: bool = True) -> str:
    """The card's Markdown form (the dataset's ``README.md``).

    Args:
        card: :func:`dataset_card`'s output.
        title: Start with the dataset id as a ``#`` title (``False`` for the Minari
            ``description``, which ``minari show`` prints under its own title).
    """
    s, e, seeds = card["summary"], card["expert"], card["seeds"]
    kwargs = ", ".join(f"{k}={v!r}" for k, v in card["env_kwargs"].items())
    push = "scripted" if e["push_policy"] is None else f"learned ({e['push_policy']})"
    last = seeds["first"] + seeds["episodes"] - 1
    fail = s["failures"]
    lines = [f"# {card['dataset_id']}", ""] if title else []
    lines += [
        f"DMG-expert episodes of `{card['env_id']}`, recorded by `dmg-gym rollouts` "
        f"(dmg-gym {e['dmg_gym_version']}). Units: {card['units']}.",
        "",
        "## Environment",
        "",
        f'`gym.make("{card["env_id"]}", {kwargs})` (also the Minari env spec: '
        "`dataset.recover_environment()`).",
        "",
        "## Expert",
        "",
        f"`{e['policy']}`, dmg-gym {e['dmg_gym_version']}, lookahead "
        f"{'on' if e['lookahead'] else 'off'}, push {push}.",
        "",
        "## Seeds",
        "",
        f"{seeds['episodes']} episodes; episode i resets with seed {seeds['first']} + i "
        f"(seeds {seeds['first']}..{last}).",
        "",
        "## Results",
        "",
        "| episodes | solved | success rate | infeasible | solved / feasible | pushes only "
        "| with regrasp | mean final error (mm / deg) | mean steps |",
        "|---|---|---|---|---|---|---|---|---|",
        f"| {s['episodes']} | {s['solved']} | {_fmt(s['success_rate'], '.2f')} "
        f"| {s['infeasible']} | {s['solved_feasible']} / {s['episodes'] - s['infeasible']} "
        f"| {s['solved_pushes_only']} | {s['solved_with_regrasp']} "
        f"| {_fmt(s['mean_final_contact_error_mm'])} / {_fmt(s['mean_final_angle_error_deg'])} "
        f"| {_fmt(s['mean_steps'])} |",
        "",
        "| " + " | ".join(FAILURE_CLASSES) + " |",
        "|" + "---|" * len(FAILURE_CLASSES),
        "| " + " | ".join(str(fail.get(c, 0)) for c in FAILURE_CLASSES) + " |",
        "",
        "## Per-step info",
        "",
        "Each episode's `infos` hold one row per observation (the reset row first): "
        + ", ".join(f"`{k}`" for k in card["info_keys"])
        + ". String keys ("
        + ", ".join(f"`{k}`" for k in card["string_info_keys"])
        + f") are {card['string_encoding']}.",
        "",
        "## Loading",
        "",
        "```python",
        "import minari",
        "",
        f'dataset = minari.load_dataset("{card["dataset_id"]}")',
        "card = dataset.storage.metadata['dataset_card']  # this card as JSON",
        "```",
        "",
    ]
    return "\n".join(lines)
