"""Print the static interaction of the contacts through the substrate for every shipped
benchmark scene: the lattice sum S of the half-space point-load compliance (Ewald,
monofit.models.static_interaction), the stiffening K_eff / K_N - 1 of the sphere-substrate
normal spring, and the bias of a DMT-equivalent work of adhesion, (K_eff / K_N)^3 - 1.

    python tests/helpers/static_interaction_table.py

A Markdown table (docs/forward-model.md, "Static interaction through the substrate").
"""
from __future__ import annotations

import math
import sys
from pathlib import Path

if __package__ in (None, ""):
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from helpers.paths import ROOT
from monofit import load_scene
from monofit.models.static_interaction import (
    lattice_compliance_sum,
    lattice_vectors,
    static_stiffening,
)


def rows():
    for path in sorted((ROOT / "data_synthetic" / "scenes").glob("*.toml")):
        mono = load_scene(path).monolayer
        vectors = lattice_vectors(mono.packing, mono.area_per_sphere)
        spacing = float(math.hypot(*vectors[0]))
        s = lattice_compliance_sum(vectors)
        k = static_stiffening(mono)
        yield (path.stem, mono.packing, spacing / mono.diameter, s * spacing, mono.K_N, k,
               (1.0 + k) ** 3 - 1.0, bool(mono.layers))


def main() -> None:
    print("| scene | packing | spacing / D | S x spacing | K_N (N/m) | K_eff / K_N - 1 "
          "| w bias | films |")
    print("| --- | --- | ---: | ---: | ---: | ---: | ---: | --- |")
    for name, packing, ratio, sigma, k_n, stiff, bias, films in rows():
        print(f"| {name} | {packing} | {ratio:.3g} | {sigma:.5f} | {k_n:.4g} | "
              f"{100 * stiff:+.2f} % | {100 * bias:+.2f} % | {'yes' if films else 'no'} |")


if __name__ == "__main__":
    main()
