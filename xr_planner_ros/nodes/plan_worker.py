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
A single background thread that runs one plan at a time.

A preempting worker (goals) runs the newest request only: submitting one
cancels the one in progress. A queueing worker (plan queries) runs requests
in the order they came, each to its end. ``cancel`` stops the running job
and drops the queued ones. Results are handed to the request's callback on
the worker thread; a job cancelled while it ran (or after it finished,
before delivery) is delivered as ``None``, so a preempted plan is never
published. A job that raises is delivered as a failure (a
:class:`~.plan_process.Solved` with the reason) and the worker keeps serving.
"""

import collections
from dataclasses import dataclass, field
import threading
import traceback

from .plan_process import Solved


@dataclass
class PlanRequest:
    """
    One planning job.

    Attributes
    ----------
    run : callable
        ``run(cancel_event)`` does the planning and returns its
        :class:`~.plan_process.Solved`.
    done : callable
        ``done(outcome)`` is called with what ``run`` returned.
    label : str
        What the job is, for logs.

    """

    run: object
    done: object
    label: str = ''
    cancel: threading.Event = field(default_factory=threading.Event)


def job_failed(exc):
    """Return the :class:`~.plan_process.Solved` of a job that raised: no plan, the reason."""
    return Solved(error=f'planning failed: {type(exc).__name__}: {exc}')


class PlanWorker:
    """
    Runs :class:`PlanRequest` jobs off the executor thread.

    Parameters
    ----------
    preempt : bool
        A new job cancels the running and queued ones (True), or waits for
        them in a first-in first-out queue (False).

    """

    def __init__(self, preempt=True):
        self._lock = threading.Condition()
        self._preempt = preempt
        self._pending = collections.deque()
        self._current = None
        self._stopping = False
        self._thread = threading.Thread(target=self._loop, name='plan_worker', daemon=True)
        self._thread.start()

    def submit(self, request):
        """Queue a job (preempting: cancelling the others); return the labels it preempted."""
        with self._lock:
            preempted = self._cancel_jobs() if self._preempt else []
            self._pending.append(request)
            self._lock.notify()
        return [job.label for job in preempted]

    def cancel(self):
        """Cancel the running and queued jobs; returns whether anything was cancelled."""
        with self._lock:
            return bool(self._cancel_jobs())

    def _cancel_jobs(self):
        """Cancel the running job and drop the queued ones (lock held); return them."""
        queued = list(self._pending)
        self._pending.clear()
        jobs = ([] if self._current is None else [self._current]) + queued
        for job in jobs:
            job.cancel.set()
        for job in queued:
            job.done(None)
        return jobs

    @property
    def busy(self):
        """Whether a job is running or queued."""
        with self._lock:
            return self._current is not None or bool(self._pending)

    def stop(self):
        """Cancel everything and end the thread."""
        self.cancel()
        with self._lock:
            self._stopping = True
            self._lock.notify()
        self._thread.join(timeout=5.0)

    def _loop(self):
        while True:
            with self._lock:
                while not self._pending and not self._stopping:
                    self._lock.wait()
                if self._stopping:
                    return
                self._current = self._pending.popleft()
            job = self._current
            try:
                outcome = job.run(job.cancel)
            except Exception as exc:  # noqa: B902 - a failed job must not end the worker
                outcome = job_failed(exc)
            with self._lock:
                self._current = None
            try:
                job.done(None if job.cancel.is_set() else outcome)
            except Exception:  # noqa: B902 - report and keep serving the next job
                traceback.print_exc()
