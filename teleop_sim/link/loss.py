"""Packet loss processes: none, Bernoulli and Gilbert-Elliott (netem ``loss gemodel``).

A process is drawn packet by packet in transmission order and keeps its state between calls,
so one process models one link direction for a whole session.
"""

from __future__ import annotations

import numpy as np

from teleop_sim.link.config import LinkConfig


class LossProcess:
    """No loss."""

    def draw(self, n: int) -> np.ndarray:
        """(n,) bool: True for each of the next n packets that is lost."""
        return np.zeros(int(n), dtype=bool)


class BernoulliLoss(LossProcess):
    """Each packet is lost independently with probability ``rate``."""

    def __init__(self, rate: float, rng: np.random.Generator):
        self.rate, self.rng = float(rate), rng

    def draw(self, n: int) -> np.ndarray:
        return self.rng.random(int(n)) < self.rate


class GilbertElliottLoss(LossProcess):
    """Two-state Markov loss (netem ``gemodel p r 1-h 1-k``).

    After each packet the chain moves good -> bad with probability ``p`` and bad -> good with
    probability ``r``; a packet is lost with probability ``loss_bad`` in the bad state and
    ``loss_good`` in the good state. The chain starts in the good state. Sojourn lengths are
    geometric, so the state sequence is drawn run by run (vectorised within a run).
    """

    def __init__(self, p: float, r: float, loss_bad: float, loss_good: float, rng: np.random.Generator):
        self.p, self.r, self.loss_bad, self.loss_good, self.rng = p, r, loss_bad, loss_good, rng
        self.bad = False
        self.left = self._run_length(False)

    def _run_length(self, bad: bool) -> int:
        leave = self.r if bad else self.p
        return np.iinfo(np.int64).max if leave <= 0 else int(self.rng.geometric(leave))

    def draw(self, n: int) -> np.ndarray:
        n = int(n)
        state = np.empty(n, dtype=bool)
        i = 0
        while i < n:
            take = min(self.left, n - i)
            state[i:i + take] = self.bad
            i += take
            self.left -= take
            if self.left == 0:
                self.bad = not self.bad
                self.left = self._run_length(self.bad)
        prob = np.where(state, self.loss_bad, self.loss_good)
        return self.rng.random(n) < prob

    @property
    def mean_loss(self) -> float:
        """Stationary loss rate: pi_bad * loss_bad + pi_good * loss_good."""
        if self.p + self.r == 0:
            return self.loss_good
        pi_bad = self.p / (self.p + self.r)
        return pi_bad * self.loss_bad + (1 - pi_bad) * self.loss_good


def make_loss(config: LinkConfig, rng: np.random.Generator) -> LossProcess:
    """The loss process a config names."""
    if config.loss == "bernoulli" and config.loss_rate > 0:
        return BernoulliLoss(config.loss_rate, rng)
    if config.loss == "gilbert":
        return GilbertElliottLoss(config.ge_p, config.ge_r, config.ge_loss_bad, config.ge_loss_good, rng)
    return LossProcess()
