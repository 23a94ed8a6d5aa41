#!/usr/bin/env python3
"""Makes dtaidistance.json: DTW distances computed by dtaidistance 2.5.1
(PyPI) on fixed inputs, which the elastic crate's tests must reproduce to
1e-5 relative.

    pip install dtaidistance==2.5.1
    python3 crates/elastic/testdata/make_vectors.py > crates/elastic/testdata/dtaidistance.json

The inputs are generated here from a fixed seed and written into the JSON, so
the test does not depend on this script or on numpy's generator. Both the C
extension and the pure-Python path are recorded when they are available;
they must agree.
"""
import json
import sys

import numpy as np
import dtaidistance
from dtaidistance import dtw, dtw_ndim

assert dtaidistance.__version__ == "2.5.1", dtaidistance.__version__

rng = np.random.default_rng(20031201)
cases = []

def add(name, a, b):
    a = np.asarray(a, dtype=np.double)
    b = np.asarray(b, dtype=np.double)
    if a.ndim == 1:
        d_c = dtw.distance(a, b, use_c=True)
        d_py = dtw.distance(a, b, use_c=False)
        fn = "dtw.distance"
        rows_a = [[float(x)] for x in a]
        rows_b = [[float(x)] for x in b]
    else:
        d_c = dtw_ndim.distance(a, b, use_c=True)
        d_py = dtw_ndim.distance(a, b, use_c=False)
        fn = "dtw_ndim.distance"
        rows_a = a.tolist()
        rows_b = b.tolist()
    assert abs(d_c - d_py) <= 1e-9 * max(1.0, d_py), (name, d_c, d_py)
    cases.append({"name": name, "function": fn, "a": rows_a, "b": rows_b, "distance": float(d_py)})

# Hand-checkable ones first.
add("1d-identical", [0, 1, 2, 1, 0], [0, 1, 2, 1, 0])
add("1d-stretched", [0, 1, 2], [0, 0, 1, 1, 2, 2])
add("1d-one-frame", [3.0], [0.0, 1.0, 2.0])
add("1d-shifted", [0, 0, 1, 2, 1, 0], [0, 1, 2, 1, 0, 0])
# Random 1-D series of various lengths.
for n, m in [(1, 1), (2, 7), (10, 10), (17, 5), (40, 33)]:
    add(f"1d-random-{n}x{m}", rng.normal(size=n), rng.normal(size=m))
# Random n-D series: feature widths like one level (3, 9, 15) and the body (45+).
for n, m, d in [(1, 4, 3), (5, 5, 3), (12, 7, 9), (20, 31, 15), (25, 18, 48), (40, 30, 48)]:
    add(f"nd-random-{n}x{m}x{d}", rng.normal(size=(n, d)), rng.normal(size=(m, d)))
# A smooth pair, like two takes of one motion.
t1 = np.linspace(0, 2 * np.pi, 30)
t2 = np.linspace(0, 2 * np.pi, 45) ** 1.1 / (2 * np.pi) ** 0.1
add("nd-smooth-30x45x6", np.stack([np.sin(k * t1) for k in range(1, 7)], 1), np.stack([np.sin(k * t2) for k in range(1, 7)], 1))

# One case per line keeps diffs readable.
out = sys.stdout
out.write('{"generator": "dtaidistance %s", "script": "crates/elastic/testdata/make_vectors.py", "cases": [\n' % dtaidistance.__version__)
out.write(",\n".join(json.dumps(c) for c in cases))
out.write("\n]}\n")
