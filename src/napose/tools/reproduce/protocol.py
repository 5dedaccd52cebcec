"""The reconstructed protocol of the paper's Section V and its scene generator.

The paper states: f = 1; object points p_i, the translation t and the rotation axis w
(R = exp(hat(w))) Gaussian; images through the perspective transformation (1) plus heavy Gaussian
noise; Table I with t_z about 100 times the X and Y components; Table II with t_z drawn like X and
Y, then its absolute value. It gives no n, no standard deviations and no noise level. The defaults
below are the reconstruction documented in docs/reproduction.md: they land on the published cells.

Every trial draws from its own generator, seeded from (seed, table, stream, trial), so a trial is
the same whatever other trials are run, in whatever order or process.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from napose.tools.common import Scene, exp_so3, make_K, observe

TABLES = ("I", "II")
_TABLE_INDEX = {"I": 1, "II": 2}

# Streams of the per-trial generator: the tables' trials and the calibration set are disjoint.
STREAM_TRIALS = 0
STREAM_CALIBRATION = 1

# f = 1: the image points are normalized coordinates.
_NORMALIZED = make_K(1.0, 0.0, 0.0)


@dataclass(frozen=True)
class Protocol:
    """Scene distribution of both tables; lengths in metres, image coordinates with f = 1."""

    n: int = 6  # correspondences per trial
    point_sd: float = 1.0  # p_i ~ N(0, point_sd^2 I)
    txy_sd: float = 10.0  # t_x, t_y ~ N(0, txy_sd^2)
    tz_mean_i: float = 1000.0  # Table I: t_z = tz_mean_i + N(0, tz_sd^2)
    tz_sd: float = 10.0  # Table II: t_z = |N(0, tz_sd^2)|
    rotation_axis_sd: float = 1.0  # w ~ N(0, rotation_axis_sd^2 I), R = exp(hat(w))
    sigma_i: float = 2e-5  # Table I image noise, normalized coordinates (f = 1), per axis
    sigma_ii: float = 1e-3  # Table II image noise
    erroneous_deg: float = 60.0  # a rotation error above this counts as an erroneous answer

    def __post_init__(self) -> None:
        if self.n < 3:
            raise ValueError(f"n: need at least 3 correspondences, got {self.n}")
        for name in ("point_sd", "txy_sd", "tz_sd", "rotation_axis_sd"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name}: must be > 0, got {getattr(self, name)}")
        for name in ("sigma_i", "sigma_ii"):
            if not getattr(self, name) >= 0:
                raise ValueError(f"{name}: must be >= 0, got {getattr(self, name)}")
        if not 0 < self.erroneous_deg <= 180:
            raise ValueError(f"erroneous_deg: must be in (0, 180], got {self.erroneous_deg}")

    def sigma(self, table: str) -> float:
        """The image noise standard deviation of a table."""
        return self.sigma_i if table_index(table) == 1 else self.sigma_ii

    def with_sigma(self, table: str, sigma: float) -> Protocol:
        """This protocol with the noise level of one table replaced."""
        field = "sigma_i" if table_index(table) == 1 else "sigma_ii"
        return dataclasses.replace(self, **{field: sigma})

    def as_dict(self) -> dict:
        """All parameters, and the distribution of each table in words."""
        return {
            **dataclasses.asdict(self),
            "focal_length": 1.0,
            "units": "metres; image coordinates normalized (f = 1)",
            "distribution": {
                "object_points": f"p_i ~ N(0, ({self.point_sd:g} m)^2 I), i = 1..{self.n}",
                "rotation": f"R = exp(hat(w)), w ~ N(0, {self.rotation_axis_sd:g}^2 I)",
                "translation_xy": f"t_x, t_y ~ N(0, ({self.txy_sd:g} m)^2)",
                "I": {
                    "t_z": f"{self.tz_mean_i:g} m + N(0, ({self.tz_sd:g} m)^2)",
                    "image_noise": f"N(0, {self.sigma_i:g}^2) added to each image coordinate",
                },
                "II": {
                    "t_z": f"|N(0, ({self.tz_sd:g} m)^2)|",
                    "image_noise": f"N(0, {self.sigma_ii:g}^2) added to each image coordinate",
                },
                "image": "d_i = P2 (R p_i + t) / z_i (eq. 1, f = 1) + noise",
                "erroneous": f"rotation error > {self.erroneous_deg:g} deg, or no answer",
                "trial_generator": "numpy default_rng([seed, table (1|2), stream (0), trial])",
            },
        }


def table_index(table: str) -> int:
    """1 for Table I, 2 for Table II."""
    try:
        return _TABLE_INDEX[table]
    except KeyError:
        raise ValueError(f"table: expected 'I' or 'II', got {table!r}") from None


def trial_rng(
    seed: int, table: str, trial: int, stream: int = STREAM_TRIALS
) -> np.random.Generator:
    """The generator of one trial (independent of every other trial)."""
    return np.random.default_rng([seed, table_index(table), stream, trial])


def scene(
    protocol: Protocol, seed: int, table: str, trial: int, stream: int = STREAM_TRIALS
) -> Scene:
    """Draw one trial of a table.

    Draw order: object points, t_x and t_y, t_z, rotation axis, image noise (the table's sigma
    times standard normal draws, so a noise sweep keeps the geometry and the noise directions of
    every trial).
    """
    rng = trial_rng(seed, table, trial, stream)
    p = rng.normal(0.0, protocol.point_sd, size=(protocol.n, 3))
    txy = rng.normal(0.0, protocol.txy_sd, size=2)
    if table_index(table) == 1:
        tz = protocol.tz_mean_i + rng.normal(0.0, protocol.tz_sd)
    else:
        tz = abs(rng.normal(0.0, protocol.tz_sd))
    R = exp_so3(rng.normal(0.0, protocol.rotation_axis_sd, size=3))
    t = np.array([txy[0], txy[1], tz])
    return observe(rng, p, R, t, _NORMALIZED, protocol.sigma(table))
