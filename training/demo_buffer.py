"""Learning from push demonstrations with SAC: a demo replay buffer, cloning, critic warm-up.

* :class:`DemoReplayBuffer` is SAC's replay buffer with a fixed demonstration buffer
  beside it: every batch takes ``demo_fraction`` of its rows from the demonstrations
  (:func:`training.demos.load_transitions`) and the rest from the online data (symmetric
  sampling, RLPD: Ball et al. 2023).
* :func:`behaviour_clone` fits the actor to the demonstrations; :func:`warm_critic` then
  trains the critics on them with the actor frozen, so RL starts from the scripted push
  and a critic that knows its values.

Imports torch and stable-baselines3: load it lazily
(``require("training.demo_buffer")``), as :mod:`training.callbacks`.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from typing import Any

import torch as th
from stable_baselines3.common.buffers import DictReplayBuffer

from planners.errors import InvalidParameterError
from training.demos import Transitions, load_transitions

__all__ = [
    "DemoReplayBuffer",
    "add_bc_term",
    "behaviour_clone",
    "fill_buffer",
    "use_awac_actor",
    "warm_critic",
]


def _concat_samples(a: Any, b: Any) -> Any:
    """Two ``DictReplayBufferSamples`` batches as one (rows of ``a`` first)."""
    return type(a)(
        observations={k: th.cat([a.observations[k], b.observations[k]]) for k in a.observations},
        actions=th.cat([a.actions, b.actions]),
        next_observations={
            k: th.cat([a.next_observations[k], b.next_observations[k]]) for k in a.next_observations
        },
        dones=th.cat([a.dones, b.dones]),
        rewards=th.cat([a.rewards, b.rewards]),
    )


class DemoReplayBuffer(DictReplayBuffer):
    """SAC's ``DictReplayBuffer`` plus a fixed buffer of demonstrations.

    ``sample(n)`` returns ``round(n * demo_fraction)`` demonstration rows and the rest
    from the online data (all demonstrations while the online buffer is empty). The
    demonstrations are read from the Minari dataset ``demos`` when the buffer is made,
    so the saved model's ``replay_buffer_kwargs`` hold only the id; a saved replay
    buffer (``save_replay_buffer``) holds both parts.

    Args:
        demos: Minari dataset id (:func:`collect_push_demos`).
        demo_fraction: Share of each batch from the demonstrations, in (0, 1).
        gamma: Discount of the drop charge (:func:`load_transitions`).
        drop_penalty: Charge drops as :class:`training.wrappers.DropPenalty`.
        max_episode_steps: The env's time limit.
        **kwargs: ``DictReplayBuffer`` arguments.
    """

    def __init__(
        self,
        buffer_size: int,
        observation_space: Any,
        action_space: Any,
        *args: Any,
        demos: str = "",
        demo_fraction: float = 0.5,
        gamma: float = 0.99,
        drop_penalty: bool = False,
        max_episode_steps: int = 100,
        **kwargs: Any,
    ) -> None:
        super().__init__(buffer_size, observation_space, action_space, *args, **kwargs)
        if not 0.0 < float(demo_fraction) < 1.0:
            raise InvalidParameterError(f"demo_fraction must be in (0, 1), got {demo_fraction}")
        self.demo_fraction = float(demo_fraction)
        tr = load_transitions(demos, gamma, drop_penalty, max_episode_steps)
        self.demo_info = {"episodes": tr.episodes, "successes": tr.successes, "steps": len(tr)}
        self.demo = DictReplayBuffer(
            len(tr), observation_space, action_space, device=self.device, n_envs=1
        )
        fill_buffer(self.demo, tr)

    def sample(self, batch_size: int, env: Any = None) -> Any:
        """``batch_size`` rows: the demonstration share first, then online rows."""
        if self.size() == 0:
            return self.demo.sample(batch_size, env)
        n_demo = min(max(round(batch_size * self.demo_fraction), 1), batch_size - 1)
        return _concat_samples(
            self.demo.sample(n_demo, env), super().sample(batch_size - n_demo, env)
        )


def fill_buffer(buffer: Any, tr: Transitions) -> None:
    """Write ``tr`` into an empty single-env ``DictReplayBuffer`` of exactly ``len(tr)`` rows."""
    n = len(tr)
    if buffer.buffer_size != n or buffer.n_envs != 1:
        raise InvalidParameterError(f"buffer of {buffer.buffer_size} rows for {n} transitions")
    for k in buffer.observations:
        buffer.observations[k][:, 0] = tr.observations[k].reshape(
            buffer.observations[k][:, 0].shape
        )
        buffer.next_observations[k][:, 0] = tr.next_observations[k].reshape(
            buffer.next_observations[k][:, 0].shape
        )
    buffer.actions[:, 0] = tr.actions
    buffer.rewards[:, 0] = tr.rewards
    buffer.dones[:, 0] = tr.dones
    buffer.timeouts[:, 0] = 0.0
    buffer.pos, buffer.full = 0, True


def behaviour_clone(model: Any, buffer: Any, steps: int, batch_size: int, log_std: float) -> float:
    """Fit the SAC actor to the demonstrations of ``buffer`` (a :class:`DemoReplayBuffer`).

    Mean squared error between the actor's deterministic action (``tanh`` of its mean) and
    the demonstrated action, plus that of its log standard deviation to ``log_std``, so
    the cloned actor explores around the demonstrations by a chosen amount. Uses the
    actor's own optimizer (its Adam moments then carry into RL).

    Returns:
        The loss of the last step (0.0 with ``steps == 0``).
    """
    actor = model.actor
    loss_value = 0.0
    model.policy.set_training_mode(True)
    for _ in range(int(steps)):
        data = buffer.demo.sample(batch_size)
        mean, log_std_out, _ = actor.get_action_dist_params(data.observations)
        loss = th.nn.functional.mse_loss(th.tanh(mean), data.actions)
        loss = loss + th.nn.functional.mse_loss(log_std_out, th.full_like(log_std_out, log_std))
        actor.optimizer.zero_grad()
        loss.backward()
        actor.optimizer.step()
        loss_value = float(loss.item())
    model.policy.set_training_mode(False)
    return loss_value


@contextlib.contextmanager
def _frozen_actor(model: Any) -> Iterator[None]:
    """Within: SAC's ``train`` steps the critics only (actor and entropy optimizers at lr 0)."""
    original = model._update_learning_rate
    keep = model.critic.optimizer

    def update(optimizers: Any) -> None:
        original(optimizers)
        for opt in optimizers if isinstance(optimizers, list) else [optimizers]:
            if opt is not keep:
                for group in opt.param_groups:
                    group["lr"] = 0.0

    model._update_learning_rate = update  # an instance attribute over the method
    try:
        yield
    finally:
        del model._update_learning_rate  # the method again (a bound method would be saved)


def warm_critic(model: Any, steps: int, batch_size: int) -> None:
    """``steps`` SAC gradient steps that move the critics only (the actor is frozen).

    Called before any env step, so every batch comes from the demonstrations
    (:meth:`DemoReplayBuffer.sample` with an empty online buffer): the critics learn the
    values of the (cloned) scripted push before the actor follows them.
    """
    if steps > 0:
        with _frozen_actor(model):
            model.train(gradient_steps=int(steps), batch_size=int(batch_size))


def add_bc_term(model: Any, weight: float, batch_size: int) -> None:
    """Make every actor step of SAC also descend a behaviour-cloning loss on the demonstrations.

    The actor's optimizer ``step`` is wrapped (once; the wrapper is not saved, a resumed
    run installs it again): before SAC's step it back-propagates
    ``weight * mean|Q| * MSE(tanh(mean(s)), a)`` over a batch of demonstrations, whose
    gradient adds to that of SAC's actor loss. ``mean|Q|`` (the critic's value of the
    actor's actions on that batch, not differentiated) puts the term on the scale of the
    Q values, as TD3+BC (Fujimoto & Gu 2021; ``weight = 1 / alpha`` of theirs), so the
    actor moves away from the scripted push only where the critic's gain outweighs it.

    Args:
        model: A SAC model with a :class:`DemoReplayBuffer`.
        weight: Relative weight of the cloning term (> 0).
        batch_size: Demonstrations per step.
    """
    opt = model.actor.optimizer
    if getattr(opt, "dmg_bc_weight", None) is not None:
        opt.dmg_bc_weight = float(weight)
        return
    if not weight > 0:
        raise InvalidParameterError(f"bc_weight must be positive, got {weight}")
    opt.dmg_bc_weight = float(weight)
    original = opt.step

    def step(closure: Any = None) -> Any:
        data = model.replay_buffer.demo.sample(batch_size)
        mean, _, _ = model.actor.get_action_dist_params(data.observations)
        pi = th.tanh(mean)
        with th.no_grad():
            scale = th.cat(model.critic(data.observations, pi), dim=1).abs().mean()
        loss = opt.dmg_bc_weight * scale * th.nn.functional.mse_loss(pi, data.actions)
        loss.backward()
        return original(closure)

    opt.step = step


#: Largest advantage weight of :func:`use_awac_actor` (AWR's clip).
MAX_AWAC_WEIGHT = 20.0


def use_awac_actor(model: Any, temperature: float, batch_size: int) -> None:
    """Replace SAC's actor update by an advantage-weighted regression (AWAC-style).

    The actor's optimizer ``step`` is wrapped (once; not saved, reinstalled on resume):
    it drops the gradient of SAC's actor loss and descends instead
    ``mean(w * |tanh(mean(s)) - a|^2)`` over a batch of the replay buffer (half
    demonstrations, half online, :meth:`DemoReplayBuffer.sample`), with
    ``w = min(exp(A / temperature), 20)`` and ``A = Q(s, a) - Q(s, tanh(mean(s)))`` (the
    smaller of the critics, not differentiated). The actor only imitates stored actions,
    more those the critic rates above its own, so it never follows the critic's
    extrapolation to actions no transition tried, which pulled SAC's actor away from the
    cloned push in every run with the SAC actor loss (docs/rl_push.md). The exploration
    noise (``log_std``) stays as cloned.

    Args:
        model: A SAC model with a :class:`DemoReplayBuffer`.
        temperature: Advantage temperature (> 0), in reward units.
        batch_size: Transitions per step.
    """
    if not temperature > 0:
        raise InvalidParameterError(f"awac_temperature must be positive, got {temperature}")
    opt = model.actor.optimizer
    opt.dmg_awac_temperature = float(temperature)
    if getattr(opt, "dmg_awac", False):
        return
    opt.dmg_awac = True
    original = opt.step

    def step(closure: Any = None) -> Any:
        opt.zero_grad()  # SAC's actor loss gradient
        data = model.replay_buffer.sample(batch_size)
        mean, _, _ = model.actor.get_action_dist_params(data.observations)
        pi = th.tanh(mean)
        with th.no_grad():
            q_data = th.min(th.cat(model.critic(data.observations, data.actions), dim=1), dim=1)[0]
            q_pi = th.min(th.cat(model.critic(data.observations, pi), dim=1), dim=1)[0]
            adv = q_data - q_pi
            w = th.clamp(th.exp(adv / opt.dmg_awac_temperature), max=MAX_AWAC_WEIGHT)
        loss = (w * ((pi - data.actions) ** 2).sum(dim=1)).mean()
        loss.backward()
        return original(closure)

    opt.step = step
