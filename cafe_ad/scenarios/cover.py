"""Type-covering choice of held-out logs: a greedy set cover over (log x scenario type).

The test split is meant to hold every scenario type of the root (Test14 needs its 14 challenge
types there). Drawing the test logs at random leaves rare types out whenever the few test logs
happen to miss them; choosing them as a set cover keeps whole logs together (log-disjoint splits)
and still reaches every type the logs allow.

Greedy set cover: each pick is the eligible log that adds the most types not yet covered, ties
broken by a seeded order (so the choice is deterministic and still random among equals). A pick
may not take the last non-test log of a type that two or more logs hold, unless it brings a type
only it holds: test must not drain training of its rare types (turns, lane changes live in few
logs of a small root). Greedy is
within a factor ln(T) of the smallest cover, and exact when a few logs are enough, which is the
case here (a handful of test logs, types spread over logs).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class LogTypeIncidence:
    """Which scenario types occur in which logs.

    Attributes:
        logs: (L,) log names, sorted.
        types: (T,) type names, sorted.
        present: (L, T) bool, type t occurs in log l.
    """

    logs: np.ndarray
    types: np.ndarray
    present: np.ndarray

    @staticmethod
    def from_rows(log_name: np.ndarray, scenario_type: np.ndarray) -> "LogTypeIncidence":
        """From one (log, type) pair per scenario row."""
        logs, li = np.unique(np.asarray(log_name).astype(str), return_inverse=True)
        types, ti = np.unique(np.asarray(scenario_type).astype(str), return_inverse=True)
        present = np.zeros((len(logs), len(types)), bool)
        present[li, ti] = True
        return LogTypeIncidence(logs, types, present)


def greedy_cover(present: np.ndarray, order: np.ndarray, n_min: int, n_max: int) -> np.ndarray:
    """Rows (logs) of a type cover, in pick order.

    Args:
        present: (L, T) bool incidence of the candidate logs.
        order: (L,) a permutation of the rows: the tie-break (earlier wins) and the order in which
            logs are added once nothing new can be covered.
        n_min: logs picked at least (the held-out share), when there are that many.
        n_max: logs picked at most; extra logs beyond ``n_min`` are taken only while each one adds a
            type not yet covered (and strands none, as above).

    Returns:
        (K,) int64 row indices, n_min <= K <= n_max (K < n_min only when L < n_min).
    """
    present = np.asarray(present, bool)
    rank = np.empty(len(order), np.int64)
    rank[np.asarray(order, np.int64)] = np.arange(len(order))
    covered = np.zeros(present.shape[1], bool)
    free = np.ones(present.shape[0], bool)
    shared = present.sum(axis=0) >= 2  # types that can be in test and outside it
    picked: list[int] = []
    while free.any() and len(picked) < n_max:
        # a pick may not take the last log outside test of a type that two or more logs hold,
        # unless it brings a type no other log holds (test coverage first)
        left = (present & free[:, None]).sum(axis=0)
        strands = (present & (shared & (left == 1))[None, :]).any(axis=1)
        strands &= ~(present & ~shared[None, :] & ~covered[None, :]).any(axis=1)
        gain = np.where(free & ~strands, (present & ~covered).sum(axis=1), -1)
        if gain.max() <= 0 and len(picked) >= n_min:
            break
        if gain.max() < 0:  # every free log strands a type: fill n_min in the seeded order
            gain = np.where(free, 0, -1)
        # the most new types, then the earliest in the seeded order
        best = int(np.lexsort((rank, -gain))[0])
        picked.append(best)
        covered |= present[best]
        free[best] = False
    return np.asarray(picked, np.int64)
