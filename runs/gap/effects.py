"""The effects library as the gap diagnosis uses it: for each effect of stalkdem's
[[effects]] (src/physics/effects/, `stalkdem effects`), the deck block that switches it on for
one case of the paper's tests, the step its signature is measured with, and its plausible
range (the largest magnitude the literature supports; the detectability of an effect is judged
at it).

Magnitudes are in the deck's own units (see each header in src/physics/effects/):
  gradient    relative strength change per internode (Zhang et al. 2016: about 0.09)
  nodes       relative change of bonds within 20 mm of a node (sign free)
  rate        relative strength change per decade of loading rate (a few %: guide, effect 4)
  anisotropy  relative change of transverse skin bonds (rind fibres run axially: < 0)
  weibull     coefficient of variation of bond strength (natural fibres 0.15-0.5)
  moisture    moisture fraction above the model's (the paper's stalks: 8.8 %)
The crusher's effects (air_drag, feed_speed) move no fracture test; crusher.py treats them.
"""

import math
import os
import sys
from dataclasses import dataclass

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "paper"))

import cases  # noqa: E402

BENDING_SPEED = 5e-3 / 60      # m/s, the paper's bending test (5 mm/min)
COMPRESSION_SPEED = 10e-3 / 60  # m/s, the paper's compression test (10 mm/min)
HAMMER_HEAD_RADIUS = 0.430     # m, pivot to the hammer head's striking edge (cases.py)


def impact_speed():
    """m/s of the pendulum head at the bottom of its swing from RELEASE_DEG (energy
    conservation, I w^2 / 2 = m g L_com (1 - cos theta0))."""
    w = math.sqrt(2 * cases.HAMMER_MASS * cases.G * cases.HAMMER_COM *
                  (1 - math.cos(math.radians(cases.RELEASE_DEG))) / cases.HAMMER_INERTIA)
    return w * HAMMER_HEAD_RADIUS


def loading_rate(test):
    """m/s of the REAL test (the simulation's press is faster: see rate_study.py)."""
    return {"impact": impact_speed(), "bending": BENDING_SPEED,
            "compression": COMPRESSION_SPEED}[test]


@dataclass(frozen=True)
class Effect:
    name: str
    step: float          # magnitude of the signature run
    plausible: float     # largest plausible |magnitude|
    sign: int            # +1 / -1: the sign the literature expects; 0: either
    what: str
    scatter: bool = False  # a random field: each seed of its deck table is one realisation

    def block(self, case, magnitude, seed=None):
        """[[effects]] table of this effect at `magnitude` for `case` (empty at 0: the baseline
        deck, bit for bit); `seed` picks a scatter's realisation (None or 1: the deck's
        default, seed 1)."""
        if magnitude == 0:
            return ""
        extra = f"loading_rate = {loading_rate(case.test):.6g}\n" if self.name == "rate" else ""
        if self.scatter and seed not in (None, 1):
            extra += f"seed = {int(seed)}\n"
        return f'\n[[effects]]\ntype = "{self.name}"\nmagnitude = {magnitude:.6g}\n{extra}'


CATALOGUE = {e.name: e for e in (
    Effect("gradient", 0.09, 0.15, +1, "continuous strength/stiffness gradient along the stalk"),
    Effect("nodes", -0.3, 0.5, 0, "node zones with their own bond properties"),
    Effect("rate", 0.05, 0.08, +1, "loading-rate dependence of bond strength"),
    Effect("anisotropy", -0.4, 0.6, -1, "transverse skin bonds weaker than axial ones"),
    Effect("weibull", 0.3, 0.5, +1, "random (Weibull) scatter of bond strength", scatter=True),
    Effect("moisture", 0.05, 0.1, 0, "moisture content different from the model's"),
)}


def blocks(case, magnitudes, scatter_seed=None):
    """The [[effects]] tables of several effects ({name: magnitude}) for one case, a scatter's
    realisation `scatter_seed`."""
    return "".join(CATALOGUE[n].block(case, m, scatter_seed)
                   for n, m in sorted(magnitudes.items()))

# Simulation noise: the baseline with every bond's strength perturbed by 2 % (a Weibull
# variate, one seed per member). Fracture is chaotic: such a perturbation is what separates
# two "identical" simulations of different specimens, and its spread is the simulation's own
# scatter, which the diagnosis adds to the measurement's.
NOISE_COV = 0.02


def noise_block(seed):
    if not seed:
        return ""
    return (f'\n[[effects]]\ntype = "weibull"\nmagnitude = {NOISE_COV:g}\nseed = {int(seed)}\n')
