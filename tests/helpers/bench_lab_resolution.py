"""The lab benchmark's resolution table in parallel chunks (prints it; no test).

    python tests/helpers/bench_lab_resolution.py REPS CHUNKS WORKERS OUT_FOLDER NAME
    python tests/helpers/bench_lab_resolution.py 40 8 8 reports/extraction/lab resolution

:func:`monofit._bench.lab_extraction_bench.resolution_table` (two lines 0.5 / T apart, ideal
and lab, SNR 100 and 1000) run as CHUNKS chunks per SNR of REPS / CHUNKS draws each, in
WORKERS processes (one BLAS thread each), each chunk on its own child stream of the seed
20261217: the same table as ``python -m monofit._bench.lab_extraction_bench --resolution-reps
REPS`` but for the draws, in a fraction of the wall time on a shared machine. Writes
NAME_resolution.csv and NAME.md (:func:`~monofit._bench.lab_extraction_bench.
markdown_tables`, its empty line table included) to OUT_FOLDER. Each chunk's rows are
written to OUT_FOLDER/NAME_chunks/ as it ends (the SNR 100 chunks first), and a run
stopped early is summed from those files with ``--assemble`` in place of REPS CHUNKS WORKERS
(the draws a row are then stated in the table's ``draws`` column). The workers are spawned,
not forked (a forked worker of a process that has loaded the numerical libraries can hang
on a lock held at the fork).
"""
import multiprocessing
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np
import pandas as pd

SEED = 20261217
SNRS = (100.0, 1000.0)


def _chunk(job):
    from monofit._bench.lab_extraction_bench import resolution_table

    snr, reps, stream, path = job
    table = resolution_table(reps, np.random.default_rng(stream), snrs=(snr,))
    table = table.assign(draws=reps)
    table.to_csv(path, index=False)
    return table


def main(argv):
    from monofit._bench.lab_extraction_bench import LabBenchResult, markdown_tables
    from monofit.formats.files import write_text

    start = time.perf_counter()
    if argv[0] == "--assemble":
        out, name = Path(argv[1]), argv[2]
        parts = [pd.read_csv(path) for path in sorted((out / f"{name}_chunks").glob("*.csv"))]
    else:
        reps, chunks, workers = (int(value) for value in argv[:3])
        out, name = Path(argv[3]), argv[4]
        folder = out / f"{name}_chunks"
        folder.mkdir(parents=True, exist_ok=True)
        streams = np.random.SeedSequence(SEED).spawn(len(SNRS) * chunks)
        sizes = [reps // chunks + (1 if i < reps % chunks else 0) for i in range(chunks)]
        jobs = [(snr, sizes[i], streams[s * chunks + i], folder / f"{int(snr)}_{i}.csv")
                for s, snr in enumerate(SNRS) for i in range(chunks)]
        context = multiprocessing.get_context("spawn")
        with ProcessPoolExecutor(max_workers=workers, mp_context=context) as pool:
            parts = [future.result() for future in as_completed(
                [pool.submit(_chunk, job) for job in jobs])]
    table = pd.concat(parts, ignore_index=True)
    table["hits"] = table["resolved"] * table["draws"]
    summed = table.groupby(["trace", "snr", "method"], sort=False)[["hits", "draws"]].sum()
    resolution = (summed["hits"] / summed["draws"]).round(10).rename("resolved").reset_index()
    resolution["draws"] = summed["draws"].to_numpy()
    order = {"ideal": 0, "lab": 1}
    resolution = resolution.sort_values(["trace", "snr"], key=lambda c: c.map(order)
                                        if c.name == "trace" else c, kind="stable")
    result = LabBenchResult(lines=pd.DataFrame(), resolution=resolution.reset_index(drop=True),
                            seconds=time.perf_counter() - start)
    out.mkdir(parents=True, exist_ok=True)
    write_text(out / f"{name}_resolution.csv", result.resolution.to_csv(index=False))
    write_text(out / f"{name}.md", markdown_tables(result))
    print(result.resolution.to_string(index=False))
    print(f"in {result.seconds:.0f} s")


if __name__ == "__main__":
    main(sys.argv[1:])
