"""Named noise profiles: how far the simulated robot's perception and motion are from perfect.

A profile sets five kinds of noise at once, each drawn from the episode's seeded generator (the same seed
gives the same noise):

- hint misses (``HintConfig.miss_rate``): a visible sign the detector does not report;
- box jitter (``HintConfig.box_jitter``): each box edge moves by a Gaussian of this fraction of the box's
  size;
- a wrong row (``HintConfig.wrong_row_rate``): the detector reads another row of the same face;
- actuation (``MotionConfig.forward_noise``, ``turn_noise``): a move's length and a turn's angle are off by a
  Gaussian of this fraction of the commanded step;
- depth (``SimConfig.depth_noise``): each depth pixel is multiplied by a Gaussian of mean 1 and this
  deviation.

| profile | misses | box jitter | wrong row | forward | turn | depth |
| --- | --- | --- | --- | --- | --- | --- |
| ``clean`` | 0 | 0 | 0 | 0 | 0 | 0 |
| ``realistic`` | 0.10 | 0.05 | 0.05 | 0.10 (2.5 cm) | 0.10 (1.5 deg) | 0.02 |
| ``harsh`` | 0.30 | 0.15 | 0.15 | 0.20 (5 cm) | 0.20 (3 deg) | 0.05 |

Why these numbers. ``realistic`` is a good off-the-shelf robot: a sign detector with a recall of about 0.9 on
signs of the sizes read here (what published traffic-sign and pictogram detectors report for small and medium
objects), boxes whose edges err by 5 % of their size (an IoU with the truth of about 0.85, above COCO's strict
0.75), a row mixed up one time in twenty, odometry in the same spirit as Habitat's noisy actuation for the
LoCoBot (the PyRobot noise models of Murali et al. 2019, used by the Habitat 2020 PointNav challenge: a few
centimetres per 0.25 m step and a degree or two per turn), and depth as good as an active stereo camera's
(about 2 % of the range at 2 m, the Intel RealSense D435's datasheet figure). ``harsh`` is a weak detector
(recall 0.7, IoU about 0.6, near PASCAL's 0.5 threshold), twice the actuation noise and 5 % depth error:
a stress test, not a robot anyone would ship.

What the profiles leave out: RGB noise and blur, lateral drift during a forward move (Habitat's model has
it), and misses that depend on the sign's size or angle.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Literal, get_args

from signnav.sim.simulator import SimConfig

NoiseName = Literal["clean", "realistic", "harsh"]
NOISE_NAMES: tuple[str, ...] = get_args(NoiseName)


@dataclass(frozen=True)
class NoiseProfile:
    """The noise of a simulated robot (see the module for what each number does).

    Attributes:
        miss_rate: probability that a visible hint is not given.
        box_jitter: standard deviation of each box edge, as a fraction of the box's size.
        wrong_row_rate: probability of reading another row of the same face.
        forward_noise: standard deviation of a forward move's length, as a fraction of the step.
        turn_noise: standard deviation of a turn, as a fraction of the turn angle.
        depth_noise: standard deviation of the multiplicative Gaussian noise on depth.
    """

    miss_rate: float = 0.0
    box_jitter: float = 0.0
    wrong_row_rate: float = 0.0
    forward_noise: float = 0.0
    turn_noise: float = 0.0
    depth_noise: float = 0.0

    def apply(self, config: SimConfig) -> SimConfig:
        """``config`` with this profile's noise in place of its own (every other setting kept)."""
        hints = replace(
            config.hints,
            miss_rate=self.miss_rate,
            box_jitter=self.box_jitter,
            wrong_row_rate=self.wrong_row_rate,
        )
        motion = replace(config.motion, forward_noise=self.forward_noise, turn_noise=self.turn_noise)
        return replace(config, hints=hints, motion=motion, depth_noise=self.depth_noise)


NOISE_PROFILES: dict[str, NoiseProfile] = {
    "clean": NoiseProfile(),
    "realistic": NoiseProfile(
        miss_rate=0.10,
        box_jitter=0.05,
        wrong_row_rate=0.05,
        forward_noise=0.10,
        turn_noise=0.10,
        depth_noise=0.02,
    ),
    "harsh": NoiseProfile(
        miss_rate=0.30,
        box_jitter=0.15,
        wrong_row_rate=0.15,
        forward_noise=0.20,
        turn_noise=0.20,
        depth_noise=0.05,
    ),
}


def noise_profile(name: str) -> NoiseProfile:
    """The profile called ``name``; ValueError naming the profiles if there is none."""
    if name not in NOISE_PROFILES:
        raise ValueError(f"unknown noise profile {name!r}; profiles are {', '.join(NOISE_NAMES)}")
    return NOISE_PROFILES[name]


def with_noise(config: SimConfig, name: str) -> SimConfig:
    """``config`` under the noise profile ``name``."""
    return noise_profile(name).apply(config)
