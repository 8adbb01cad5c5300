"""The studies tier: what pgr measures with the library: the convergence atlas (:mod:`.atlas`, on a Dask
cluster: :mod:`.cluster`), the controllers side by side (:mod:`.compare`), ``pgr bench`` (:mod:`.bench`),
the survey mission (:mod:`.mission`), SLAM on the real datasets (:mod:`.dataset_runs`) and the filter's
consistency (:mod:`.consistency`). A study imports the library, never the app.
"""
