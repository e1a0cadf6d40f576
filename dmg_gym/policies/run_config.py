"""The run record a trained model carries: enough to rerun its training or rebuild its env.

``dmg-gym train`` (:func:`training.train.train`) stores it in the saved model's data
(:data:`CONFIG_ATTR`) and next to it (:data:`CONFIG_NAME`);
:func:`dmg_gym.policies.load.load_run` reads it back.
"""

from __future__ import annotations

import copy
from dataclasses import asdict, dataclass, field
from typing import Any

from dmg_gym.policies.residual import check_scale
from planners.errors import InvalidParameterError

ALGOS = ("sac", "ppo")
VEC_ENVS = ("dummy", "subproc")
#: Actor updates of a run with demonstrations (:attr:`RunConfig.actor_update`).
ACTOR_UPDATES = ("sac", "awac")
#: File next to a saved model holding its run config.
CONFIG_NAME = "config.yml"
#: Attribute of the saved SB3 model (stored in the .zip's data) holding the run config.
CONFIG_ATTR = "dmg_gym_run_config"


@dataclass(frozen=True)
class RunConfig:
    """Everything needed to rerun a training run or to rebuild its env for evaluation.

    Attributes:
        env_id: Gymnasium id.
        algo: ``"sac"`` or ``"ppo"``.
        seed: Seed of torch/numpy/random (``set_random_seed``) and of env ``i`` (seed + i).
        timesteps: Total env steps over all envs.
        n_envs: Number of vectorized envs.
        vec_env: ``"dummy"`` (one process) or ``"subproc"``.
        checkpoint_freq: Env steps between checkpoints (over all envs).
        env_kwargs: Keyword arguments of ``gym.make`` during training.
        eval_randomization: Env kwargs added by ``evaluate-push --randomize``.
        drop_penalty: Train with :class:`training.wrappers.DropPenalty` (a drop costs the
            rest of the episode).
        residual_scale: ``0``: the policy's action is applied. ``> 0``: residual RL, the
            applied action is the scripted push's plus this times the policy's
            (:mod:`training.residual`; not with ``HerReplayBuffer``).
        actor_burn_in: Env steps during which a residual policy's deterministic output is
            held at zero while the critic learns (:class:`training.callbacks.ActorBurnIn`).
        demos: Minari dataset id of push demonstrations (``dmg-gym collect-push-demos``);
            ``""``: none. SAC then samples ``demo_fraction`` of every batch from them
            (:class:`training.demos.DemoReplayBuffer`, RLPD-style).
        demo_fraction: Share of each SAC batch drawn from the demonstrations, in (0, 1).
        bc_steps: Behaviour-cloning gradient steps of the actor on the demonstrations
            before RL (:func:`training.demos.behaviour_clone`).
        bc_log_std: Log standard deviation the cloned actor is fitted to (its exploration).
        bc_weight: Weight of a behaviour-cloning term in SAC's actor loss during RL, relative
            to the Q scale (:func:`training.demo_buffer.add_bc_term`); ``0``: none.
        critic_warmup: SAC gradient steps on the demonstrations with the actor and the
            entropy coefficient frozen, after cloning and before RL.
        actor_freeze: Env steps during which SAC's actor is held as it was at the start
            (after cloning) while the critics learn (:class:`training.callbacks.ActorFreeze`).
        actor_update: ``"sac"`` (SAC's actor loss, with ``bc_weight``'s term) or ``"awac"``
            (advantage-weighted regression on the buffer's actions,
            :func:`training.demo_buffer.use_awac_actor`; needs demos).
        awac_temperature: Advantage temperature of ``"awac"``, reward units.
        eval_freq: Env steps between held-out evaluations for checkpoint selection
            (:class:`training.callbacks.HeldOutEval`); ``0``: none.
        eval_seed: First reset seed of the held-out evaluation goals.
        eval_episodes: Held-out goals per evaluation (each at nominal physics and with
            ``eval_randomization``).
        hyperparams: Keyword arguments of the algorithm (YAML values; see
            :func:`training.train.algo_kwargs` for the string-to-class mapping).
        command: The command line that produced the run.
        trained_timesteps: Env steps actually trained (set after training; fewer than
            ``timesteps`` when a wall-clock budget stopped the run).
    """

    env_id: str
    algo: str
    seed: int
    timesteps: int
    n_envs: int = 1
    vec_env: str = "dummy"
    checkpoint_freq: int = 10_000
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    eval_randomization: dict[str, Any] = field(default_factory=dict)
    drop_penalty: bool = False
    residual_scale: float = 0.0
    actor_burn_in: int = 0
    demos: str = ""
    demo_fraction: float = 0.5
    bc_steps: int = 0
    bc_log_std: float = -2.0
    bc_weight: float = 0.0
    critic_warmup: int = 0
    actor_freeze: int = 0
    actor_update: str = "sac"
    awac_temperature: float = 1.0
    eval_freq: int = 0
    eval_seed: int = 5000
    eval_episodes: int = 20
    hyperparams: dict[str, Any] = field(default_factory=dict)
    command: str = ""
    trained_timesteps: int | None = None

    def __post_init__(self) -> None:
        if self.algo not in ALGOS:
            raise InvalidParameterError(f"algo must be one of {ALGOS}, got {self.algo!r}")
        if self.vec_env not in VEC_ENVS:
            raise InvalidParameterError(f"vec_env must be one of {VEC_ENVS}, got {self.vec_env!r}")
        for name in ("timesteps", "n_envs", "checkpoint_freq"):
            if int(getattr(self, name)) < 1:
                raise InvalidParameterError(f"{name} must be a positive integer")
        if int(self.seed) < 0:
            raise InvalidParameterError(f"seed must be >= 0, got {self.seed}")
        if int(self.actor_burn_in) < 0:
            raise InvalidParameterError("actor_burn_in must be >= 0")
        if self.actor_burn_in and not self.residual_scale:
            raise InvalidParameterError("actor_burn_in needs a residual run (residual_scale > 0)")
        self._check_demos()
        if self.residual_scale:
            check_scale(self.residual_scale)
            if self.hyperparams.get("replay_buffer_class") == "HerReplayBuffer":
                raise InvalidParameterError(
                    "residual_scale and HerReplayBuffer do not mix: relabelling the goal "
                    "changes the scripted action the stored residual was added to"
                )

    def _check_demos(self) -> None:
        for name in ("bc_steps", "critic_warmup", "actor_freeze", "eval_freq", "eval_seed"):
            if int(getattr(self, name)) < 0:
                raise InvalidParameterError(f"{name} must be >= 0, got {getattr(self, name)}")
        if int(self.eval_episodes) < 1:
            raise InvalidParameterError(f"eval_episodes must be >= 1, got {self.eval_episodes}")
        if not 0.0 < float(self.demo_fraction) < 1.0:
            raise InvalidParameterError(
                f"demo_fraction must be in (0, 1), got {self.demo_fraction}"
            )
        if not -20.0 <= float(self.bc_log_std) <= 2.0:
            raise InvalidParameterError(f"bc_log_std must be in [-20, 2], got {self.bc_log_std}")
        if self.actor_update not in ACTOR_UPDATES:
            raise InvalidParameterError(
                f"actor_update must be one of {ACTOR_UPDATES}, got {self.actor_update!r}"
            )
        if not float(self.awac_temperature) > 0.0:
            raise InvalidParameterError(
                f"awac_temperature must be positive, got {self.awac_temperature}"
            )
        if self.actor_update == "awac" and not self.demos:
            raise InvalidParameterError("actor_update 'awac' needs demos (--demos)")
        if not float(self.bc_weight) >= 0.0:
            raise InvalidParameterError(f"bc_weight must be >= 0, got {self.bc_weight}")
        if not self.demos:
            if self.bc_steps or self.critic_warmup or self.bc_weight:
                raise InvalidParameterError(
                    "bc_steps, bc_weight and critic_warmup need demos (--demos)"
                )
            return
        if self.algo != "sac":
            raise InvalidParameterError(f"demos need algo 'sac', got {self.algo!r}")
        if self.residual_scale:
            raise InvalidParameterError(
                "demos and residual_scale do not mix: the scripted push's residual is zero"
            )
        if "replay_buffer_class" in self.hyperparams:
            raise InvalidParameterError(
                "demos bring their own replay buffer (DemoReplayBuffer); drop replay_buffer_class"
            )

    def to_dict(self) -> dict[str, Any]:
        """Plain YAML/JSON-safe dict."""
        return copy.deepcopy(asdict(self))

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> RunConfig:
        """Inverse of :meth:`to_dict` (unknown keys are an error)."""
        unknown = set(data) - set(cls.__dataclass_fields__)
        if unknown:
            raise InvalidParameterError(f"unknown run config keys {sorted(unknown)}")
        return cls(**copy.deepcopy(data))


def env_kwargs(cfg: RunConfig) -> dict[str, Any]:
    """``gym.make`` kwargs of training (YAML lists become tuples)."""
    return as_tuples(cfg.env_kwargs)


def as_tuples(kwargs: dict[str, Any]) -> dict[str, Any]:
    """``kwargs`` with list values as tuples (YAML has no tuples; the envs' kwargs are)."""
    return {k: tuple(v) if isinstance(v, list) else v for k, v in kwargs.items()}
