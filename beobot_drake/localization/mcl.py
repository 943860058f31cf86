"""Monte-Carlo localization on the topological map (§3.1, Eqs. 1 and 4).

A particle is a location x = {k, l}: route segment index k and the fraction l
travelled along it (0 at the segment start, 1 at its end). The filter keeps
each particle as its arc length s on the route, which is the same location
(``Route.segment_at`` / ``Route.s_at`` convert exactly) and makes §3.1's
rule for crossing a segment end automatic: the excess distance carries into
the next segment, normalized by that segment's length. Particles live on
the route: at a route node where other roads branch off, "the continuing
segment" is the route's next one, and past the goal (or behind the start)
"no other segment extends the path, we leave the particle at the end". The
route is what the LocationEstimate indexes, so particles do not wander onto
side branches.

Per update (all vectorized over the N = 100 particles):

- motion: s ← s + u_t + ε, u_t = d_t cos(θ_t − θψ) (§3.1) with θψ the
  road direction of the edge the particle is on (the map's absolute road
  direction at that hypothesis), ε ~ N(0, σ²), σ² = (3 cm)² + (u_t / 20)²: the
  paper's 3 cm plus the original implementation's dead-reckoning error of
  distance / 20. No noise when the wheels did not turn: it models slip;
- segment observation, Eq. 1: p(z|x_i) = φ_k / Σ_j φ_j · φ_k. A particle
  within the junction threshold of a segment end stands on the node both
  segments share and takes the larger of their likelihoods;
- landmark match, Eq. 4: p(o|x_i) = P(|X| > |s_i − s_o|), X ~ N(0, σ²), "the
  probability of drawing a length longer than the distance between the
  particle and the location where the matched database region is acquired",
  σ = 5% of the map diagonal (by default the diagonal of the route's bounding
  box, the part of the map the particles live on; the campus file holds three
  separate sites). s_o is the match location projected onto the
  route (kept within the match's segment) plus the odometry offset; the
  offset's own dead-reckoning error max(5 cm, offset / 20) adds in
  quadrature. A constant ``landmark_outlier_prob`` ε is mixed in,
  ε + (1 − ε) P(...), so that a look-alike match cannot pull a converged
  cloud onto itself (0 is the paper's Eq. 4);
- weights multiply (Bayes) and are normalized;
- estimate: the highest-weight particle (§3.1); ties, which Eq. 1 makes
  common, go to the particle with the most neighbours within the robot
  width. By default (``estimate_mode = "cluster_mean"``) the estimate is
  instead the weighted mean of the heaviest ``estimate_window_m`` window of
  particles: right after a landmark match the highest-weight particle is
  simply the one nearest the match, so §3.1's estimate carries each match's
  own error (median 0.3 m, up to 1.5 m), or jumps to the few particles a
  wrong match favours; the heaviest window's mean combines the match with
  the odometry-predicted cloud, and between matches it averages out the
  motion noise;
- resampling: 95% of N by weight (low-variance sampling) and 5% at random
  (random segment, random fraction, §3.1), whenever more than 75% of the
  particles lie within 60 cm (§3.1), tested after every update. On its own
  that rule never fires for a spread-out population, which could then never
  converge; so, as in standard importance resampling (Fox et al., 1999),
  resampling also happens whenever the effective sample size 1 / Σ w² drops
  below half of N. The 5% new particles are added only by a resample that
  follows a landmark match, and drawn around the match (sensor resetting,
  Lenser and Veloso 2000; ``random_injection = "landmark"``): between matches
  nothing can tell a random particle in the right segment from a good one,
  and injecting uniformly at 30 Hz makes the cloud mostly random within
  seconds; drawn around the match they let a cloud that fell behind (or a
  kidnapped robot) jump back at the next confirming match. ``"always"`` is
  §3.1 read literally (uniform, every resample);
- motion near junctions: u_t uses whichever road direction, at the particle
  or ``junction_window_m`` behind or ahead of it, best explains the motion,
  so particles do not lag a turn the robot already made;
- the landmark σ of Eq. 4 defaults to 1 m, the measured accuracy of a match,
  instead of the paper's 5% of the map diagonal (16 m on ATHL), which is kept
  as ``landmark_sigma_m = 0``.

State is the immutable ``Particles`` value; every step returns a new one, so
a Drake system can keep it in abstract state.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.special import erfc

from beobot_drake.localization.localization_config import MclConfig, validate_mcl_config
from beobot_drake.localization.observations import match_arc_length
from beobot_drake.localization.odometry_filter import longitudinal_motion
from beobot_drake.messages import Immutable, LandmarkMatch, LocationEstimate, SegmentLikelihood
from beobot_drake.world.topological_map import Route


@dataclass(frozen=True)
class Particles(Immutable):
    """Particle arc lengths ``s`` (m) on the route and their normalized weights ``w``."""

    s: np.ndarray = field(repr=False)
    w: np.ndarray = field(repr=False)


class TopologicalMcl:
    """The §3.1 particle filter on one route; methods are pure (particles in, particles out)."""

    def __init__(self, route: Route, config: MclConfig, map_diagonal: float | None = None) -> None:
        validate_mcl_config(config)
        diag = (float(np.hypot(*np.ptp(route.points, axis=0))) if map_diagonal is None
                else map_diagonal)
        if not diag > 0:
            raise ValueError(f"TopologicalMcl: map_diagonal must be > 0, got {diag!r}")
        self.route = route
        self.config = config
        self.landmark_sigma = (config.landmark_sigma_m if config.landmark_sigma_m > 0
                               else config.landmark_sigma_fraction * diag)
        n = config.num_particles
        self._n_weighted = int(round(config.resample_by_weight_fraction * n))
        # "More than 75%": the smallest count that exceeds the fraction.
        self._n_collapse = min(n, math.floor(config.collapse_fraction * n) + 1)
        self._lik_ids: tuple[str, ...] = ()
        self._lik_cols = np.zeros(0, dtype=int)

    # ---- particles ---------------------------------------------------------
    def _uniform_s(self, n: int, rng: np.random.Generator) -> np.ndarray:
        k = rng.integers(len(self.route.segments), size=n)
        return self.route.s_at(k, rng.random(n))

    def initial(self, rng: np.random.Generator, start_s: float = 0.0) -> Particles:
        """Particles per ``init_mode``: all at ``start_s``, or uniform (random k, random l)."""
        n = self.config.num_particles
        if self.config.init_mode == "known_start":
            s = np.full(n, float(np.clip(start_s, 0.0, self.route.length)))
        else:
            s = self._uniform_s(n, rng)
        return Particles(s, np.full(n, 1.0 / n))

    def segment_fraction(self, p: Particles) -> tuple[np.ndarray, np.ndarray]:
        """Each particle as (route segment index k, fraction l) (§3.1)."""
        return self.route.segment_at(p.s)

    # ---- motion ------------------------------------------------------------
    def move(self, p: Particles, delta_d: float, heading: float | None,
             rng: np.random.Generator) -> Particles:
        """Advance by u_t plus noise (§3.1); ``heading`` None means u_t = d_t."""
        if delta_d == 0.0:
            return p
        cfg = self.config
        if cfg.road_projection and heading is not None:
            # Near a junction the robot may already drive the next edge while a
            # particle still sits on the last one: take the road direction (here,
            # or a junction window behind or ahead) that best explains the motion,
            # or particles lagging a turn would crawl at d cos(turn angle).
            u = np.max([longitudinal_motion(delta_d, heading, self.route.point_at(
                np.clip(p.s + off, 0.0, self.route.length))[1])
                for off in (-cfg.junction_window_m, 0.0, cfg.junction_window_m)], axis=0)
        else:
            u = np.full(len(p.s), delta_d)
        sigma = np.hypot(cfg.motion_sigma_m, cfg.dead_reckoning_fraction * u)
        s = p.s + u + sigma * rng.standard_normal(len(p.s))
        return Particles(np.clip(s, 0.0, self.route.length), p.w)

    # ---- observations ------------------------------------------------------
    @staticmethod
    def _reweigh(p: Particles, likelihood: np.ndarray) -> Particles:
        w = p.w * likelihood
        total = w.sum()
        if not (total > 0.0 and np.isfinite(total)):
            # No particle can explain the observation: it carries no usable information.
            return p
        return Particles(p.s, w / total)

    def _columns(self, lik: SegmentLikelihood) -> np.ndarray:
        if lik.segment_ids != self._lik_ids:
            where = {sid: j for j, sid in enumerate(lik.segment_ids)}
            missing = [sid for sid in self.route.segments if sid not in where]
            if missing:
                raise ValueError(f"SegmentLikelihood.segment_ids: no likelihood for route "
                                 f"{self.route.name} segments {missing}")
            self._lik_ids = lik.segment_ids
            self._lik_cols = np.array([where[sid] for sid in self.route.segments])
        return self._lik_cols

    def weigh_segments(self, p: Particles, lik: SegmentLikelihood) -> Particles:
        """Eq. 1: w_i ∝ w_i · φ_k / Σ_j φ_j · φ_k, with k the particle's segment."""
        probs = np.asarray(lik.probs, dtype=float)
        total = probs.sum()
        if not total > 0.0:
            return p
        phi = probs[self._columns(lik)]
        thr = self.config.junction_threshold_m
        k_before, _ = self.route.segment_at(p.s - thr)
        k_after, _ = self.route.segment_at(p.s + thr)
        phi_i = np.maximum(phi[k_before], phi[k_after])
        return self._reweigh(p, phi_i * phi_i / total)

    def landmark_location(self, match: LandmarkMatch) -> float | None:
        """Route arc length where the match puts the robot now, or None if off the route."""
        return match_arc_length(self.route, match)

    def weigh_landmark(self, p: Particles, match: LandmarkMatch) -> Particles:
        """Eq. 4 for one matched region: the Gaussian tail beyond the particle's distance."""
        s_obs = self.landmark_location(match)
        if s_obs is None:
            return p
        cfg = self.config
        dr = max(cfg.dead_reckoning_min_m, cfg.dead_reckoning_fraction * abs(match.offset_m))
        sigma = math.hypot(self.landmark_sigma, dr)
        eps = cfg.landmark_outlier_prob
        tail = erfc(np.abs(p.s - s_obs) / (sigma * math.sqrt(2.0)))
        return self._reweigh(p, eps + (1.0 - eps) * tail)

    # ---- estimate and resampling ---------------------------------------------
    def spread(self, p: Particles) -> float:
        """Width (m) of the shortest stretch holding more than 75% of the particles."""
        ss = np.sort(p.s)
        m = self._n_collapse
        return float(np.min(ss[m - 1:] - ss[:len(ss) - m + 1]))

    def estimate(self, p: Particles, stamp: float) -> LocationEstimate:
        """The highest-weight particle, or the heaviest cluster's mean, as a LocationEstimate.

        ``best_particle`` is §3.1's estimate. ``cluster_mean`` centres on the
        particle whose ``estimate_window_m`` holds the most weight and returns
        that window's weighted mean: the single highest weight can sit on a few
        particles that a look-alike match favours, the heaviest window cannot.
        ``spread`` is the width of the shortest stretch holding more than 75%
        of the particles (the collapse measure); ``valid`` is spread <=
        ``valid_spread_m``.
        """
        spread = self.spread(p)
        if self.config.estimate_mode == "cluster_mean":
            s = self._heaviest_window_mean(p)
        else:
            s = self._best_particle(p)
        k, frac = self.route.segment_at(s)
        xy, _ = self.route.point_at(s)
        return LocationEstimate(stamp, k, frac, s, float(xy[0]), float(xy[1]), spread,
                                spread <= self.config.valid_spread_m)

    def _heaviest_window_mean(self, p: Particles) -> float:
        """Weighted mean of the ±window around the particle whose window is heaviest."""
        half = self.config.estimate_window_m
        order = np.argsort(p.s, kind="stable")
        ss, ww = p.s[order], p.w[order]
        cum = np.concatenate([[0.0], np.cumsum(ww)])
        lo = np.searchsorted(ss, ss - half, side="left")
        hi = np.searchsorted(ss, ss + half, side="right")
        c = int(np.argmax(cum[hi] - cum[lo]))
        window = slice(lo[c], hi[c])
        return float(np.dot(ww[window], ss[window]) / ww[window].sum())

    def _best_particle(self, p: Particles) -> float:
        """§3.1's highest-weight particle; ties go to the one with the most neighbours."""
        best = np.flatnonzero(p.w >= p.w.max() * (1.0 - 1e-9))
        i = best[0]
        if len(best) > 1:
            ss = np.sort(p.s)
            half = 0.5 * self.config.collapse_width_m
            cand = p.s[best]
            crowd = (np.searchsorted(ss, cand + half, side="right")
                     - np.searchsorted(ss, cand - half, side="left"))
            i = best[np.argmax(crowd)]
        return float(p.s[i])

    def needs_resampling(self, p: Particles, spread: float) -> bool:
        """Collapsed within the robot width (§3.1), or the effective sample size is low."""
        cfg = self.config
        ess = 1.0 / float(np.dot(p.w, p.w))
        return spread <= cfg.collapse_width_m or ess < cfg.resample_ess_fraction * len(p.w)

    def update(self, p: Particles, rng: np.random.Generator, stamp: float, *,
               delta_d: float | None = None, heading: float | None = None,
               segments: SegmentLikelihood | None = None,
               landmark: LandmarkMatch | None = None) -> tuple[LocationEstimate, Particles]:
        """One §3.1 step with whatever arrived: motion, Eq. 1, Eq. 4, estimate, resampling.

        Returns the estimate (stamped ``stamp``) of the weighted particles and
        the particles to carry on with (resampled if needed).
        """
        if delta_d is not None:
            p = self.move(p, delta_d, heading, rng)
        if segments is not None:
            p = self.weigh_segments(p, segments)
        if landmark is not None:
            p = self.weigh_landmark(p, landmark)
        est = self.estimate(p, stamp)
        observed = delta_d is not None or segments is not None or landmark is not None
        if observed and self.needs_resampling(p, est.spread):
            around = None
            if landmark is not None and self.config.random_injection == "landmark":
                around = self.landmark_location(landmark)
            if self.config.random_injection == "always" or around is not None:
                p = self.resample(p, rng, around=around)
            else:
                p = self.resample(p, rng, inject=False)
        return est, p

    def resample(self, p: Particles, rng: np.random.Generator, *, inject: bool = True,
                 around: float | None = None) -> Particles:
        """95% by weight (low-variance sampling), 5% random segment and fraction (§3.1).

        With ``around`` (a landmark match's arc length) the 5% are drawn from
        N(around, landmark σ) instead (sensor resetting, Lenser and Veloso
        2000); with ``inject`` False all particles are drawn by weight.
        """
        n = len(p.s)
        m = self._n_weighted if inject or around is not None else n
        cum = np.cumsum(p.w)
        cum[-1] = 1.0
        idx = np.searchsorted(cum, (rng.random() + np.arange(m)) / m, side="right")
        if around is None:
            fresh = self._uniform_s(n - m, rng)
        else:
            fresh = np.clip(around + self.landmark_sigma * rng.standard_normal(n - m), 0.0,
                            self.route.length)
        s = np.concatenate([p.s[np.minimum(idx, n - 1)], fresh])
        return Particles(s, np.full(n, 1.0 / n))
