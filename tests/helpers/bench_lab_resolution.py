"""The lab benchmark's resolution table in parallel chunks (prints it; no test).

    python tests/helpers/bench_lab_resolution.py REPS CHUNKS WORKERS OUT_FOLDER NAME
    python tests/helpers/bench_lab_resolution.py 40 4 4 reports/extraction/lab resolution

:func:`monofit._bench.lab_extraction_bench.resolution_table` (two lines 0.5 / T apart, ideal
and lab, SNR 100 and 1000) run as CHUNKS chunks per SNR of REPS / CHUNKS draws each, in
WORKERS processes (one BLAS thread each), each chunk on its own child stream of the seed
20261217: the same table as ``python -m monofit._bench.lab_extraction_bench --resolution-reps
REPS`` but for the draws, in a fraction of the wall time on a shared machine. Writes
NAME_resolution.csv and NAME.md (:func:`~monofit._bench.lab_extraction_bench.
markdown_tables`, its empty line table included) to OUT_FOLDER.
"""
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

SEED = 20261217
SNRS = (100.0, 1000.0)


def _chunk(job):
    from monofit._bench.lab_extraction_bench import resolution_table

    snr, reps, stream = job
    table = resolution_table(reps, np.random.default_rng(stream), snrs=(snr,))
    return table.assign(draws=reps)


def main(argv):
    reps, chunks, workers = (int(value) for value in argv[:3])
    out, name = Path(argv[3]), argv[4]
    from monofit._bench.lab_extraction_bench import LabBenchResult, markdown_tables
    from monofit.formats.files import write_text

    start = time.perf_counter()
    streams = np.random.SeedSequence(SEED).spawn(len(SNRS) * chunks)
    sizes = [reps // chunks + (1 if i < reps % chunks else 0) for i in range(chunks)]
    jobs = [(snr, sizes[i], streams[s * chunks + i]) for s, snr in enumerate(SNRS)
            for i in range(chunks)]
    with ProcessPoolExecutor(max_workers=workers) as pool:
        parts = list(pool.map(_chunk, jobs))
    table = pd.concat(parts, ignore_index=True)
    table["hits"] = table["resolved"] * table["draws"]
    summed = table.groupby(["trace", "snr", "method"], sort=False)[["hits", "draws"]].sum()
    resolution = (summed["hits"] / summed["draws"]).round(10).rename("resolved").reset_index()
    order = {"ideal": 0, "lab": 1}
    resolution = resolution.sort_values(["trace", "snr"], key=lambda c: c.map(order)
                                        if c.name == "trace" else c, kind="stable")
    result = LabBenchResult(lines=pd.DataFrame(), resolution=resolution.reset_index(drop=True),
                            seconds=time.perf_counter() - start)
    out.mkdir(parents=True, exist_ok=True)
    write_text(out / f"{name}_resolution.csv", result.resolution.to_csv(index=False))
    write_text(out / f"{name}.md", markdown_tables(result))
    print(result.resolution.to_string(index=False))
    print(f"{reps} draws a row in {result.seconds:.0f} s")


if __name__ == "__main__":
    main(sys.argv[1:])
