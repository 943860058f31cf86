"""Prior-ordered salient landmark search (§3.1, Fig. 4; §5.3.1).

§3.1: the system "orders the database items to be compared from the most
likely to be positively matched to the least", using "the current location
belief and segment classification output", and "the search ends ... after
the first match is found". A query region matches a landmark when

1. sfSim > 0.75 (Eq. 2), computed for a whole block of landmarks at once
   (one matrix product), which also prefilters the expensive step;
2. at least 3 ratio-test SIFT matches agree on one affine transform;
3. sfProx > 0.95 (Eq. 3) after aligning the regions with that transform;
4. the viewing-distance check (our addition, ``LandmarkConfig``): the
   fitted scale and the landmark's inverse depth put the query within
   ``max_view_offset_m`` of where the landmark was recorded.

§5.3.1's "search cutoff in the comparison process" is ``max_sift_checks``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from beobot_drake.messages import LocationEstimate, SegmentLikelihood
from beobot_drake.perception.landmark_config import LandmarkConfig
from beobot_drake.perception.landmark_database import LandmarkDatabase
from beobot_drake.perception.region_keypoints import (
    RegionKeypoints,
    align_regions,
    frame_region_keypoints,
)
from beobot_drake.perception.salient_similarity import sf_prox, sf_sim_matrix
from beobot_drake.perception.visual_features import VisualFeatures

# Landmarks on segments the classifier does not know get this likelihood.
_UNKNOWN_SEGMENT_PROB = 1e-6


@dataclass(frozen=True)
class MatchResult:
    """The first landmark that passed every check.

    ``landmark`` is the database row, ``region`` the query region index;
    ``view_offset_m`` the query camera's estimated distance ahead of the
    landmark's recording position along the direction of travel (from the
    fitted scale); ``comparisons`` the SIFT comparisons the search made.
    """

    landmark: int
    region: int
    sf_sim: float
    sf_prox: float
    inliers: int
    scale: float
    view_offset_m: float
    comparisons: int

    @property
    def score(self) -> float:
        """sfSim x sfProx (Eqs. 2-3), as ``LandmarkMatch.score``."""
        return self.sf_sim * self.sf_prox


def search_order(db: LandmarkDatabase, config: LandmarkConfig,
                 location: LocationEstimate | None = None,
                 segment_likelihood: SegmentLikelihood | None = None) -> np.ndarray:
    """Database rows from the most to the least likely match (§3.1).

    The log-priority of a landmark is log φ of its segment (Eq. 1's
    classifier output) minus d² / 2σ², d its distance to the MCL estimate
    and σ = max(``prior_sigma_m``, particle spread). A missing or not yet
    valid input contributes nothing; ties keep database order.
    """
    priority = np.zeros(len(db))
    if segment_likelihood is not None:
        probs = dict(zip(segment_likelihood.segment_ids,
                         np.asarray(segment_likelihood.probs, dtype=np.float64), strict=True))
        per_segment = {sid: math.log(max(probs.get(str(sid), 0.0), _UNKNOWN_SEGMENT_PROB))
                       for sid in np.unique(db.segment_ids)}
        priority += np.array([per_segment[sid] for sid in db.segment_ids.tolist()])
    if location is not None and location.valid:
        sigma = max(config.prior_sigma_m, float(location.spread))
        d2 = (db.xy[:, 0] - location.x) ** 2 + (db.xy[:, 1] - location.y) ** 2
        priority -= 0.5 * d2 / (sigma * sigma)
    return np.argsort(-priority, kind="stable")


def match_landmark(query: VisualFeatures, db: LandmarkDatabase, config: LandmarkConfig,
                   location: LocationEstimate | None = None,
                   segment_likelihood: SegmentLikelihood | None = None) -> MatchResult | None:
    """The first landmark, in ``search_order``, matching one of ``query``'s regions (§3.1)."""
    regions = query.regions
    if not regions or len(db) == 0:
        return None
    need = max(config.min_inliers, config.min_scale_inliers)
    region_kps = frame_region_keypoints(query.image_small, [r.box for r in regions], config.sift)
    usable = [i for i, k in enumerate(region_kps) if len(k) >= need]
    if not usable:
        return None
    q_vectors = np.array([regions[i].feature_vector for i in usable], dtype=np.float32)
    order = search_order(db, config, location, segment_likelihood)
    checks = 0
    for block in _blocks(order, config.search_block):
        sims = sf_sim_matrix(q_vectors, db.vectors[block], db.sq_norms[block])
        for col in np.flatnonzero((sims > config.sfsim_threshold).any(axis=0)):
            lm = int(block[col])
            for r in np.argsort(-sims[:, col], kind="stable"):
                if sims[r, col] <= config.sfsim_threshold:
                    break
                if checks >= config.max_sift_checks:
                    return None
                checks += 1
                found = _check(query, region_kps, usable[r], float(sims[r, col]), lm, db,
                               config, checks)
                if found is not None:
                    return found
    return None


def _blocks(order: np.ndarray, largest: int):
    """``order`` in blocks growing from ``largest // 8`` to ``largest``: with a good prior
    the match is among the first few landmarks, so the first block is small."""
    start, size = 0, max(1, largest // 8)
    while start < len(order):
        yield order[start:start + size]
        start, size = start + size, min(2 * size, largest)


def _check(query: VisualFeatures, region_kps: list[RegionKeypoints], region: int, sim: float,
           lm: int, db: LandmarkDatabase, config: LandmarkConfig,
           checks: int) -> MatchResult | None:
    """Steps 2-4 of the module docstring for one (query region, landmark) pair."""
    align = align_regions(region_kps[region], db.keypoints(lm), config.sift, config.min_inliers)
    if align is None or align.inliers < config.min_scale_inliers:
        return None
    prox = sf_prox(align.apply(query.regions[region].point), db.points[lm])
    if prox <= config.sfprox_threshold:
        return None
    # log(scale) ~= (s_landmark - s_query) / depth, so the query is this far ahead.
    ahead = -math.log(align.scale) / float(db.inv_depth[lm])
    if abs(ahead) > config.max_view_offset_m:
        return None
    return MatchResult(landmark=lm, region=region, sf_sim=sim, sf_prox=prox,
                       inliers=align.inliers, scale=align.scale, view_offset_m=ahead,
                       comparisons=checks)
