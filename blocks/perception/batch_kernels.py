"""The Batcher's compiled check of a packet: late events, time order and duplicates in one
pass (numpy needs a dozen calls for it, which cost more than the pass on a 10 ms packet);
and a search of a record array's sorted time column without copying it (numpy's
``searchsorted`` copies a strided column whole first).
"""

from __future__ import annotations

from numba import njit


@njit(cache=True, nogil=True)
def packet_drops(t, x, y, p, t_min, drop):
    """Mark in ``drop`` the events before ``t_min`` (late) and those equal in x, y, p and
    t to an earlier one; return (late, duplicates, in_order). ``in_order`` is False when
    the events that are not late are out of time order: then nothing is marked for
    duplicates and the caller sorts first (the packets of a well-behaved source never
    are)."""
    late = dup = 0
    prev = -(1 << 62)
    run = -1  # first index of the current run of equal times (among events kept)
    for i in range(t.shape[0]):
        ti = t[i]
        if ti < t_min:
            drop[i] = True
            late += 1
            continue
        drop[i] = False
        if ti < prev:
            return late, 0, False
        if ti != prev:
            run, prev = i, ti
            continue
        for j in range(run, i):  # runs of equal times are a few events long
            if not drop[j] and t[j] == ti and x[j] == x[i] and y[j] == y[i] and p[j] == p[i]:
                drop[i] = True
                dup += 1
                break
    return late, dup, True


@njit(cache=True, nogil=True)
def first_at_or_after(ts, value):
    """The first index of sorted ``ts`` whose value is at least ``value`` (np.searchsorted,
    left; on a strided column of a record array without copying it first)."""
    lo, hi = 0, ts.shape[0]
    while lo < hi:
        mid = (lo + hi) // 2
        if ts[mid] < value:
            lo = mid + 1
        else:
            hi = mid
    return lo
