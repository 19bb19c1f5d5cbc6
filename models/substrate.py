"""The substrate as a type: the elastic half-space the spheres sit on, bare or coated with
films, behind one small interface.

Units are SI at the edge: k (rad/m), omega (rad/s), stiffness S per area (N/m^3; times the
area per sphere a spring constant), in the coordinates (u0, w0') with w0 = i w0' of
`models.halfspace`.

Two implementations, one interface:

- `HalfSpace`: the bare isotropic half-space (`models.halfspace`, the formula written once).
- `LayeredHalfSpace`: films on it, top first (`models.layered` below c_T k, with the poles of
  its stiffness and their Wittrick-Williams count; `models.layered_outgoing` and
  `models.layered.outgoing_stack_terms` at complex frequency).

Both give the bulk speeds of the half-space (c_T and c_L set x = (omega / c_T k)^2, the
bound region and the sheets), the material the spheres touch, the real surface stiffness
below c_T k, its poles and their count below a frequency (none on the bare half-space), the
outgoing stiffness on the real axis and the causal half-plane (the response), and the
stiffness on a sheet of the half-space at complex frequency (the leaky poles). The only
sheet choice is the half-space's: the films' propagators are entire in x.

`Monolayer.half_space` returns the one of its substrate and films; `Monolayer` also accepts
either type as its `substrate` (the films then come from it).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ._leaky_kernels import surface_values
from .halfspace import (
    SHEETS,
    outgoing_stiffness,
    sheet_kappa_slope,
    sheet_slope,
    sheet_stiffness,
    surface_stiffness,
)
from .layered import (
    as_layers,
    film_indices,
    layer_data,
    layered_surface_stiffness,
    pole_count_at_one,
    stack_poles,
    stack_stiffness,
)
from .layered_outgoing import condense_films, condense_layers, layer_data_to
from .materials import Material

__all__ = ["FILM_PARAMETERS", "SUBSTRATE_PARAMETERS", "HalfSpace", "LayeredHalfSpace",
           "half_space_of"]

#: The half-space's properties the stiffness is differentiated by (`parameter_derivatives`),
#: in this order, each at the other two fixed: c_T (m/s), c_L (m/s), density (kg/m^3).
SUBSTRATE_PARAMETERS = ("c_T", "c_L", "density")
#: A film's properties the stiffness is differentiated by (`film_derivatives`), in this
#: order, each at the others fixed: thickness (m), c_T (m/s), c_L (m/s), density (kg/m^3).
FILM_PARAMETERS = ("thickness", "c_T", "c_L", "density")
#: Relative step of the complex-step derivative in x (exact to rounding: no subtraction).
_COMPLEX_STEP = 1e-30
#: Points and relative radius of the circle of the contour derivative (films on a sheet).
_CONTOUR_POINTS = 16
_CONTOUR_RADIUS = 1e-4


def _matrix(su, suw, sw) -> np.ndarray:
    return np.stack([np.stack([su, suw], -1), np.stack([suw, sw], -1)], -2)


def _x(material: Material, k, omega):
    """Broadcast k, omega (flattened) and x = (omega / c_T k)^2."""
    k, omega = np.broadcast_arrays(np.asarray(k, float), np.asarray(omega))
    shape = k.shape
    k, omega = k.ravel(), omega.ravel()
    return shape, k, omega, (omega / (material.c_T * k)) ** 2


@dataclass(frozen=True)
class HalfSpace:
    """The bare isotropic elastic half-space.

    Parameters
    ----------
    material : Material
    """

    material: Material

    def __post_init__(self) -> None:
        if not isinstance(self.material, Material):
            raise TypeError(f"`material` must be a Material, got {self.material!r}")

    @property
    def layers(self) -> tuple:
        """The films, top first: none."""
        return ()

    @property
    def c_T(self) -> float:
        """Shear speed of the half-space (m/s)."""
        return self.material.c_T

    @property
    def c_L(self) -> float:
        """Longitudinal speed of the half-space (m/s)."""
        return self.material.c_L

    @property
    def kappa(self) -> float:
        """c_T^2 / c_L^2 of the half-space."""
        return (self.material.c_T / self.material.c_L) ** 2

    @property
    def contact_material(self) -> Material:
        """The material the spheres touch."""
        return self.material

    def _scale(self, k):
        return self.material.shear_modulus * k

    def stack_data(self, k, x_max=None) -> tuple:
        """The film stack's data for the compiled kernels at wavenumbers `k` (rad/m), bottom
        layer first (n_layers = 0 for the bare half-space): sublayers for real x in [0, 1]
        (`models.layered.layer_data`, the bound solver), or, with `x_max` (shape (n_k,)),
        for complex ``|x|`` <= x_max (`models.layered_outgoing.layer_data_to`, the leaky
        solve)."""
        k = np.asarray(k, float)
        if x_max is None:
            return layer_data(self.layers, self.material, k)
        return layer_data_to(self.layers, self.material, k, x_max)

    def surface_stiffness(self, k, omega) -> np.ndarray:
        """S (N/m^3) at 0 <= omega <= c_T k, real symmetric, shape broadcast(k, omega) + (2, 2).

        Raises ValueError outside that range."""
        shape, k, omega, x = _x(self.material, k, omega)
        if np.any(~(x >= 0) | (x > 1)):
            raise ValueError("`omega` must lie in [0, c_T k] of the half-space")
        S = _matrix(*surface_stiffness(x, self.kappa))
        return (S * self._scale(k)[:, None, None]).reshape(shape + (2, 2))

    def poles(self, k) -> np.ndarray:
        """omega (rad/s) of the poles of S below c_T k at each k, shape (n_k, n_max),
        NaN-padded: none for the bare half-space (n_max = 0)."""
        return np.zeros((np.size(k), 0))

    def clamped_count(self, k, omega) -> np.ndarray:
        """Number of poles of S below omega (the J0 term of the Wittrick-Williams count):
        zero for the bare half-space. Shape broadcast(k, omega)."""
        k, omega = np.broadcast_arrays(np.asarray(k, float), np.asarray(omega, float))
        return np.zeros(k.shape, dtype=np.int64)

    def outgoing_stiffness(self, k, omega) -> np.ndarray:
        """S (N/m^3) with outgoing radiation: real omega >= 0 (the real-axis limit from the
        causal side) or complex with Im omega < 0. Complex, shape broadcast(k, omega) + (2, 2)."""
        shape, k, omega, x = _x(self.material, k, omega)
        S = _matrix(*self._outgoing(x, k))
        return (S * self._scale(k)[:, None, None]).reshape(shape + (2, 2))

    def outgoing_grid(self, k, omega, dimensionless: bool = False) -> np.ndarray:
        """`outgoing_stiffness` on the grid of wavenumbers `k` (rad/m, shape (n_k,)) by
        frequencies `omega` (rad/s, shape (n_f,), as there): shape (n_k, n_f, 2, 2), complex,
        computed row by row (on films one condensation per wavenumber for all its
        frequencies, with the sublayers of the row's largest frequency). With
        `dimensionless`, S / (mu k) (mu of the half-space) instead of S."""
        k = np.asarray(k, float)
        x = (np.asarray(omega)[None, :] / (self.c_T * k[:, None])) ** 2
        S = _matrix(*self._outgoing_rows(x, k))
        return S if dimensionless else S * self._scale(k)[:, None, None, None]

    def _outgoing(self, x, k):
        return tuple(part[:, 0] for part in self._outgoing_rows(x[:, None], k))

    def _outgoing_rows(self, x, k):
        return outgoing_stiffness(x, self.kappa)

    def sheet_stiffness(self, k, omega, sheet: str) -> np.ndarray:
        """S (N/m^3) at complex omega on a sheet of the half-space (`models.halfspace.SHEETS`:
        "proper", "shear-leaky", "leaky"), continued through the films if any. Complex,
        shape broadcast(k, omega) + (2, 2)."""
        if sheet not in SHEETS:
            raise ValueError(f"`sheet` must be one of {sorted(SHEETS)}, got {sheet!r}")
        shape, k, omega, x = _x(self.material, k, np.asarray(omega, complex))
        S = _matrix(*self._sheet(x, k, sheet))
        return (S * self._scale(k)[:, None, None]).reshape(shape + (2, 2))

    def _sheet(self, x, k, sheet):
        return sheet_stiffness(x, self.kappa, sheet)

    def stiffness_slope(self, k, omega, sheet: str | None = None) -> np.ndarray:
        """dS / d omega^2 (N/m^3 per (rad/s)^2) at fixed k, shape broadcast(k, omega) + (2, 2).

        With `sheet` None: real 0 <= omega < c_T k (the bound region), real, by complex step
        in x = (omega / c_T k)^2 (S is analytic in x there; Im S(x + i h) / h with
        h = 1e-30 x is exact to rounding). With a sheet (`models.halfspace.SHEETS`): complex
        omega on it, complex; analytic on the bare half-space (`models.halfspace.sheet_slope`),
        through films by a contour derivative (the class's docstring)."""
        if sheet is not None and sheet not in SHEETS:
            raise ValueError(f"`sheet` must be None or one of {sorted(SHEETS)}, got {sheet!r}")
        dtype = float if sheet is None else complex
        shape, k, omega, x = _x(self.material, k, np.asarray(omega, dtype))
        if sheet is None:
            if np.any(~(x >= 0) | (x >= 1)):
                raise ValueError("`omega` must lie in [0, c_T k) of the half-space")
            h = _COMPLEX_STEP * np.maximum(x, np.finfo(float).tiny)
            slope = tuple(np.imag(part) / h for part in self._bound_step(x + 1j * h, k))
        else:
            slope = self._sheet_slope(x, k, sheet)
        factor = self._scale(k) / (self.c_T * k) ** 2
        return (_matrix(*slope) * factor[:, None, None]).reshape(shape + (2, 2))

    def _bound_step(self, x, k):
        """S / (mu k) at x just off the real axis of [0, 1), principal roots (analytic)."""
        return surface_stiffness(x, self.kappa)

    def _sheet_slope(self, x, k, sheet):
        return sheet_slope(x, self.kappa, sheet)

    def parameter_derivatives(self, k, omega, sheet: str | None = None) -> np.ndarray:
        """dS / d (c_T, c_L, density) at fixed k and omega (`SUBSTRATE_PARAMETERS`, each at
        the other two fixed), shape broadcast(k, omega) + (3, 2, 2): N/m^3 per m/s, per m/s
        and per kg/m^3.

        With S = rho c_T^2 k s(x, kappa), x = (omega / c_T k)^2, kappa = c_T^2 / c_L^2:
        dS / d rho = S / rho, dS / d c_T = 2 rho c_T k (s - x ds/dx + kappa ds/d kappa),
        dS / d c_L = -2 rho c_T^2 k kappa (ds / d kappa) / c_L, with ds/dx and ds/d kappa
        analytic (`models.halfspace.sheet_slope`, `sheet_kappa_slope`). `sheet` as in
        `stiffness_slope` (None: real omega in [0, c_T k), real result)."""
        if sheet is not None and sheet not in SHEETS:
            raise ValueError(f"`sheet` must be None or one of {sorted(SHEETS)}, got {sheet!r}")
        if sheet is not None and not self.parameters_on_sheets:
            raise ValueError(
                "the stiffness's derivatives in the half-space's c_T, c_L and density are "
                "taken through films at real omega below c_T k only (sheet None), not on a "
                "sheet")
        dtype = float if sheet is None else complex
        shape, k, omega, x = _x(self.material, k, np.asarray(omega, dtype))
        if sheet is None and np.any(~(x >= 0) | (x >= 1)):
            raise ValueError("`omega` must lie in [0, c_T k) of the half-space")
        on = "proper" if sheet is None else sheet
        kappa = self.kappa
        s = _matrix(*sheet_stiffness(x, kappa, on))
        s_x = _matrix(*sheet_slope(x, kappa, on))
        s_kappa = _matrix(*sheet_kappa_slope(x, kappa, on))
        rho, c_T = self.material.density, self.c_T
        kk = k[:, None, None]
        d_c_T = 2.0 * rho * c_T * kk * (s - x[:, None, None] * s_x + kappa * s_kappa)
        d_c_L = -2.0 * rho * c_T**2 * kk * kappa * s_kappa / self.c_L
        d_rho = c_T**2 * kk * s
        out = np.stack([d_c_T, d_c_L, d_rho], axis=1)
        if sheet is None:
            out = out.real
        return out.reshape(shape + (3, 2, 2))

    @property
    def parameters_on_sheets(self) -> bool:
        """Whether `parameter_derivatives` answers on the sheets (the leaky poles) too: on
        the bare half-space, yes."""
        return True


@dataclass(frozen=True)
class LayeredHalfSpace(HalfSpace):
    """Films on the half-space, top layer first (`models.layered.Layer` objects or
    (thickness in m, Material) pairs). Layers of zero thickness are kept in `layers` and ignored in
    the mechanics, as everywhere in `models`.

    Parameters
    ----------
    material : Material
        The half-space.
    films : tuple of Layer
        Top layer first (`layers` reads them, as on `HalfSpace`).
    """

    films: tuple = ()

    def __post_init__(self) -> None:
        super().__post_init__()
        object.__setattr__(self, "films", as_layers(self.films))

    @property
    def layers(self) -> tuple:
        """The films, top first."""
        return self.films

    @property
    def contact_material(self) -> Material:
        """The top film of non-zero thickness (or the half-space)."""
        kept = [la for la in self.films if la.thickness > 0]
        return kept[0].material if kept else self.material

    def surface_stiffness(self, k, omega) -> np.ndarray:
        return layered_surface_stiffness(self.material, self.films, k, omega)

    surface_stiffness.__doc__ = HalfSpace.surface_stiffness.__doc__

    def poles(self, k) -> np.ndarray:
        """omega (rad/s) of the poles of S below c_T k at each k (the modes of the stack with
        its top surface clamped), shape (n_k, n_max), NaN-padded, ascending."""
        k = np.atleast_1d(np.asarray(k, float))
        data = layer_data(self.films, self.material, k)
        if data[0].shape[0] == 0:
            return np.zeros((k.size, 0))
        n_max = int(pole_count_at_one(k.size, self.kappa, data).max())
        x = stack_poles(k.size, self.kappa, data, max(n_max, 1))[:, :n_max]
        return np.sqrt(x) * self.c_T * k[:, None]

    def clamped_count(self, k, omega) -> np.ndarray:
        """Number of poles of S below omega (0 <= omega <= c_T k): J0 of the
        Wittrick-Williams count (`models.layered.stack_terms`). Shape broadcast(k, omega)."""
        k, omega = np.broadcast_arrays(np.asarray(k, float), np.asarray(omega, float))
        shape = k.shape
        kf, x = k.ravel(), (omega.ravel() / (self.c_T * k.ravel())) ** 2
        if np.any(~(x >= 0) | (x > 1)):
            raise ValueError("`omega` must lie in [0, c_T k] of the half-space")
        data = layer_data(self.films, self.material, kf)
        if data[0].shape[0] == 0:
            return np.zeros(shape, dtype=np.int64)
        return stack_stiffness(np.arange(kf.size), x, self.kappa, data)[3].reshape(shape)

    def _outgoing_rows(self, x, k):
        bare = outgoing_stiffness(x, self.kappa)
        if not film_indices(self.films, self.material, k):
            return bare
        return condense_layers(x, bare, self.material, self.films, k)

    def _sheet(self, x, k, sheet, x_max=None):
        bare = sheet_stiffness(x, self.kappa, sheet)
        if not film_indices(self.films, self.material, k):
            return bare
        data = layer_data_to(self.films, self.material, k,
                             np.abs(x) if x_max is None else x_max)
        code = np.full(x.size, list(SHEETS).index(sheet), dtype=np.int64)
        return surface_values(np.ascontiguousarray(np.sqrt(x + 0j)), np.arange(k.size),
                              code, np.full(k.size, self.kappa), data)

    def _bound_step(self, x, k):
        bare = outgoing_stiffness(x, self.kappa)       # principal roots: proper, analytic
        if not film_indices(self.films, self.material, k):
            return bare
        rows = condense_layers(x[:, None], tuple(b[:, None] for b in bare), self.material,
                               self.films, k)
        return tuple(part[:, 0] for part in rows)

    def _sheet_slope(self, x, k, sheet):
        if not film_indices(self.films, self.material, k):
            return sheet_slope(x, self.kappa, sheet)
        # Cauchy's formula on a circle of radius r about x, by the trapezoidal rule:
        # f'(x) = mean_j f(x + r w_j) / (r w_j), w_j the n-th roots of unity; the error is
        # of order (r / R)^n, R the distance to the nearest singularity, plus rounding
        # eps |x| / r (about 2e-12 relative). One set of sublayers for the whole circle.
        n = _CONTOUR_POINTS
        r = _CONTOUR_RADIUS * np.abs(x)
        w = np.exp(2j * np.pi * np.arange(n) / n)
        step = r[:, None] * w[None, :]
        values = self._sheet((x[:, None] + step).ravel(), np.repeat(k, n), sheet,
                             x_max=np.repeat(np.abs(x) + r, n))
        return tuple(np.mean(v.reshape(x.size, n) / step, axis=1) for v in values)

    def film_derivatives(self, k, omega) -> np.ndarray:
        """dS / d (thickness, c_T, c_L, density) of each film (`FILM_PARAMETERS`, each at the
        others and at the half-space fixed) at real 0 <= omega < c_T k, shape
        broadcast(k, omega) + (n_films, 4, 2, 2), films top first as in `layers`: N/m^3 per
        m, per m/s, per m/s and per kg/m^3.

        By complex step (h = 1e-30 of the value) through the condensation
        (`models.layered_outgoing.condense_films`): the propagators are entire in x and
        analytic in k h and in the layer's mu / mu_hs = rho c_T^2 / mu_hs, rho / rho_hs and
        c_T^2 / c_L^2, the sublayers are counted from the real parts. A film left out of the
        mechanics at these wavenumbers (zero thickness, or k h below
        `models.layered.MIN_FILM_KH` at every one) has derivative 0."""
        shape, k, omega, x = _x(self.material, k, np.asarray(omega, float))
        if np.any(~(x >= 0) | (x >= 1)):
            raise ValueError("`omega` must lie in [0, c_T k) of the half-space")
        kept = film_indices(self.films, self.material, k)          # bottom first
        out = np.zeros((x.size, len(self.films), len(FILM_PARAMETERS), 2, 2))
        mu_hs, rho_hs = self.material.shear_modulus, self.material.density
        xc = (x + 0j)[:, None]
        bare = outgoing_stiffness(xc, self.kappa)

        def numbers(layer, changed=None, step=0.0):
            values = {"thickness": layer.thickness, "c_T": layer.material.c_T,
                      "c_L": layer.material.c_L, "density": layer.material.density}
            if changed is not None:
                values[changed] = values[changed] + 1j * step
            return (values["thickness"], values["density"] * values["c_T"] ** 2 / mu_hs,
                    values["density"] / rho_hs, (values["c_T"] / values["c_L"]) ** 2), values

        films = [numbers(self.films[i])[0] for i in kept]
        for position, index in enumerate(kept):
            for j, name in enumerate(FILM_PARAMETERS):
                h = _COMPLEX_STEP * numbers(self.films[index])[1][name]
                stepped = list(films)
                stepped[position] = numbers(self.films[index], name, h)[0]
                S = condense_films(xc, bare, stepped, k)
                out[:, index, j] = _matrix(*(np.imag(part[:, 0]) / h for part in S))
        return (out * self._scale(k)[:, None, None, None, None]).reshape(
            shape + (len(self.films), len(FILM_PARAMETERS), 2, 2))

    def parameter_derivatives(self, k, omega, sheet: str | None = None) -> np.ndarray:
        """dS / d (c_T, c_L, density) of the half-space under the films, as on `HalfSpace`;
        through films at real 0 <= omega < c_T k only (`sheet` None; ValueError on a
        sheet), by complex step (h = 1e-30 of the value) through the condensation
        (`models.layered_outgoing.condense_films`): the half-space's properties enter
        x = (omega / c_T k)^2, kappa, its outgoing stiffness (principal roots, analytic on
        [0, 1)), the films' ratios mu / mu_hs and rho / rho_hs, and the scale mu_hs k."""
        k_flat = np.atleast_1d(np.asarray(k, float)).ravel()
        if not film_indices(self.films, self.material, k_flat):
            return HalfSpace(self.material).parameter_derivatives(k, omega, sheet)
        if sheet is not None:
            return super().parameter_derivatives(k, omega, sheet)      # raises
        shape, k, omega, x = _x(self.material, k, np.asarray(omega, float))
        if np.any(~(x >= 0) | (x >= 1)):
            raise ValueError("`omega` must lie in [0, c_T k) of the half-space")
        kept = [self.films[i] for i in film_indices(self.films, self.material, k)]
        base = {"c_T": self.c_T, "c_L": self.c_L, "density": self.material.density}
        out = np.zeros((x.size, len(SUBSTRATE_PARAMETERS), 2, 2))
        for j, name in enumerate(SUBSTRATE_PARAMETERS):
            h = _COMPLEX_STEP * base[name]
            v = dict(base)
            v[name] = v[name] + 1j * h
            mu_hs = v["density"] * v["c_T"] ** 2
            xc = ((omega / (v["c_T"] * k)) ** 2 + 0j)[:, None]      # the analytic form
            films = [(la.thickness, la.material.shear_modulus / mu_hs,
                      la.material.density / v["density"],
                      (la.material.c_T / la.material.c_L) ** 2) for la in kept]
            s = condense_films(xc, outgoing_stiffness(xc, (v["c_T"] / v["c_L"]) ** 2),
                               films, k)
            out[:, j] = _matrix(*(np.imag(mu_hs * k * part[:, 0]) / h for part in s))
        return out.reshape(shape + (len(SUBSTRATE_PARAMETERS), 2, 2))

    @property
    def parameters_on_sheets(self) -> bool:
        """Whether `parameter_derivatives` answers on the sheets (the leaky poles) too: only
        with no film of non-zero thickness."""
        return not any(la.thickness > 0 for la in self.films)


def half_space_of(substrate: Material, layers=()) -> HalfSpace:
    """The substrate type of a half-space and its films: `HalfSpace` when no layer has a
    thickness, else `LayeredHalfSpace`."""
    layers = as_layers(layers)
    if any(la.thickness > 0 for la in layers):
        return LayeredHalfSpace(substrate, layers)
    return HalfSpace(substrate)
