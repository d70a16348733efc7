# Copyright 2026 The redelta authors
# SPDX-License-Identifier: Apache-2.0
"""Samples keyed by their stamp, for a consumer that takes them in stamp order."""

from bisect import bisect_right, insort


class StampBuffer:
    """Values keyed by stamp (int ns) above a floor, at most ``capacity`` of them.

    :meth:`put` keeps the newest value of a stamp (a later sample replaces an earlier one with
    the same stamp) and refuses, with the reason, a stamp at or below the floor (consumed or
    expired).  When full, the stamp farthest in the future is forgotten to make room for a
    nearer one (the samples about to be needed are the nearest), and a stamp beyond all held
    ones is refused.  :meth:`advance` raises the floor and forgets everything at or below it.
    So neither a stream of stamps from the past nor one far into the future can make the
    buffer grow, slow down, or crowd out the samples a consumer waits for.
    """

    def __init__(self, capacity):
        self.capacity = int(capacity)
        self.floor = None
        self._values = {}
        self._stamps = []          # the stamps held, ascending

    def __len__(self):
        return len(self._values)

    def __contains__(self, stamp):
        return stamp in self._values

    def put(self, stamp, value):
        """Store ``value`` for ``stamp``; returns None, or the reason it was refused."""
        if self.floor is not None and stamp <= self.floor:
            return f'stamp {stamp} ns is not after {self.floor} ns, the last step taken'
        if stamp not in self._values:
            if len(self._stamps) >= self.capacity:
                if stamp > self._stamps[-1]:
                    return (f'{self.capacity} samples for earlier steps are buffered already '
                            f'(stamp {stamp} ns)')
                del self._values[self._stamps.pop()]
            if not self._stamps or stamp > self._stamps[-1]:
                self._stamps.append(stamp)      # the usual case: in order
            else:
                insort(self._stamps, stamp)
        self._values[stamp] = value
        return None

    def get(self, stamp):
        return self._values.get(stamp)

    def first(self):
        """The smallest stamp held, or None."""
        return self._stamps[0] if self._stamps else None

    def around(self, stamp):
        """((stamp, value) of the largest stamp <= ``stamp``, and of the smallest >= it),
        each None when there is none.
        """
        i = bisect_right(self._stamps, stamp)
        below = (self._stamps[i - 1], self._values[self._stamps[i - 1]]) if i else None
        if below is not None and below[0] == stamp:
            return below, below
        above = (self._stamps[i], self._values[self._stamps[i]]) \
            if i < len(self._stamps) else None
        return below, above

    def interpolated(self, stamp, timeout):
        """The value at ``stamp`` (values: arrays, or tuples of arrays): linear in time
        between the two held samples that bracket it, the nearest one when it is at most
        ``timeout`` (ns) beyond them, else None.
        """
        below, above = self.around(stamp)
        if below is not None and above is not None and above[0] > below[0]:
            w = (stamp - below[0]) / (above[0] - below[0])
            a, b = below[1], above[1]
            if isinstance(a, tuple):
                return tuple(x + w * (y - x) for x, y in zip(a, b))
            return a + w * (b - a)
        nearest = below if below is not None else above
        if nearest is None or abs(stamp - nearest[0]) > timeout:
            return None
        return nearest[1]

    def pop(self, stamp):
        """The value of ``stamp`` (removed), or None."""
        if stamp not in self._values:
            return None
        del self._stamps[bisect_right(self._stamps, stamp) - 1]
        return self._values.pop(stamp)

    def advance(self, stamp):
        """Raise the floor to ``stamp`` (never lowers it) and forget every stamp <= it."""
        if self.floor is None or stamp > self.floor:
            self.floor = stamp
        end = bisect_right(self._stamps, self.floor)
        if end:
            for old in self._stamps[:end]:
                del self._values[old]
            del self._stamps[:end]
