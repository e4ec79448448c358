#!/usr/bin/env python3
"""Reads a jungck EXR with the OpenEXR library (independent of the exr crate that wrote it)
and checks its channels against the NPY outputs of the same render.

usage: check.py FILE.exr COUNTS.npy DE.npy MAX_ITER
Prints one line of figures; exits 1 with the reason on any disagreement.
"""
import sys

import numpy as np
import OpenEXR


def fail(why):
    print(f"EXR check failed: {why}")
    sys.exit(1)


def main():
    path, counts_path, de_path, max_iter = sys.argv[1], sys.argv[2], sys.argv[3], int(sys.argv[4])
    counts = np.load(counts_path)
    de = np.load(de_path)
    with OpenEXR.File(path) as f:
        # (Copied out: the file's views do not outlive it.)
        header = dict(f.header())
        ch = f.channels()
        names = sorted(ch.keys())
        if names != ["DEX", "DEY", "N", "NF"]:
            fail(f"channels {names}")
        n, nf = ch["N"].pixels.copy(), ch["NF"].pixels.copy()
        dex, dey = ch["DEX"].pixels.copy(), ch["DEY"].pixels.copy()
    if n.dtype != np.uint32 or nf.dtype != np.float32 or dex.dtype != np.float32:
        fail(f"types {n.dtype} {nf.dtype} {dex.dtype}")
    if n.shape != counts.shape or dex.shape != de.shape:
        fail(f"shapes {n.shape} {counts.shape}")
    if header.get("Iterations") != max_iter:
        fail(f"Iterations {header.get('Iterations')!r}")
    if "jungck" not in header or "version" not in str(header["jungck"]):
        fail("no parameters in the header")
    inside = counts == max_iter
    if not np.array_equal(inside, n == 0xFFFFFFFF):
        fail("interior pixels differ")
    out = ~inside
    if (n[out] < 1).any():
        fail("an N of 0 (no data) for an escaped pixel")
    if (nf[out] < 0).any() or (nf[out] >= 1).any():
        fail("NF outside [0, 1)")
    # N + NF is the smooth count: it lies past the escape count by less than the smoothing's
    # extra steps.
    smooth = n[out].astype(np.float64) + nf[out]
    lag = smooth - counts[out]
    if (lag < 0).any() or (lag > 64).any():
        fail(f"N + NF from {lag.min()} to {lag.max()} past the count")
    length = np.hypot(dex.astype(np.float64), dey.astype(np.float64)).astype(np.float32)
    rel = np.abs(length - de) / np.maximum(de, 1e-30)
    if (dex[inside] != 0).any() or (dey[inside] != 0).any():
        fail("a distance estimate inside")
    if rel[out].max() > 1e-6:
        fail(f"|(DEX, DEY)| differs from --de by {rel[out].max()}")
    print(
        f"EXR read by OpenEXR {OpenEXR.__version__}: {n.shape[1]}x{n.shape[0]}, "
        f"{out.sum()} escaped, N+NF−count in [{lag.min():.3f}, {lag.max():.3f}], "
        f"|DE| agrees to {rel[out].max():.2e}"
    )


main()
