"""Matching detected stars to the map: translation hypotheses scored RANSAC-style, then a
weighted least-squares translation from the inliers, with its covariance."""

from __future__ import annotations

import dataclasses

import numpy as np

MAX_HYPOTHESES = 600  # with at most 60 x 60 stars: ~2 M distances, ~20 MB per window


@dataclasses.dataclass
class Match:
    """The best translation found, the inlier pairs behind it, and their spread."""

    t: np.ndarray  # (2,) px
    cov: np.ndarray  # (2, 2) px^2
    map_idx: np.ndarray  # matched map stars
    det_idx: np.ndarray  # their detections
    residual_px: float  # RMS distance of inliers from the fitted translation
    score: float  # events behind the matched detections


def best_translation(
    det: np.ndarray,
    weight: np.ndarray,
    stars: np.ndarray,
    t_pred: np.ndarray,
    gate_px: float,
    inlier_px: float,
    centroid_sigma_px: float,
) -> Match | None:
    """The translation mapping most map stars (``stars``, map frame) onto detections.

    Hypotheses are the displacements of every (detection, map star) pair within
    ``gate_px`` of the prediction ``t_pred``; each is scored by the events of the
    detections that map stars then land on, within ``inlier_px`` (ties: the smaller summed
    distance); at most ``MAX_HYPOTHESES``, those of the brightest detections. The winner's
    inliers, paired one to one, give the event-weighted mean displacement.
    """
    if det.shape[0] == 0 or stars.shape[0] == 0:
        return None
    disp = det[:, None, :] - stars[None, :, :]  # (K, P, 2): each pair's translation
    off = disp - t_pred
    near = off[..., 0] ** 2 + off[..., 1] ** 2 <= gate_px**2
    hyp = disp[near]  # (H, 2)
    if hyp.shape[0] == 0:
        return None
    if hyp.shape[0] > MAX_HYPOTHESES:  # bound the work: the brightest detections' pairs
        k_of = np.broadcast_to(np.arange(det.shape[0])[:, None], near.shape)[near]
        keep = np.argsort(-weight[k_of], kind="stable")[:MAX_HYPOTHESES]
        hyp = hyp[np.sort(keep)]
    # for each hypothesis, each map star's distance to its nearest detection
    pred = stars[None, :, :] + hyp[:, None, :]  # (H, P, 2)
    dx = pred[:, :, None, 0] - det[None, None, :, 0]
    dy = pred[:, :, None, 1] - det[None, None, :, 1]
    d = np.sqrt(dx * dx + dy * dy)  # (H, P, K)
    nearest = d.min(axis=2)
    which = d.argmin(axis=2)
    hits = nearest <= inlier_px
    # score by the events behind the matches, not their number: a bright blob where the
    # stars are now outweighs faint leftovers where they were
    score = np.where(hits, weight[which], 0.0).sum(axis=1)
    cost = np.where(hits, nearest, 0.0).sum(axis=1)
    best = int(np.lexsort((cost, -score))[0])
    map_idx, det_idx = _pair(d[best], inlier_px)
    if map_idx.size == 0:
        return None
    disp_in = det[det_idx] - stars[map_idx]
    w = weight[det_idx].astype(np.float64)
    t = (w[:, None] * disp_in).sum(axis=0) / w.sum()
    res = disp_in - t
    residual = float(np.sqrt(np.mean((res**2).sum(axis=1))))
    # spread of the inliers about the fit, and never below the centroiding floor
    n = map_idx.size
    spread = (w[:, None, None] * res[:, :, None] * res[:, None, :]).sum(axis=0) / w.sum()
    cov = spread / max(n - 1, 1) + np.eye(2) * centroid_sigma_px**2 / n
    return Match(t, cov, map_idx, det_idx, residual, float(w.sum()))


def _pair(d: np.ndarray, inlier_px: float):
    """One-to-one pairs (map star, detection) within ``inlier_px``, closest first."""
    p_idx, k_idx = np.nonzero(d <= inlier_px)
    order = np.argsort(d[p_idx, k_idx], kind="stable")
    used_p, used_k, out_p, out_k = set(), set(), [], []
    for i in order:
        p, k = int(p_idx[i]), int(k_idx[i])
        if p in used_p or k in used_k:
            continue
        used_p.add(p)
        used_k.add(k)
        out_p.append(p)
        out_k.append(k)
    return np.asarray(out_p, dtype=np.int64), np.asarray(out_k, dtype=np.int64)
