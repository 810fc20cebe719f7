"""Short height memory of the last scans and the column test (an addition to ACE §2's rule).

What it is: :class:`HeightMemory`, the last few scans (beam-aligned (N, 3) map-frame arrays)
with their heights re-expressed, scan after scan, in the newest scan's height frame (each
scan's common-mode height change, the shaking pitch, removed), and :func:`column_faces`,
which marks a point as a *face* when an earlier point lies within ``column_radius``
horizontally of it but more than ``column_dz`` above or below it: ground (level or ramp) has
one height per place, a vertical curb face many. A face seen head-on is a horizontal
segment in every scan that climbs ~1.6 cm per scan at the same place, which neither the
in-scan links nor the cross-scan ``z_diff`` test can see; its points stack up in a column
within three scans. What it is not: the neighbour rule (:mod:`.ace_core`) or the counting
grid (no cells: the candidates are the same beam indices ±k of the remembered scans).
"""

from __future__ import annotations

from collections import deque

import numpy as np


class HeightMemory:
    """The last ``depth`` scans, heights in the frame of the newest one.

    Args:
        depth: scans remembered (0: none).
    """

    def __init__(self, depth: int) -> None:
        self._scans: deque[np.ndarray] = deque(maxlen=max(depth, 1))
        self.depth = depth

    def stack(self) -> np.ndarray | None:
        """(M, N, 3) remembered scans, oldest first, or None when empty or off."""
        if self.depth <= 0 or not self._scans:
            return None
        n = len(self._scans[-1])
        if any(len(s) != n for s in self._scans):
            return np.stack([s for s in self._scans if len(s) == n])
        return np.stack(self._scans)

    def push(self, points: np.ndarray, offset: float) -> None:
        """Add a new scan whose heights are ``offset`` above the previous scan's frame
        (its common-mode change): the remembered scans are shifted into its frame."""
        if self.depth <= 0:
            return
        if offset:
            for s in self._scans:
                s[:, 2] += offset
        self._scans.append(np.array(points, dtype=float))


def column_faces(
    points: np.ndarray, memory: np.ndarray, k: int, radius: float, dz: float
) -> np.ndarray:
    """Points with a remembered point within ``radius`` horizontally but more than ``dz``
    above or below.

    Candidates: in each remembered scan, the ``k`` points on either side of where the new
    point falls along the scan line (points ordered by their coordinate along the new scan's
    line; a beam index of an older scan sees another place as the robot moves or turns).

    Args:
        points: (N, 3) the new scan, heights already in the memory's frame.
        memory: (M, N', 3) remembered scans (beam-aligned), NaN rows allowed.
        k: candidates on either side in each remembered scan.
        radius: horizontal radius (m).
        dz: height difference (m).

    Returns:
        (N,) bool.
    """
    n = len(points)
    out = np.zeros(n, dtype=bool)
    ok = ~np.isnan(points).any(axis=1)
    if memory is None or len(memory) == 0 or ok.sum() < 2:
        return out
    ends = points[ok][[0, -1], :2]
    u = ends[1] - ends[0]
    norm = float(np.hypot(u[0], u[1]))
    if norm < 1e-6:
        return out
    u = u / norm
    m_count, m_n = memory.shape[0], memory.shape[1]
    mz = np.ascontiguousarray(memory[:, :, 2]).ravel()
    # Exact shortcut: only points more than dz from some remembered height can be faces
    # (on level ground that is none, and the search below is skipped).
    z_lo, z_hi = np.nanmin(mz, initial=np.inf), np.nanmax(mz, initial=-np.inf)
    with np.errstate(invalid="ignore"):
        ok &= (points[:, 2] - dz > z_lo) | (points[:, 2] + dz < z_hi)
    if not ok.any():
        return out
    mx = np.ascontiguousarray(memory[:, :, 0]).ravel()
    my = np.ascontiguousarray(memory[:, :, 1]).ravel()
    cur = points[ok]
    clat = cur[:, 0] * u[0] + cur[:, 1] * u[1]
    lat = mx * u[0] + my * u[1]
    span = 2.0 * float(np.nanmax(np.abs(lat), initial=0.0) + np.abs(clat).max()) + 1.0
    # Beam order runs along the scan line; force it monotone (a point out of order only
    # loses some candidates; NaN rows take their predecessor's key and never match) and
    # stack the scans along one sorted key.
    lat += np.repeat(np.arange(m_count) * span, m_n)
    key = np.fmax.accumulate(lat)
    key[np.isnan(key)] = -np.inf
    q = clat[None, :] + (np.arange(m_count) * span)[:, None]  # (M, n_ok)
    idx = np.searchsorted(key, q)[..., None] + np.arange(-k, k)  # (M, n_ok, 2k)
    np.clip(idx, 0, len(key) - 1, out=idx)
    idx = idx.reshape(m_count, -1)
    d = mx[idx]
    d -= np.repeat(cur[:, 0], 2 * k)
    d *= d
    e = my[idx]
    e -= np.repeat(cur[:, 1], 2 * k)
    e *= e
    d += e
    near = d < radius * radius
    e = mz[idx]
    e -= np.repeat(cur[:, 2], 2 * k)
    near &= np.abs(e, out=e) > dz
    out[ok] = near.reshape(m_count, -1, 2 * k).any(axis=(0, 2))
    return out
