"""The compiled brackets and refinement (`models._kernels.interval_roots`) against the
vectorised NumPy bracketing they replace, written out below with the per-candidate kernel
`refine_roots`: the same roots, bit for bit, on the bare half-space (isolated, interacting,
vertical, a root beside a pole) and on films."""
import math
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_array_equal

from helpers.cases import k_crossing, silica
from monofit.formats.scene import load_scene
from monofit.models import elastic
from monofit.models._kernels import refine_roots, secular_eigenvalues
from monofit.models.spheres import sphere_block

SCENES = Path(__file__).resolve().parents[2] / "data_synthetic" / "scenes"
EPS = np.finfo(float).eps


def numpy_roots(sec, data, kk, left, right, left_pole, right_pole, rtol):
    """The intervals' roots by array operations (the signs at the ends, the slivers within
    the margin of a pole, then `refine_roots` on the rest)."""
    margin_a = margin_b = 4 * EPS
    if sec.stack_poles.shape[1]:
        sp = sec.stack_poles[kk]
        margin_a = np.where(np.any(sp == left[:, None], axis=1), 1e-12, 4 * EPS)
        margin_b = np.where(np.any(sp == right[:, None], axis=1), 1e-12, 4 * EPS)
    x_a = np.where(left_pole, np.maximum(left * (1 + margin_a), 1e-24), left)
    x_b = np.where(right_pole, right * (1 - margin_b), right)
    mm_a, mp_a = secular_eigenvalues(kk, x_a, data)
    mm_b, mp_b = secular_eigenvalues(kk, x_b, data)
    out_k, out_x, out_pole = [], [], []
    no_pole = np.zeros_like(left_pole)
    for sign, va, vb, inf_a, inf_b in ((-1, mm_a, mm_b, no_pole, right_pole),
                                       (+1, mp_a, mp_b, left_pole, no_pole)):
        has = np.where(inf_a, True, va > 0) & np.where(inf_b, True, vb < 0)
        sliver_b = has & inf_b & (vb >= 0)
        sliver_a = has & inf_a & (va <= 0)
        for mask, xs, pole in ((sliver_b, x_b, right), (sliver_a, x_a, left)):
            out_k.append(kk[mask])
            out_x.append(xs[mask])
            out_pole.append(pole[mask])
        sel = np.flatnonzero(has & ~sliver_b & ~sliver_a)
        signs = np.full(sel.size, sign, dtype=np.int64)
        roots, ok = refine_roots(kk[sel], x_a[sel], x_b[sel], signs,
                                 right_pole[sel] & (sign < 0), left_pole[sel] & (sign > 0),
                                 left[sel], right[sel], data, rtol, 100)
        assert ok.all()
        out_k.append(kk[sel])
        out_x.append(roots)
        out_pole.append(np.full(sel.size, np.nan))
    return np.concatenate(out_k), np.concatenate(out_x), np.concatenate(out_pole)


def _sorted(k, x, pole):
    order = np.lexsort((x, k))
    return k[order], x[order], pole[order]


def _cases():
    yield "isolated", silica(interacting=False), "effective", np.geomspace(1e5, 3e7, 40)
    inter = silica(interacting=True)
    yield "interacting", inter, "effective", np.geomspace(1e5, 3e7, 40)
    kc = k_crossing(inter)
    yield "beside a crossing", inter, "effective", kc * (1 + np.linspace(-1e-6, 1e-6, 21))
    yield "vertical", inter, "vertical", np.geomspace(1e5, 3e7, 20)
    film = load_scene(SCENES / "polystyrene-on-aluminium-glass.toml").monolayer
    yield "film", film, "effective", 2 * math.pi / np.geomspace(3e-7, 3e-5, 30)


@pytest.mark.parametrize("case", list(_cases()), ids=lambda c: c[0])
def test_compiled_brackets_equal_numpy(case):
    _, mono, lattice, k = case
    block = sphere_block(mono, k, lattice)
    with np.errstate(all="ignore"):
        sec = elastic.secular_data(mono, k, block)
    data = elastic._Rows(sec, np.arange(k.size)).kernel_data
    intervals = elastic._candidates(sec)
    got = _sorted(*elastic._roots_of_intervals(sec, data, *intervals, 4 * EPS))
    want = _sorted(*numpy_roots(sec, data, *intervals, 4 * EPS))
    assert got[0].size > k.size
    for a, b in zip(got, want):
        assert_array_equal(a, b)
