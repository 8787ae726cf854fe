"""Run-time concerns as callbacks of the episode loop (STYLE 6): evaluation, progress, logging."""

from __future__ import annotations

from typing import TYPE_CHECKING

from saht.evaluation import EvaluationResult, Evaluator

if TYPE_CHECKING:
    from saht.learners.base import Learner

__all__ = ["Callback", "EvaluationCallback", "ProgressCallback"]


class Callback:
    """Base class: ``on_episode`` counts and calls :meth:`_on_episode` every ``every`` episodes.

    Args:
        every: call period in episodes.
    """

    def __init__(self, every: int = 1) -> None:
        if every < 1:
            raise ValueError(f"callback period must be >= 1, got {every}")
        self.every = int(every)

    def on_start(self, learner: Learner) -> None:
        """Called once before the first episode of :meth:`Learner.learn`."""

    def on_episode(self, learner: Learner) -> None:
        """Called after every episode."""
        if learner.episode % self.every == 0:
            self._on_episode(learner)

    def _on_episode(self, learner: Learner) -> None:
        """Override: what to do every ``every`` episodes."""

    def on_end(self, learner: Learner) -> None:
        """Called once after the last episode."""


class EvaluationCallback(Callback):
    """Evaluates the learner every ``every`` episodes (and at the start and end of learning)."""

    def __init__(self, evaluator: Evaluator, every: int) -> None:
        super().__init__(every)
        self.evaluator = evaluator
        self.results: list[EvaluationResult] = []

    def _evaluate(self, learner: Learner) -> None:
        if self.results and self.results[-1].episode == learner.episode:
            return
        self.results.extend(self.evaluator.evaluate(learner))

    def on_start(self, learner: Learner) -> None:
        """Evaluate before learning when starting from scratch."""
        if learner.episode == 0:
            self._evaluate(learner)

    def _on_episode(self, learner: Learner) -> None:
        self._evaluate(learner)

    def on_end(self, learner: Learner) -> None:
        """Evaluate the final state."""
        self._evaluate(learner)


class ProgressCallback(Callback):
    """A tqdm progress bar over episodes, updated every ``every`` episodes."""

    def __init__(self, total: int, every: int = 100, description: str = "episodes") -> None:
        super().__init__(every)
        self.total = total
        self.description = description
        self._bar = None
        self._shown = 0

    def on_start(self, learner: Learner) -> None:
        """Open the bar."""
        from tqdm.auto import tqdm

        self._bar = tqdm(
            total=self.total,
            initial=learner.episode,
            desc=self.description,
            unit="ep",
            dynamic_ncols=True,
        )
        self._shown = learner.episode

    def _on_episode(self, learner: Learner) -> None:
        if self._bar is not None:
            self._bar.update(learner.episode - self._shown)
            self._shown = learner.episode

    def on_end(self, learner: Learner) -> None:
        """Close the bar."""
        if self._bar is not None:
            self._on_episode(learner)
            self._bar.close()
