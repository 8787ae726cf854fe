"""The episode loop's callbacks: what :meth:`saht.learners.base.Learner.learn` calls before,
during and after learning (evaluation, progress, logs and checkpoints are callbacks, in
:mod:`saht.runs.callbacks`), and when it calls them."""

from __future__ import annotations

from typing import Any

#: The learner a callback is called with (:class:`saht.learners.base.Learner`, which imports
#: this module).
Learner = Any

__all__ = ["Callback", "call_due"]


class Callback:
    """What the episode loop (:meth:`Learner.learn`) calls: ``on_start``, ``on_episode`` after
    the episodes :meth:`next_call` names (which calls :meth:`_on_episode` when due) and ``on_end``.

    Due every ``every`` episodes, or, with ``every_primitives``, after the episode that crosses
    a multiple of that many primitives executed by learning (:attr:`Learner.primitives`; one
    call however many multiples the episode crosses). Neither keeps a state: a resumed run is
    called at the same episodes.

    Args:
        every: call period in episodes.
        every_primitives: call period in primitives instead.
    """

    def __init__(self, every: int = 1, every_primitives: int | None = None) -> None:
        if every < 1 or (every_primitives is not None and every_primitives < 1):
            raise ValueError(f"callback period must be >= 1, got {every_primitives or every}")
        self.every = int(every)
        self.every_primitives = every_primitives

    def on_start(self, learner: Learner) -> None:
        """Called once before the first episode of :meth:`Learner.learn`."""

    def on_episode(self, learner: Learner) -> None:
        """Called after every episode :meth:`next_call` names (every episode for a subclass that
        overrides this method or counts its period in primitives)."""
        if self.due(learner):
            self._on_episode(learner)

    def next_call(self, learner: Learner) -> int:
        """The episode count at which the loop must call :meth:`on_episode` next, given
        :attr:`Learner.episode` now: the next multiple of ``every`` for a callback whose
        :meth:`on_episode` is this class's and whose period is in episodes (it does nothing on
        the episodes between), else the next episode. Override with :meth:`on_episode`."""
        plain = type(self).on_episode is Callback.on_episode and type(self).due is Callback.due
        if self.every_primitives is None and plain:
            return (learner.episode // self.every + 1) * self.every
        return learner.episode + 1

    def due(self, learner: Learner) -> bool:
        """Whether the episode just done ends a period."""
        period = self.every_primitives
        if period is None:
            return learner.episode % self.every == 0
        after = learner.primitives
        before = after - int(learner.log.policy_length.data[learner.episode - 1])
        return after // period > before // period

    def _on_episode(self, learner: Learner) -> None:
        """Override: what to do every ``every`` episodes."""

    def on_end(self, learner: Learner) -> None:
        """Called once after the last episode."""


def call_due(learner: Learner, callbacks: list[Callback], calls: list[int]) -> float:
    """Call :meth:`Callback.on_episode` of every callback due at the learner's episode, in
    their order (``calls``: the episode each waits for, updated); return the soonest episode
    any waits for now."""
    episode = learner.episode
    for i, callback in enumerate(callbacks):
        if episode >= calls[i]:
            callback.on_episode(learner)
            calls[i] = callback.next_call(learner)
    return min(calls)
