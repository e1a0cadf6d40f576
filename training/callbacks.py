"""Training callbacks: budget, burn-in, checkpoints with buffer, demo start, selection.

A wall-clock budget, the residual burn-in, checkpoints that keep the replay buffer, the
demonstration start (cloning, critic warm-up) and held-out checkpoint selection.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

from stable_baselines3.common.callbacks import BaseCallback

from planners.errors import InvalidParameterError


class WallClockLimit(BaseCallback):
    """Ends ``learn`` once ``max_seconds`` of wall time have passed since training started.

    Args:
        max_seconds: Budget, s (> 0).
    """

    def __init__(self, max_seconds: float) -> None:
        super().__init__()
        self.max_seconds = float(max_seconds)
        self.start = 0.0
        self.stopped_at: int | None = None

    def _on_training_start(self) -> None:
        self.start = time.monotonic()

    def _on_step(self) -> bool:
        if time.monotonic() - self.start < self.max_seconds:
            return True
        self.stopped_at = int(self.num_timesteps)
        return False


class ActorBurnIn(BaseCallback):
    """Keeps a residual policy's deterministic output at zero for the first ``steps`` env steps.

    The last layer of the action mean is zeroed before every rollout (after the gradient
    steps), after every env step and at the end of training while fewer than ``steps`` env
    steps ran (:func:`training.train.zero_action_head`), so the actor acts as the scripted
    push (plus exploration noise) while the critic learns its values; afterwards the actor
    follows the critic. Without it the first gradients of an untrained critic move the residual away
    from the scripted push before the critic can tell better from worse.

    Args:
        steps: Burn-in length, env steps over all envs (>= 0).
    """

    def __init__(self, steps: int) -> None:
        super().__init__()
        self.steps = int(steps)

    def _hold(self) -> None:
        if self.num_timesteps < self.steps:
            from training.train import zero_action_head

            zero_action_head(self.model)

    def _on_rollout_start(self) -> None:
        self._hold()  # after the gradient steps, before the next action

    def _on_step(self) -> bool:
        self._hold()
        return True

    def _on_training_end(self) -> None:
        self._hold()  # a run shorter than the burn-in saves the scripted push


class CheckpointWithBuffer(BaseCallback):
    """Checkpoints that keep the replay buffer, for ``dmg-gym train --resume``.

    Every ``save_freq`` env steps: the model as ``<prefix>_<steps>_steps.zip`` and its
    replay buffer as ``<prefix>_replay_buffer_<steps>_steps.pkl`` (SB3's names; only the
    newest buffer is kept, one is as large as the run's memory; both written atomically).
    ``dmg-gym train --resume <checkpoint>`` continues from such a pair
    (:func:`training.train.buffer_path`).

    Args:
        save_freq: Env steps between checkpoints, over all envs (>= 1).
        save_path: Checkpoint folder (created as needed).
        name_prefix: File name prefix (the algorithm name).
    """

    def __init__(self, save_freq: int, save_path: Path, name_prefix: str) -> None:
        super().__init__()
        if int(save_freq) < 1:
            raise InvalidParameterError(f"save_freq must be >= 1, got {save_freq}")
        self.save_freq = int(save_freq)
        self.save_path = Path(save_path)
        self.prefix = name_prefix
        self.last = 0

    def _on_training_start(self) -> None:
        self.last = int(self.num_timesteps)

    def _on_step(self) -> bool:
        return True

    def _on_rollout_end(self) -> None:
        # after the rollout's transitions are stored (at on_step the newest is not yet), so
        # the saved buffer holds exactly num_timesteps transitions (until it is full)
        if self.num_timesteps - self.last >= self.save_freq:
            self.last = int(self.num_timesteps)
            self.save()

    def save(self) -> Path:
        """Write the checkpoint pair now; returns the model path."""
        from training.train import buffer_path, save_buffer_atomic, save_snapshot

        path = self.save_path / f"{self.prefix}_{self.num_timesteps}_steps.zip"
        save_snapshot(self.model, path)
        if getattr(self.model, "replay_buffer", None) is not None:
            buf = buffer_path(path, int(self.num_timesteps), self.prefix)
            save_buffer_atomic(self.model, buf)
            for old in self.save_path.glob(f"{self.prefix}_replay_buffer_*_steps.pkl"):
                if old != buf:
                    old.unlink(missing_ok=True)
        return path


class DemoStart(BaseCallback):
    """Before the first env step of a fresh run: clone the demonstrations, then warm the critic.

    :func:`training.demo_buffer.behaviour_clone` for ``bc_steps`` and
    :func:`training.demo_buffer.warm_critic` for ``critic_steps`` gradient steps; skipped
    on a resumed run (``num_timesteps > 0``). Logs ``demos/bc_loss``.

    Args:
        bc_steps: Cloning steps (>= 0).
        critic_steps: Critic warm-up steps (>= 0).
        batch_size: Batch size of both.
        log_std: Log standard deviation the cloned actor is fitted to.
    """

    def __init__(self, bc_steps: int, critic_steps: int, batch_size: int, log_std: float) -> None:
        super().__init__()
        self.bc_steps, self.critic_steps = int(bc_steps), int(critic_steps)
        self.batch_size, self.log_std = int(batch_size), float(log_std)
        self.bc_loss: float | None = None

    def _on_training_start(self) -> None:
        if self.num_timesteps > 0:
            return
        from training.demo_buffer import behaviour_clone, warm_critic

        self.bc_loss = behaviour_clone(
            self.model,
            self.model.replay_buffer,  # type: ignore[attr-defined]
            self.bc_steps,
            self.batch_size,
            self.log_std,
        )
        self.logger.record("demos/bc_loss", self.bc_loss)
        warm_critic(self.model, self.critic_steps, self.batch_size)

    def _on_step(self) -> bool:
        return True


class HeldOutEval(BaseCallback):
    """Checkpoint selection: every ``freq`` env steps, success on held-out goals; keep the best.

    Runs the deterministic policy on ``episodes`` goals (reset seeds ``seed + i``) at
    nominal physics and with the run's ``eval_randomization``
    (:func:`training.evaluate.evaluate_policy`), appends a row to ``out/selection.csv``
    (steps, nominal, randomized, mean), logs ``heldout/*`` and saves the model as
    ``out/selection/model_<steps>.zip``; ``out/best_model.zip`` is the one of the highest
    mean (ties: the earlier). The scripted push's scores on the same goals are the first
    row (steps ``-1``), the model at the start (after :class:`DemoStart`) the second.

    Args:
        cfg: The run (a :class:`~training.config.RunConfig`).
        out: Run folder.
    """

    def __init__(self, cfg: Any, out: Path) -> None:
        super().__init__()
        self.cfg, self.out = cfg, Path(out)
        self.freq = int(cfg.eval_freq)
        self.best = -1.0
        self.last = 0
        self.csv = self.out / "selection.csv"

    def _score(self, policy: Any) -> tuple[float, float]:
        from training.evaluate import evaluate_policy

        nominal, randomized = (
            evaluate_policy(policy, self.cfg, self.cfg.eval_seed, self.cfg.eval_episodes, r)[
                "success_rate"
            ]
            for r in (False, True)
        )
        return float(nominal), float(randomized)

    def _row(self, steps: int, nominal: float, randomized: float) -> None:
        new = not self.csv.exists()
        with self.csv.open("a", encoding="utf-8") as f:
            if new:
                f.write("steps,nominal,randomized,mean\n")
            f.write(f"{steps},{nominal:.4f},{randomized:.4f},{(nominal + randomized) / 2:.4f}\n")

    def _on_training_start(self) -> None:
        self.last = int(self.num_timesteps)
        if self.csv.exists():  # resumed: keep the best so far
            rows = self.csv.read_text(encoding="utf-8").splitlines()[1:]
            means = [float(r.split(",")[3]) for r in rows if not r.startswith("-1,")]
            self.best = max(means, default=-1.0)
            return
        self._row(-1, *self._score("scripted"))
        self.evaluate()  # the start: after cloning and warm-up with demonstrations

    def _on_step(self) -> bool:
        if self.num_timesteps - self.last >= self.freq:
            self.last = int(self.num_timesteps)
            self.evaluate()
        return True

    def evaluate(self) -> float:
        """Score the current model now (row, log, saved models); returns its mean."""
        from training.train import save_snapshot

        nominal, randomized = self._score(self.model)
        mean = (nominal + randomized) / 2
        self._row(int(self.num_timesteps), nominal, randomized)
        self.logger.record("heldout/nominal", nominal)
        self.logger.record("heldout/randomized", randomized)
        self.logger.record("heldout/mean", mean)
        save_snapshot(self.model, self.out / "selection" / f"model_{self.num_timesteps}.zip")
        if mean > self.best:
            self.best = mean
            save_snapshot(self.model, self.out / "best_model.zip")
        return mean


class DemoRegularizer(BaseCallback):
    """The demonstrations' hold on SAC's actor during RL.

    ``"bc"``: a cloning term in SAC's actor loss (:func:`training.demo_buffer.add_bc_term`,
    ``weight`` relative to the Q scale); ``"awac"``: the actor update replaced by an
    advantage-weighted regression (:func:`training.demo_buffer.use_awac_actor`, ``weight``
    the advantage temperature). Installed at the start of every ``learn`` (fresh or
    resumed), after :class:`DemoStart`.

    Args:
        weight: Cloning weight or advantage temperature (> 0).
        batch_size: Transitions per actor step.
        kind: ``"bc"`` or ``"awac"``.
    """

    def __init__(self, weight: float, batch_size: int, kind: str = "bc") -> None:
        super().__init__()
        self.weight, self.batch_size, self.kind = float(weight), int(batch_size), kind

    def _on_training_start(self) -> None:
        from training.demo_buffer import add_bc_term, use_awac_actor

        if self.kind == "awac":
            use_awac_actor(self.model, self.weight, self.batch_size)
        else:
            add_bc_term(self.model, self.weight, self.batch_size)

    def _on_step(self) -> bool:
        return True


class ActorFreeze(BaseCallback):
    """Holds SAC's actor (and its optimizer state) as it was at the start for ``steps`` env steps.

    Before every rollout (after the gradient steps) while fewer than ``steps`` env steps
    ran, the actor's weights and Adam state are restored from a copy taken at the start
    of training, after :class:`DemoStart`; the critics meanwhile learn from the cloned
    actor's own (online) transitions. Without it the first actor steps follow a critic
    that has only seen the demonstrations' actions, and the cloned push falls from 0.7 to
    0.1 success within 10k steps (docs/rl_push.md). Saved checkpoints of that span hold
    the start's actor; a resumed run past ``steps`` does nothing.

    Args:
        steps: Freeze length, env steps over all envs (>= 0).
    """

    def __init__(self, steps: int) -> None:
        super().__init__()
        self.steps = int(steps)
        self.saved: tuple[Any, Any] | None = None

    def _on_training_start(self) -> None:
        if self.num_timesteps < self.steps:
            import copy

            actor = self.model.actor  # type: ignore[attr-defined]
            self.saved = (
                copy.deepcopy(actor.state_dict()),
                copy.deepcopy(actor.optimizer.state_dict()),
            )

    def _on_rollout_start(self) -> None:
        if self.saved is not None and self.num_timesteps < self.steps:
            actor = self.model.actor  # type: ignore[attr-defined]
            actor.load_state_dict(self.saved[0])
            actor.optimizer.load_state_dict(self.saved[1])

    def _on_step(self) -> bool:
        return True
