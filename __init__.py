"""impactdamper: friction-driven oscillators controlled by impact dampers.

Importable API (non-dimensional units inside, SI at the rig boundary):

    from impactdamper import Params, Rig, solve, limit_cycle, continue_in_d0, sweep

Attributes load lazily so that `impactdamper derive` works before generated/ exists.
"""
__version__ = "0.1.0"

_API = {
    "Params": "impactdamper.runtime.params",
    "Rig": "impactdamper.runtime.params",
    "limit_cycle": "impactdamper.runtime.analytic",
    "solve": "impactdamper.runtime.analytic",
    "continue_in_d0": "impactdamper.runtime.analytic",
    "solve_all": "impactdamper.runtime.analytic",
    "steady_motion": "impactdamper.runtime.lyapunov",
    "continue_analytic": "impactdamper.runtime.continuation",
    "continue_orbit_palc": "impactdamper.runtime.continuation",
    "sweep": "impactdamper.runtime.sweep",
}


def __getattr__(name):
    if name in _API:
        import importlib

        return getattr(importlib.import_module(_API[name]), name)
    raise AttributeError(f"module 'impactdamper' has no attribute {name!r}")


__all__ = sorted(_API)
