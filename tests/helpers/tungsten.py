"""Tungsten, the transient-grating calibration standard: its Rayleigh speed from its elastic
constants, with the package's own Rayleigh solver."""
from monofit.models.materials import Material
from monofit.models.rayleigh import rayleigh_speed

#: Single-crystal elastic constants of tungsten at room temperature (Pa; Featherston and
#: Neighbours, Phys. Rev. 130, 1324, 1963) and its density (kg/m^3). Tungsten is elastically
#: isotropic to 1 % (Zener ratio 2 C44 / (C11 - C12) = 1.01).
C11, C12, C44 = 522.4e9, 204.4e9, 160.6e9
DENSITY = 19250.0


def tungsten(shear_modulus: float | None = None) -> Material:
    """Isotropic tungsten: the Voigt averages mu = (C11 - C12 + 3 C44) / 5 and
    K = (C11 + 2 C12) / 3 (or the given shear modulus with that K)."""
    mu = (C11 - C12 + 3 * C44) / 5 if shear_modulus is None else shear_modulus
    bulk = (C11 + 2 * C12) / 3
    youngs = 9 * bulk * mu / (3 * bulk + mu)
    poisson = (3 * bulk - 2 * mu) / (2 * (3 * bulk + mu))
    return Material(DENSITY, youngs, poisson)


def tungsten_rayleigh_speed() -> float:
    """c_R of tungsten (m/s) from the Voigt-averaged isotropic constants: 2664.3 m/s.
    With mu = C44 instead (the other isotropic reading of a cubic crystal this close to
    isotropy) it is 2669.3 m/s: the two routes agree to 0.2 %."""
    return rayleigh_speed(tungsten())
