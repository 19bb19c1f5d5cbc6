"""Physical cases shared by the tests: the paper's silica example (Sec. IV)."""
import math

from monofit.models import Material, Monolayer, resonances

SILICA = Material(density=2200.0, youngs_modulus=73e9, poisson_ratio=0.17)
DIAMETER = 1.08e-6
ADHESION = 0.063


def silica(interacting=True, **kw) -> Monolayer:
    return Monolayer.from_adhesion(SILICA, SILICA, DIAMETER, ADHESION, interacting=interacting,
                                   **kw)


def k_crossing(mono: Monolayer, key="f_RH_Hz") -> float:
    """Wavenumber where a contact resonance meets the Rayleigh line (rad/m)."""
    r = resonances(mono)
    return 2 * math.pi * r[key] / r["c_R_m_per_s"]


