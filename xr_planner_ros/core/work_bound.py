# Copyright 2026 xr_planner_ros contributors
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.

"""
A bound on the work of one constraint check.

A check evaluates every trajectory of its batch at every sample at once:
its arrays hold rows x samples points, about :data:`BYTES_PER_SAMPLE` bytes
each at their peak. With allowed but extreme settings (10000 particles,
100000 samples) one batch would need more than 100 GB, and a cancel request,
tested between checks, would wait minutes. A batch whose estimated size
exceeds :data:`MAX_CHECK_SAMPLES` is therefore checked in chunks of rows
(each chunk a check of its own, so a cancel takes effect between chunks).
The rows of a batch are independent: a chunked check gives each row the
verdict it has in the whole batch (the last bits of its values may differ,
as between any two batchings). Batches of the default settings stay far
below the bound and are checked whole, as before. A single trajectory that
exceeds the bound is refused with the reason.
"""

import dataclasses

import numpy as np

# Samples one check may hold at once (rows x samples per row): about 110 MB
# at the peak and 0.25 s of work on one core.
MAX_CHECK_SAMPLES = 250_000
# Peak bytes per sample point of a check (measured with tracemalloc: 270 at
# the search precision, 450 at the final one).
BYTES_PER_SAMPLE = 450
# Near-singular instants assumed per trajectory when a chunk is sized (each
# adds its local samples); the paper task's trajectories have one to three.
LOCAL_MINIMA_ESTIMATE = 4


def samples_per_row(n_uniform, n_local):
    """Estimated samples of one trajectory: the even ones and the local ones."""
    return int(n_uniform) + int(n_local) * LOCAL_MINIMA_ESTIMATE


def check_chunks(rows, n_uniform, n_local, max_samples=None):
    """
    Split the rows of a batch into chunks of bounded work.

    Parameters
    ----------
    rows : int
        Trajectories in the batch.
    n_uniform, n_local : int
        Sample counts of the check.
    max_samples : int, optional
        Largest number of samples of one chunk (default :data:`MAX_CHECK_SAMPLES`).

    Returns
    -------
    list of slice
        The chunks, in order; one slice over every row when the batch fits.

    Raises
    ------
    ValueError
        If a single trajectory needs more samples than ``max_samples``.

    """
    max_samples = MAX_CHECK_SAMPLES if max_samples is None else max_samples
    per_row = samples_per_row(n_uniform, n_local)
    if per_row > max_samples:
        raise ValueError(
            f'one trajectory check needs about {per_row} samples '
            f'({per_row * BYTES_PER_SAMPLE / 1e6:.0f} MB), more than the bound of '
            f'{max_samples}: lower sampling.n_uniform or sampling.n_local')
    step = max(1, max_samples // per_row)
    return [slice(first, min(first + step, rows)) for first in range(0, max(rows, 1), step)]


def rows_of(chunk, rows, *values):
    """Each of ``values`` restricted to ``chunk`` if it has one entry per row, else as is."""
    return tuple(value[chunk] if _per_row(value, rows) else value for value in values)


def _per_row(value, rows):
    return value is not None and np.ndim(value) > 0 and len(value) == rows


def merge_reports(reports):
    """One report of the rows of several reports of the same checker, in order."""
    first = reports[0]
    return dataclasses.replace(
        first, T=np.concatenate([report.T for report in reports]),
        values=np.concatenate([report.values for report in reports]),
        turns=np.concatenate([report.turns for report in reports]),
        winding_ok=np.concatenate([report.winding_ok for report in reports]))
