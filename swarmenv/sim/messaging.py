"""Messages between physically connected s-bots: 5-bit symbols sent bit by bit at a set bandwidth."""

from __future__ import annotations

from collections import deque
from collections.abc import Callable, Iterable, Sequence

import numpy as np

__all__ = ["Links"]


class Links:
    """Directed message queues between robots that are connected (docs/self-assembly.md).

    A robot sends symbols (ints 0..31, 5 bits each) to a robot it is connected to; the bits
    go over the LED channel at ``bandwidth`` bits/s (the measured 0.8 by default, ``None``
    for instant delivery), one symbol after another, and a symbol arrives once all its bits
    have. Unused time is not banked: an idle link starts each symbol from zero. When the
    two robots are no longer connected, whatever was queued or half sent between them is
    lost, as on the real robots.
    """

    def __init__(self, n: int, bandwidth: float | None = 0.8, symbol_bits: int = 5) -> None:
        if bandwidth is not None and not bandwidth > 0:
            raise ValueError(f"bandwidth must be a positive number of bits/s or None (instant), "
                             f"got {bandwidth!r}")
        self.n, self.bandwidth, self.symbol_bits = n, bandwidth, symbol_bits
        self._queues: dict[tuple[int, int], deque[int]] = {}
        self._progress: dict[tuple[int, int], float] = {}
        self.inbox: list[deque[tuple[int, int]]] = [deque() for _ in range(n)]
        """Per robot, the (sender, symbol) pairs received and not yet read."""
        self._filled: set[int] = set()  # the robots whose inbox may hold something
        self.bits_sent = 0

    @property
    def busy(self) -> bool:
        """Whether any symbol is queued or on its way (else :meth:`step` has nothing to do)."""
        return bool(self._queues)

    def send(self, src: int, dst: int, symbols: Sequence[int]) -> None:
        """Queue ``symbols`` from ``src`` to ``dst``."""
        for s in symbols:
            if not (isinstance(s, int) and 0 <= s < 2 ** self.symbol_bits):
                raise ValueError(f"a symbol is an int in 0..{2 ** self.symbol_bits - 1}, got {s!r}")
        self._queues.setdefault((src, dst), deque()).extend(symbols)

    def pending(self, src: int, dst: int | None = None) -> int:
        """Symbols ``src`` still has to send (to ``dst``, or to anyone)."""
        if dst is None:
            return int(self.pending_counts()[src])
        return len(self._queues.get((src, dst), ()))

    def pending_counts(self) -> np.ndarray:
        """Symbols each robot still has to send, to anyone ``int64[n]``."""
        out = np.zeros(self.n, dtype=np.int64)
        for (src, _), queue in self._queues.items():
            out[src] += len(queue)
        return out

    def drain(self) -> list[tuple[int, int, int]]:
        """Everything received since the last call, by anyone, as (sender, receiver, symbol)."""
        out = [(src, dst, sym) for dst in sorted(self._filled) for src, sym in self.inbox[dst]]
        for dst in self._filled:
            self.inbox[dst].clear()
        self._filled.clear()
        return out

    def receive(self, dst: int) -> list[tuple[int, int]]:
        """Everything ``dst`` has received since it last asked, as (sender, symbol)."""
        out = list(self.inbox[dst])
        self.inbox[dst].clear()
        return out

    def step(self, dt: float, connected: Iterable[tuple[int, int]] | np.ndarray) -> int:
        """Advance every link by ``dt`` seconds; ``connected`` holds the connected pairs
        (either order), or is the grips ``gripping[n]`` (whom each robot grips, −1 for
        nobody: :attr:`swarmenv.sim.sbot.SBots.gripping`). Returns the number of symbols
        delivered."""
        if not self._queues:
            return 0  # nothing on its way
        linked = _linked(connected)
        delivered = 0
        for key in list(self._queues):
            queue = self._queues[key]
            if not linked(*key):
                del self._queues[key]  # the connection is gone, and the message with it
                self._progress.pop(key, None)
                continue
            if self.bandwidth is None:
                while queue:
                    self._deliver(key, queue.popleft())
                    delivered += 1
            else:
                budget = self._progress.get(key, 0.0) + self.bandwidth * dt
                while queue and budget >= self.symbol_bits - 1e-9:
                    budget -= self.symbol_bits
                    self._deliver(key, queue.popleft())
                    delivered += 1
                self._progress[key] = max(budget, 0.0) if queue else 0.0
            if not queue:
                del self._queues[key]
        return delivered

    def _deliver(self, key: tuple[int, int], symbol: int) -> None:
        self.inbox[key[1]].append((key[0], symbol))
        self._filled.add(key[1])
        self.bits_sent += self.symbol_bits


def _linked(connected: Iterable[tuple[int, int]] | np.ndarray) -> Callable[[int, int], bool]:
    """Whether robots ``a`` and ``b`` are connected, as a function of the two."""
    if isinstance(connected, np.ndarray):  # the grips: the few queued links looked up in them
        grips = connected
        return lambda a, b: grips[a] == b or grips[b] == a
    pairs = {frozenset(p) for p in connected}
    return lambda a, b: frozenset((a, b)) in pairs
