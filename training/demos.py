"""Push demonstrations: scripted-push episodes as a Minari dataset, and learning from them.

* :func:`collect_push_demos` runs :class:`~dmg_gym.envs.push.scripted.ScriptedPushPolicy`
  on ``YumiPush-v0`` and writes the episodes as a Minari dataset
  (``dmg-gym collect-push-demos``).
* :func:`load_transitions` reads a dataset back as flat transitions, rewards as the
  learner sees them (a drop charged as :class:`training.wrappers.DropPenalty` does).
* :mod:`training.demo_buffer` (needs torch and stable-baselines3) learns from them: a
  replay buffer that samples half of each batch from the demonstrations (RLPD),
  behaviour cloning of the actor and a critic warm-up.

Needs minari with h5py for the datasets (``pip install 'dmg-gym[data]'``), no torch.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from planners.errors import InvalidParameterError
from training.rollout_episode import EpisodeRecord
from training.rollout_store import require_minari, write_dataset
from training.wrappers import drop_reward

__all__ = [
    "DEMO_INFO_KEYS",
    "PUSH_ENV_ID",
    "Transitions",
    "collect_push_demos",
    "dataset_path",
    "demo_buffer_kwargs",
    "load_transitions",
]

PUSH_ENV_ID = "dmg_gym/YumiPush-v0"
#: Step info keys recorded per demonstration step (the reset row holds their defaults).
DEMO_INFO_KEYS = ("is_success", "dropped", "sim_unstable", "pos_error_m", "rot_error_rad")


@dataclass(frozen=True)
class Transitions:
    """Flat ``(obs, action, reward, next_obs, done)`` transitions of recorded episodes.

    Attributes:
        observations: Per observation key, (N, ...) arrays.
        next_observations: Per key, (N, ...) arrays (the observation after the step).
        actions: (N, 7) float32.
        rewards: (N,) float32, as the learner sees them (drops charged, see
            :func:`load_transitions`).
        dones: (N,) float32, 1 where the episode terminated (a drop), not where it was cut.
        episodes: Number of episodes.
        successes: Episodes successful at their last step.
    """

    observations: dict[str, npt.NDArray[Any]]
    next_observations: dict[str, npt.NDArray[Any]]
    actions: npt.NDArray[np.float32]
    rewards: npt.NDArray[np.float32]
    dones: npt.NDArray[np.float32]
    episodes: int
    successes: int

    def __post_init__(self) -> None:
        n = len(self.actions)
        sizes = {len(v) for v in (*self.observations.values(), *self.next_observations.values())}
        if n < 1 or sizes != {n} or len(self.rewards) != n or len(self.dones) != n:
            raise InvalidParameterError(f"transitions of unequal or zero length ({n}, {sizes})")

    def __len__(self) -> int:
        return len(self.actions)


def _scripted_episode(env: Any, policy: Any, index: int, seed: int) -> EpisodeRecord:
    """One scripted-push episode from ``env.reset(seed=seed)``, recorded step by step."""
    obs, _ = env.reset(seed=seed)
    observations = [obs]
    steps: list[tuple[Any, float, bool, bool]] = []  # action, reward, terminated, truncated
    infos: list[dict[str, Any]] = [dict.fromkeys(DEMO_INFO_KEYS, False)]  # the reset row
    infos[0].update(pos_error_m=0.0, rot_error_rad=0.0)
    done = False
    while not done:
        action = policy.action(obs)
        obs, reward, term, trunc, info = env.step(action)
        observations.append(obs)
        steps.append((action, float(reward), bool(term), bool(trunc)))
        infos.append({k: info[k] for k in DEMO_INFO_KEYS})
        done = bool(term or trunc)
    last = infos[-1]
    actions, rewards, terms, truncs = zip(*steps, strict=True)
    return EpisodeRecord(
        index=index,
        seed=seed,
        observations={k: np.stack([o[k] for o in observations]) for k in observations[0]},
        actions=np.asarray(actions, dtype=np.float32),  # type: ignore[arg-type]
        rewards=np.asarray(rewards, dtype=np.float64),
        terminations=np.asarray(terms, dtype=bool),
        truncations=np.asarray(truncs, dtype=bool),
        infos={k: np.asarray([i[k] for i in infos]) for k in DEMO_INFO_KEYS},
        summary={
            "success": bool(last["is_success"]),
            "dropped": bool(last["dropped"]),
            "steps": len(steps),
            "final_pos_error_mm": 1000.0 * float(last["pos_error_m"]),
        },
    )


def collect_push_demos(
    dataset_id: str,
    episodes: int,
    seed: int,
    env_kwargs: dict[str, Any],
    overwrite: bool = False,
) -> dict[str, Any]:
    """Run the scripted push for ``episodes`` episodes and write them as a Minari dataset.

    Episode ``i`` starts from ``env.reset(seed=seed + i)`` of ``YumiPush-v0(**env_kwargs)``;
    every episode is kept (failures too: the critic learns their values). The env kwargs
    are stored in the dataset's env spec.

    Returns:
        JSON-able summary: dataset id and folder, episodes, steps, success rate, drops.

    Raises:
        InvalidParameterError: ``episodes < 1`` or ``seed < 0``.
        DatasetExistsError: The dataset exists and ``overwrite`` is false.
    """
    if episodes < 1:
        raise InvalidParameterError(f"--episodes must be >= 1, got {episodes}")
    if seed < 0:
        raise InvalidParameterError(f"--seed must be >= 0, got {seed}")
    require_minari()
    import gymnasium as gym

    import dmg_gym  # noqa: F401  (registers the ids)
    from dmg_gym.envs.push.scripted import ScriptedPushPolicy
    from training.rollout_store import check_free

    check_free(dataset_id, overwrite)  # before the episodes are run
    env = gym.make(PUSH_ENV_ID, **env_kwargs)
    try:
        policy = ScriptedPushPolicy(env)
        records = [_scripted_episode(env, policy, i, seed + i) for i in range(episodes)]
    finally:
        env.close()
    path = write_dataset(
        dataset_id,
        PUSH_ENV_ID,
        records,
        overwrite,
        env_kwargs=env_kwargs,
        algorithm_name="scripted-push",
        description=f"ScriptedPushPolicy on YumiPush-v0 {env_kwargs}, reset seeds {seed}+i",
    )
    return {
        "dataset_id": dataset_id,
        "path": str(path),
        "episodes": episodes,
        "seeds": [seed, seed + episodes - 1],
        "steps": int(sum(len(r.actions) for r in records)),
        "success_rate": float(np.mean([r.summary["success"] for r in records])),
        "drops": int(sum(r.summary["dropped"] for r in records)),
        "env_kwargs": {k: list(v) if isinstance(v, tuple) else v for k, v in env_kwargs.items()},
    }


def load_transitions(
    dataset_id: str, gamma: float, drop_penalty: bool, max_episode_steps: int
) -> Transitions:
    """The transitions of a push demonstration dataset, rewards as the learner sees them.

    With ``drop_penalty``, a drop step's reward is charged the cut-off steps as
    :class:`training.wrappers.DropPenalty` does in training
    (:func:`training.wrappers.drop_reward`), so the demonstrations and the online data
    share one reward.

    Raises:
        InvalidParameterError: The dataset is missing or holds no steps.
    """
    minari = require_minari()
    try:
        data = minari.load_dataset(dataset_id)
    except (FileNotFoundError, ValueError) as exc:
        raise InvalidParameterError(
            f"demo dataset {dataset_id!r} cannot be loaded ({exc}); make it with "
            "`dmg-gym collect-push-demos --dataset-id ...`"
        ) from exc
    obs: dict[str, list[Any]] = {}
    nxt: dict[str, list[Any]] = {}
    acts, rews, dones = [], [], []
    n_eps = wins = 0
    for ep in data.iterate_episodes():
        o, t = ep.observations, len(ep.actions)
        for k, v in o.items():
            obs.setdefault(k, []).append(np.asarray(v[:t]))
            nxt.setdefault(k, []).append(np.asarray(v[1 : t + 1]))
        r = np.asarray(ep.rewards, dtype=np.float64).copy()
        term = np.asarray(ep.terminations, dtype=bool)
        dropped = np.asarray(ep.infos["dropped"][1:], dtype=bool)
        if drop_penalty:
            for i in np.flatnonzero(term & dropped):
                r[i] = drop_reward(float(r[i]), int(max_episode_steps - (i + 1)), gamma)
        acts.append(np.asarray(ep.actions, dtype=np.float32))
        rews.append(r.astype(np.float32))
        dones.append(term.astype(np.float32))
        n_eps += 1
        wins += bool(np.asarray(ep.infos["is_success"])[-1])
    if not acts:
        raise InvalidParameterError(f"demo dataset {dataset_id!r} has no episodes")
    return Transitions(
        observations={k: np.concatenate(v) for k, v in obs.items()},
        next_observations={k: np.concatenate(v) for k, v in nxt.items()},
        actions=np.concatenate(acts),
        rewards=np.concatenate(rews),
        dones=np.concatenate(dones),
        episodes=n_eps,
        successes=int(wins),
    )


def demo_buffer_kwargs(cfg: Any, max_episode_steps: int) -> dict[str, Any]:
    """``replay_buffer_kwargs`` of a run with demonstrations (``cfg``: a RunConfig)."""
    return {
        "demos": cfg.demos,
        "demo_fraction": float(cfg.demo_fraction),
        "gamma": float(cfg.hyperparams.get("gamma", 0.99)),
        "drop_penalty": bool(cfg.drop_penalty),
        "max_episode_steps": int(max_episode_steps),
    }


def dataset_path(dataset_id: str) -> Path:
    """Folder of a demo dataset (re-export of :func:`training.rollout_store.dataset_dir`)."""
    from training.rollout_store import dataset_dir

    return dataset_dir(dataset_id)
