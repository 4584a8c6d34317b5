"""Parameters of the grid RBPF, with GMapping's defaults where it has one.

GMapping names are kept in the comments (``-srr``, ``-lstep`` ...) so that a
run of the original can be configured to match.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class RBPFParams:
    # Particles and resampling.
    particles: int = 30  # -particles
    resample_threshold: float = 0.5  # -resampleThreshold: resample when Neff < this * N
    # Weights are tempered by 1 / (obs_gain * N) before normalising (GMapping's
    # -ogain): the beam likelihoods are far from independent, and untempered
    # weights collapse the particle set onto one hypothesis within a few scans.
    obs_gain: float = 3.0

    # When to process a scan: accumulated odometry motion since the last one.
    linear_update: float = 1.0  # -linearUpdate [m]
    angular_update: float = 0.5  # -angularUpdate [rad]

    # Proposal: odometry motion model, standard deviations per unit motion.
    trans_per_trans: float = 0.1  # -srr [m/m]
    trans_per_rot: float = 0.1  # -str [m/rad] (GMapping's drawFromMotion scales translation noise by |dtheta| with str
    rot_per_trans: float = 0.1  # -srt [rad/m] ... and heading noise by the distance with srt)
    rot_per_rot: float = 0.1  # -stt [rad/rad]
    sideways_ratio: float = 0.3  # cross-track error as a fraction of -srr (GMapping's sxy)

    # Scan matching (hill climbing, step halved after each round without gain).
    linear_step: float = 0.05  # -lstep [m]
    angular_step: float = 0.05  # -astep [rad]
    refinements: int = 5  # -iterations: halvings before stopping
    max_rounds: int = 200  # hard stop for pathological maps
    kernel: int = 1  # -kernelSize: cells searched around each endpoint
    score_sigma: float = 0.05  # -sigma: score exp(-d^2 / score_sigma)
    likelihood_sigma: float = 0.075  # -lsigma: log-likelihood -d^2 / likelihood_sigma
    null_likelihood: float = -0.5  # beam with no nearby occupied cell
    min_score: float = 0.0  # -minimumScore: below it, keep the motion sample
    beam_skip: int = 0  # -lskip: use every (beam_skip + 1)-th beam to match
    # A cell counts only if the one before it (towards the sensor) is not
    # occupied... (None: with full particle maps only; on endpoint maps the
    # test refuses every cell behind a wall's first layer, and without it the
    # matcher is GMapping's: tests/benchmarks/RESULTS.md, "The scan matchers
    # question for question")
    free_check: bool | None = None
    same_surface: float = 0.0  # ...or holds endpoints within this distance [m] (one wall over two cells)
    use_cell_mean: bool = True  # distance to the mean of the hits in a cell, not its centre

    # Map.
    resolution: float = 0.05  # -delta [m]
    tile_size: int = 32  # cells per tile side (a power of 2)
    usable_range: float = 30.0  # -maxUrange [m]: longer beams are cut, and mark no wall
    clear_no_return: bool = True  # a beam with no return clears free space up to usable_range
    # Log-odds increments. l_occ = 9 |l_free| makes "log-odds > 0" the same
    # test as GMapping's hits / visits > 0.1 (its -occ_thresh default), until
    # the clamp makes old evidence fade.
    l_occ: float = 0.9
    l_free: float = -0.1
    l_min: float = -20.0
    l_max: float = 20.0
    occupied_threshold: float = 0.0  # log-odds above which a cell is a wall
    # What each particle's map holds: "endpoints" (only the end cells of hits,
    # as GMapping's ROS wrapper keeps them; full maps are cast from a
    # particle's ancestry when asked for) or "full" (every beam's free cells
    # and its end cell, as Howard's joint filter keeps them). docs/methods.md, "The
    # RBPF engine's particle maps".
    particle_maps: str = "endpoints"

    # Best particle: highest accumulated log-likelihood of its lineage
    # (GMapping's weightSum), or highest current weight.
    best_by: str = "cumulative"

    def __post_init__(self):
        if self.free_check is None:
            object.__setattr__(self, "free_check", self.particle_maps == "full")
        if self.particles < 1:
            raise ValueError(f"particles must be >= 1, got {self.particles}")
        if self.tile_size < 4 or self.tile_size & (self.tile_size - 1):
            raise ValueError(f"tile_size must be a power of 2 >= 4, got {self.tile_size}")
        if not self.resolution > 0:
            raise ValueError(f"resolution must be > 0, got {self.resolution}")
        if self.particle_maps not in ("full", "endpoints"):
            raise ValueError(f"particle_maps must be 'full' or 'endpoints', got {self.particle_maps!r}")
        if self.best_by not in ("cumulative", "weight"):
            raise ValueError(f"best_by must be 'cumulative' or 'weight', got {self.best_by!r}")
        if not (self.l_min < 0 < self.l_max and self.l_free < 0 < self.l_occ):
            raise ValueError("log-odds: need l_min < 0 < l_max and l_free < 0 < l_occ")
        if max(-self.l_min, self.l_max) * 1000.0 > 32000:
            raise ValueError("log-odds clamp must stay within +/-32 (int16 storage)")
