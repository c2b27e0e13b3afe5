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
The plan worker's two disciplines, without ROS.

Goals preempt (the newest runs); plan queries queue (issue 14, item 1):
each runs to its end, in the order submitted, and cancel drops the rest.
"""

import threading

from xr_planner_ros.nodes.plan_worker import PlanRequest, PlanWorker

TIMEOUT_S = 10.0


class Jobs:
    """Jobs that block until released, and what each delivered, in order."""

    def __init__(self):
        self.delivered = []
        self.started = []
        self.release = threading.Event()
        self.all_done = threading.Condition()

    def request(self, label):
        """Return a job that waits for :attr:`release` (or its cancel), then returns its label."""
        def run(cancel):
            self.started.append(label)
            while not (self.release.is_set() or cancel.is_set()):
                cancel.wait(0.001)
            return label

        def done(outcome):
            with self.all_done:
                self.delivered.append((label, outcome))
                self.all_done.notify_all()
        return PlanRequest(run=run, done=done, label=label)

    def wait_delivered(self, count):
        """Wait until ``count`` jobs have been delivered."""
        with self.all_done:
            assert self.all_done.wait_for(lambda: len(self.delivered) >= count, TIMEOUT_S)


def test_a_queueing_worker_runs_every_job_in_order():
    """Three queries at once: three results, first in, first out, none preempted."""
    jobs = Jobs()
    worker = PlanWorker(preempt=False)
    try:
        preempted = [worker.submit(jobs.request(label)) for label in 'abc']
        jobs.release.set()
        jobs.wait_delivered(3)
    finally:
        worker.stop()
    assert preempted == [[], [], []]
    assert jobs.delivered == [('a', 'a'), ('b', 'b'), ('c', 'c')]
    assert jobs.started == ['a', 'b', 'c']


def test_cancel_of_a_queueing_worker_answers_every_job_with_none():
    """Cancel stops the running query and drops the queued ones: each is delivered None."""
    jobs = Jobs()
    worker = PlanWorker(preempt=False)
    try:
        for label in 'abc':
            worker.submit(jobs.request(label))
        assert worker.cancel()
        jobs.wait_delivered(3)
    finally:
        worker.stop()
    assert sorted(jobs.delivered) == [('a', None), ('b', None), ('c', None)]
    assert not worker.busy


def test_a_preempting_worker_still_runs_the_newest_only():
    """Goals: a new job cancels the running and queued ones (delivered None)."""
    jobs = Jobs()
    worker = PlanWorker()
    try:
        worker.submit(jobs.request('a'))
        worker.submit(jobs.request('b'))
        last = worker.submit(jobs.request('c'))
        jobs.release.set()
        jobs.wait_delivered(3)
    finally:
        worker.stop()
    assert 'b' in last or 'a' in last
    assert dict(jobs.delivered)['c'] == 'c'
    assert dict(jobs.delivered)['a'] is None and dict(jobs.delivered)['b'] is None
