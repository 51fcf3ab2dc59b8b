"""Step barrier (plant side) and responder (controller/environment side) of the lockstep protocol."""

from __future__ import annotations

import enum
from collections import OrderedDict
from collections.abc import Callable, Iterable, Mapping
from typing import Any, Generic, TypeVar

from hadamard_contact_ros.lockstep.admission import Gaps

A = TypeVar('A')


class Offer(enum.Enum):
    """What became of an offered input."""

    ACCEPTED = 'accepted'
    DUPLICATE = 'duplicate'
    """Same input, same step, again (a re-publish): ignored."""
    STALE = 'stale'
    """For a step already passed: dropped."""
    FUTURE = 'future'
    """For a step not yet reached: refused (only a wrong or restarted peer sends these)."""
    EARLY = 'early'
    """For the current step, but this input of this step came before, ahead of its step, and was refused:
    refused again (the early one was not from the graph, so which of the two is genuine is unknown)."""
    UNKNOWN = 'unknown'
    """Not an input of this node."""


class StepBarrier:
    """Collects the named inputs of the current step; complete when each has arrived once.

    An input refused as future is remembered (``early_limit`` steps ahead at most): when the barrier reaches
    its step, that input of that step is refused as :attr:`Offer.EARLY`, so a message stamped ahead cannot
    become the step's input by being sent again once the plant gets there."""

    def __init__(self, inputs: Iterable[str], step: int = 0, early_limit: int = 100_000) -> None:
        self.inputs = tuple(inputs)
        self.step = step
        self._got: dict[str, Any] = {}
        self._early: dict[int, set[str]] = {}
        self._early_limit = early_limit
        self.counts = {o: 0 for o in Offer}

    def offer(self, name: str, step: int, value: Any) -> Offer:
        if name not in self.inputs:
            verdict = Offer.UNKNOWN
        elif step < self.step:
            verdict = Offer.STALE
        elif step > self.step:
            verdict = Offer.FUTURE
            if step - self.step <= self._early_limit:
                self._early.setdefault(step, set()).add(name)
        elif name in self._early.get(step, ()):
            verdict = Offer.EARLY
        elif name in self._got:
            verdict = Offer.DUPLICATE
        else:
            self._got[name] = value
            verdict = Offer.ACCEPTED
        self.counts[verdict] += 1
        return verdict

    @property
    def complete(self) -> bool:
        return len(self._got) == len(self.inputs)

    def missing(self) -> list[str]:
        return [n for n in self.inputs if n not in self._got]

    def values(self) -> dict[str, Any]:
        return dict(self._got)

    def advance(self) -> None:
        """Go to the next step, forgetting this one's inputs."""
        self._early.pop(self.step, None)
        self.step += 1
        self._got.clear()


class Responder(Generic[A]):
    """Answers step ``k`` with ``compute(k, inputs)`` once all inputs of ``k`` are in.

    ``stateful`` responders (a controller with observers) must see every step in order starting at
    ``first_step``: an input for a later step than the next one is refused (a peer that restarted, or a
    responder that joined a run in progress, cannot continue it correctly). Stateless responders (the
    operator, the wall) answer any step. Steps ``>= last_step`` are not answered. Answers are cached
    (``cache`` most recent) and returned again when an input for an answered step is offered again.

    ``sequential`` stateless responders answer any step only until their first answer (so one restarted
    mid-run picks the run up where the plants are), then only the next step: a message for a step
    already passed and no longer cached is stale, one for a later step is refused, so a stray or rogue
    message stamped for a future step can never be answered and cached in place of the real one.

    ``replay_window`` (a replay of recorded inputs, no plant waiting): inputs of any step from the next one
    on are collected and each complete step is answered in step order; a step still incomplete when a step
    ``replay_window`` or more later is complete will not complete (a replay in stamp order delivers step
    ``k``'s inputs before ``k+1``'s), so it is skipped and kept in :attr:`gaps`, and answering goes on.
    """

    def __init__(self, inputs: Iterable[str], compute: Callable[[int, Mapping[str, Any]], A], *,
                 stateful: bool, cache: int = 64, first_step: int = 0, last_step: int | None = None,
                 sequential: bool = False, replay_window: int | None = None) -> None:
        self.inputs = tuple(inputs)
        self._compute = compute
        self.stateful = stateful
        self.sequential = sequential
        self._cache: OrderedDict[int, A] = OrderedDict()
        self._cache_size = cache
        self._pending: dict[int, dict[str, Any]] = {}
        self.next_step = first_step
        self.last_step = last_step
        self.counts = {o: 0 for o in Offer}
        self.answered = 0
        self.replay_window = replay_window
        self.gaps = Gaps()
        """Replay: the steps skipped because they never completed."""
        self._complete: set[int] = set()

    def offer(self, name: str, step: int, value: Any) -> tuple[Offer, list[tuple[int, A]]]:
        """Offer one input; returns the verdict and the answers to publish now (possibly re-publishes)."""
        if name not in self.inputs:
            return self._count(Offer.UNKNOWN), []
        if step in self._cache:
            return self._count(Offer.DUPLICATE), [(step, self._cache[step])]
        if self.last_step is not None and step >= self.last_step:
            return self._count(Offer.FUTURE), []
        if self.replay_window is not None:
            return self._offer_replay(name, step, value)
        if (self.stateful or (self.sequential and self.answered > 0)) and step != self.next_step:
            return self._count(Offer.STALE if step < self.next_step else Offer.FUTURE), []
        got = self._pending.setdefault(step, {})
        if name in got:
            return self._count(Offer.DUPLICATE), []
        got[name] = value
        if len(got) < len(self.inputs):
            return self._count(Offer.ACCEPTED), []
        answer = self._answer(step)
        # Stateless responders may collect several steps at once; forget what can no longer complete.
        for old in [s for s in self._pending if s < step - self._cache_size]:
            del self._pending[old]
        return self._count(Offer.ACCEPTED), [answer]

    def _offer_replay(self, name: str, step: int, value: Any) -> tuple[Offer, list[tuple[int, A]]]:
        if step < self.next_step:
            return self._count(Offer.STALE), []
        got = self._pending.setdefault(step, {})
        if name in got:
            return self._count(Offer.DUPLICATE), []
        got[name] = value
        if len(got) == len(self.inputs):
            self._complete.add(step)
        return self._count(Offer.ACCEPTED), self.drain()

    def drain(self, flush: bool = False) -> list[tuple[int, A]]:
        """Replay: answer the complete steps that are due, in step order, skipping (and keeping in
        :attr:`gaps`) those that will not complete. ``flush``: the replay is over; answer every complete
        step and count every incomplete one before the last input seen as missed."""
        out = []
        while True:
            if self.next_step in self._complete:
                out.append(self._answer(self.next_step))
                continue
            if not self._complete:
                break
            if not flush:
                assert self.replay_window is not None  # only a replay responder drains without flushing
                if max(self._complete) < self.next_step + self.replay_window:
                    break
            first = min(self._complete)
            self._skip_to(first)
        if flush and self._pending:
            self._skip_to(max(self._pending) + 1)
        return out

    def _skip_to(self, step: int) -> None:
        self.gaps.add(self.next_step, step - 1)
        for s in [s for s in self._pending if s < step]:
            del self._pending[s]
        self.next_step = step

    def _answer(self, step: int) -> tuple[int, A]:
        got = self._pending.pop(step)
        self._complete.discard(step)
        answer = self._compute(step, got)
        self.answered += 1
        self._cache[step] = answer
        while len(self._cache) > self._cache_size:
            self._cache.popitem(last=False)
        self.next_step = step + 1
        return step, answer

    def waiting_for(self) -> dict[int, list[str]]:
        """Per pending step, the inputs still missing."""
        return {s: [n for n in self.inputs if n not in got] for s, got in sorted(self._pending.items())}

    def _count(self, o: Offer) -> Offer:
        self.counts[o] += 1
        return o
