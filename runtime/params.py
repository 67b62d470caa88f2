"""Parameters and units.

`Params` is non-dimensional (what every kernel takes). `Rig` holds the SI values of a physical rig
and converts: time tau = omega t with omega = sqrt(k/M), displacement u = x / x0 with
x0 = F(V0)/k, velocity in units of x0 omega.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

# Eq. (12): the paper's identified friction coefficients.
PAPER_ALPHA, PAPER_BETA, PAPER_GAMMA = -0.04, -0.0099, 0.0088
FRICTION = ("alpha", "beta", "gamma")  # the friction law's coefficients (eq. (6)), in this order everywhere
DAMPER = ("d0", "rm", "chi")  # the damper's: clearance, mass ratio, restitution


class InputError(ValueError):
    """A user-facing input problem; the CLI prints it as one `error:` line and exits with 2."""


@dataclass(frozen=True)
class Params:
    """Non-dimensional model parameters (eq. (6), (13)).

    alpha, beta, gamma: friction coefficients; d0 = d / (2 x0): half clearance; rm = m / M;
    chi: coefficient of restitution.
    """

    alpha: float = PAPER_ALPHA
    beta: float = PAPER_BETA
    gamma: float = PAPER_GAMMA
    d0: float = 1.0
    rm: float = 0.0
    chi: float = 0.8

    def __post_init__(self):
        for name in FRICTION + DAMPER:
            v = getattr(self, name)
            if not isinstance(v, (int, float)) or not math.isfinite(v):
                raise InputError(f"{name} must be a finite number, got {v!r}")
        if self.gamma <= 0 or self.alpha >= 0:
            raise InputError(
                f"a stable limit cycle needs alpha < 0 < gamma (eq. (11)); got alpha={self.alpha}, gamma={self.gamma}"
            )
        if self.d0 <= 0:
            raise InputError(f"d0 must be > 0 (half clearance / x0), got {self.d0}")
        if self.rm < 0:
            raise InputError(f"rm must be >= 0 (mass ratio m/M), got {self.rm}")
        if not 0 < self.chi <= 1:
            raise InputError(f"chi must satisfy 0 < chi <= 1 (coefficient of restitution), got {self.chi}")

    @property
    def friction(self):
        return (self.alpha, self.beta, self.gamma)

    @property
    def kernel_args(self):
        """In the generated kernels' order: alpha, beta, gamma, d0, rm, chi."""
        return (self.alpha, self.beta, self.gamma, self.d0, self.rm, self.chi)

    def with_(self, **kw) -> "Params":
        return replace(self, **kw)

    def as_dict(self):
        return {f: getattr(self, f) for f in FRICTION + DAMPER}


@dataclass(frozen=True)
class Rig:
    """SI description of a rig: primary mass M (kg), stiffness k (N/m), static offset x0 (m)."""

    M: float = 0.56
    k: float = 763.0
    x0: float = 0.010

    def __post_init__(self):
        for name, v in (("primary mass M", self.M), ("spring stiffness k", self.k), ("static offset x0", self.x0)):
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise InputError(f"{name} must be a positive number, got {v!r}")

    @property
    def omega(self):
        """Natural angular frequency sqrt(k/M), rad/s."""
        return math.sqrt(self.k / self.M)

    def seconds(self, tau):
        return tau / self.omega

    def metres(self, u):
        return u * self.x0

    def hertz(self, Omega):
        return Omega * self.omega / (2 * math.pi)


PAPER_RIG = Rig()
