"""The SSDG pipeline steps (paper Sec. 3.4, Eq. 9-15), each shard set in, shard set out.

One module per concept: :mod:`background` (temporal median), :mod:`pseudo_label`
(Eq. 9), :mod:`segment` with :mod:`segmenters` (box-prompted instance masks),
:mod:`rectify` (Eq. 10-11), :mod:`compose` (Eq. 13-15). The ``*_step`` modules turn
shard rows into shard rows with :func:`sgv3d_data.jobs.run_shard_job` (reading rows
through :mod:`rows`); the rest is NumPy arrays in, arrays out.
"""
