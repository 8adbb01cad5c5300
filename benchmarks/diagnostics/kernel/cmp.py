import sys

import numpy as np

a, b = np.load(sys.argv[1]), np.load(sys.argv[2])
for k in a.files:
    x, y = a[k], b[k]
    same = np.array_equal(x, y, equal_nan=True)
    if not same:
        d = np.nanmax(np.abs(x.astype(float) - y.astype(float)))
        print(
            f"{k}: DIFF in {np.sum(~((x == y) | (np.isnan(x.astype(float)) & np.isnan(y.astype(float)))))} entries, max |d| {d:g}"
        )
    else:
        print(f"{k}: identical")
