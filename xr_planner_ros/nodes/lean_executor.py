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
An executor that costs less per message than rclpy's, for the loop's nodes.

rclpy's :class:`~rclpy.executors.SingleThreadedExecutor` rebuilds its wait
set from every entity of every node before each wait (a context manager per
handle, a new ``WaitSet``) and runs each callback as a ``Task`` coroutine.
On this package's machines that is about 0.6 ms of CPU per message, more
than the wait and the take themselves, at every message of a 200 Hz loop.

:class:`LeanExecutor` keeps one wait set for as long as the nodes' entities
stay the same, and calls the callbacks of subscriptions, timers and services
directly. Everything else (clients, guard conditions, QoS events and other
waitables, coroutine callbacks, tasks) goes through rclpy's own handlers,
unchanged. Callbacks run in the spinning thread, one per :meth:`spin_once`,
in the order rclpy's executor takes them (waitables, timers,
subscriptions, guards, clients, services, node by node), each only when its
callback group lets it run; those of a :class:`BlockingCallbackGroup` (a
request that waits for its plan) run on a thread pool instead.
"""

from collections import deque
from concurrent.futures import ThreadPoolExecutor, wait as wait_for_futures
import enum
import inspect
import threading

from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.exceptions import InvalidHandle
from rclpy.executors import SingleThreadedExecutor, TimeoutObject
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.subscription import Subscription
from rclpy.waitable import NumberOfEntities

from ..core.units import NS_PER_S

# rcl's "wait forever".
WAIT_FOREVER_NS = -1
# The method in whose frame a failed take of a message shows.
TAKE_FRAME = '_take_message'


class BlockingCallbackGroup(ReentrantCallbackGroup):
    """Callbacks that may block (a request waiting for its plan): run on a thread pool."""


class Kind(enum.Enum):
    """What an entity is (its value: the wait set's name for it)."""

    WAITABLE = 'waitable'
    TIMER = 'timer'
    SUBSCRIPTION = 'subscription'
    GUARD = 'guard_condition'
    CLIENT = 'client'
    SERVICE = 'service'


# Entities whose plain (not coroutine) callbacks the executor calls itself.
DIRECT_KINDS = (Kind.TIMER, Kind.SUBSCRIPTION, Kind.SERVICE)
# The kinds a wait set reports by handle.
HANDLE_KINDS = (Kind.TIMER, Kind.SUBSCRIPTION, Kind.GUARD, Kind.CLIENT, Kind.SERVICE)


class Dispatch(enum.Enum):
    """How a ready entity's callback runs."""

    DIRECT = 'called by the executor'
    POOLED = 'on the pool'
    HANDLER = "through rclpy's handler"


class Ready:
    """One entity of a :class:`WaitPlan`: where it runs and how."""

    __slots__ = ('order', 'kind', 'entity', 'node', 'dispatch', 'add', 'handle')

    def __init__(self, order, kind, entity, node, dispatch):
        self.order = order
        self.kind = kind
        self.entity = entity
        self.node = node
        self.dispatch = dispatch
        self.add = None
        self.handle = None


def node_entities(node):
    """Return the waitable entities of ``node`` by kind, in the order rclpy runs them."""
    return {Kind.WAITABLE: list(node.waitables), Kind.TIMER: list(node.timers),
            Kind.SUBSCRIPTION: list(node.subscriptions), Kind.GUARD: list(node.guards),
            Kind.CLIENT: list(node.clients), Kind.SERVICE: list(node.services)}


def entity_key(snapshot):
    """Return the identity of every entity of a ``[(node, node_entities(node))]`` snapshot."""
    return tuple((id(node),) + tuple(tuple(map(id, entities)) for entities in table.values())
                 for node, table in snapshot)


def snapshot_of(nodes):
    """Return ``[(node, node_entities(node))]``: the entities of ``nodes`` at one instant."""
    return [(node, node_entities(node)) for node in nodes]


def dispatch_of(kind, entity, pooled):
    """Return how the executor runs an entity's callback."""
    if kind not in DIRECT_KINDS or inspect.iscoroutinefunction(entity.callback):
        return Dispatch.HANDLER
    if pooled and isinstance(entity.callback_group, BlockingCallbackGroup):
        return Dispatch.POOLED
    return Dispatch.DIRECT


class WaitPlan:
    """
    The entities of an executor's nodes, their handles held, and one wait set for all.

    While the plan exists every handle in it is held (entered), so no entity
    can be destroyed under a wait; a destroyed one is finalised when the
    plan is released (:meth:`release`). The executor builds a new plan when
    the entities changed, or when one of them turned out to be destroyed
    (:attr:`stale`).

    Parameters
    ----------
    snapshot : list
        ``[(node, node_entities(node))]`` of the executor's nodes.
    executor_guards : list of guard conditions
        The executor's own guard conditions (its wake-up and SIGINT guards).
    context : rclpy.context.Context
        The executor's context.
    pooled : bool
        Whether the callbacks of a :class:`BlockingCallbackGroup` run on a pool.

    """

    def __init__(self, snapshot, executor_guards, context, pooled=False):
        self.key = entity_key(snapshot)
        self.held = []
        self.entries = []       # Ready entries of the handle kinds, in run order
        self.node_guards = []
        self.waitables = []     # Ready entries
        self.by_pointer = {kind.value: {} for kind in HANDLE_KINDS}
        self.tables = [(kind, kind.value, self.by_pointer[kind.value]) for kind in HANDLE_KINDS]
        self.own_guards = []
        # Whether the executor's guard was triggered (entities added or removed).
        self.woken = False
        # Whether an entity of the plan was found destroyed.
        self.stale = False
        try:
            self._hold(context.handle)
            self._collect(snapshot, pooled)
            self.own_guards = [guard.handle for guard in executor_guards
                               if guard is not None and self._hold(guard.handle)]
            self.own_pointers = {handle.pointer for handle in self.own_guards}
            self.wait_set = self._make_wait_set(context)
        except BaseException:
            self.release()
            raise
        adders = {Kind.TIMER: self.wait_set.add_timer,
                  Kind.SUBSCRIPTION: self.wait_set.add_subscription,
                  Kind.GUARD: self.wait_set.add_guard_condition,
                  Kind.CLIENT: self.wait_set.add_client, Kind.SERVICE: self.wait_set.add_service}
        for ready in self.entries:
            ready.add = adders[ready.kind]
        self.add_guard = self.wait_set.add_guard_condition

    def _collect(self, snapshot, pooled):
        order = 0
        for node, table in snapshot:
            for kind, entities in table.items():
                for entity in entities:
                    order += 1
                    ready = Ready(order, kind, entity, node, dispatch_of(kind, entity, pooled))
                    if kind is Kind.WAITABLE:
                        if self._hold(entity):
                            self.waitables.append(ready)
                        continue
                    if not self._hold(entity.handle):
                        continue
                    ready.handle = entity.handle
                    self.by_pointer[kind.value][entity.handle.pointer] = ready
                    self.entries.append(ready)
                    if kind is Kind.GUARD:
                        self.node_guards.append(ready)

    def _make_wait_set(self, context):
        counts = NumberOfEntities()
        for ready in self.waitables:
            counts += ready.entity.get_num_entities()
        sizes = {kind: len(self.by_pointer[kind.value]) for kind in HANDLE_KINDS}
        return _rclpy.WaitSet(
            sizes[Kind.SUBSCRIPTION] + counts.num_subscriptions,
            sizes[Kind.GUARD] + len(self.own_guards) + counts.num_guard_conditions,
            sizes[Kind.TIMER] + counts.num_timers,
            sizes[Kind.CLIENT] + counts.num_clients,
            sizes[Kind.SERVICE] + counts.num_services,
            counts.num_events, context.handle)

    def _hold(self, handle):
        try:
            handle.__enter__()
        except InvalidHandle:
            return False
        self.held.append(handle)
        return True

    def release(self):
        """Let go of every handle (a destroyed entity is finalised now)."""
        while self.held:
            self.held.pop().__exit__(None, None, None)

    def wait(self, timeout_ns, can_execute):
        """
        Wait for the plan's entities; return the ready ones in rclpy's order.

        Parameters
        ----------
        timeout_ns : int
            Longest wait [ns]; -1 waits until something is ready.
        can_execute : callable
            Whether an entity may run now (rclpy's ``Executor.can_execute``:
            not taken yet, and its callback group free).

        """
        wait_set = self.wait_set
        wait_set.clear_entities()
        for ready in self.node_guards:
            if ready.entity._executor_triggered and can_execute(ready.entity):
                self._retrigger(ready.entity)
        for ready in self.entries:
            if can_execute(ready.entity):
                ready.add(ready.handle)
        waited = []
        for ready in self.waitables:
            if can_execute(ready.entity) and self._add_waitable(ready.entity):
                waited.append(ready)
        for handle in self.own_guards:
            self.add_guard(handle)
        wait_set.wait(timeout_ns)
        return self._found(waited, can_execute)

    def _found(self, waited, can_execute):
        wait_set = self.wait_set
        found = [ready for ready in waited if ready.entity.is_ready(wait_set)]
        for kind, name, table in self.tables:
            for pointer in wait_set.get_ready_entities(name):
                ready = table.get(pointer)
                if ready is None:
                    self.woken = self.woken or pointer in self.own_pointers
                elif kind is Kind.GUARD:
                    ready.entity._executor_triggered = True
                elif kind is not Kind.TIMER or ready.entity.handle.is_timer_ready():
                    found.append(ready)
        found.extend(ready for ready in self.node_guards
                     if ready.entity._executor_triggered and can_execute(ready.entity))
        found.sort(key=lambda ready: ready.order)
        return found

    def _add_waitable(self, waitable):
        """Add a waitable (a QoS event handler); a destroyed one makes the plan stale."""
        try:
            waitable.add_to_wait_set(self.wait_set)
        except InvalidHandle:
            self.stale = True
            return False
        return True

    def _retrigger(self, guard):
        """Wake again for a guard condition triggered but not handled yet."""
        try:
            guard.trigger()
        except InvalidHandle:
            self.stale = True


class LeanExecutor(SingleThreadedExecutor):
    """
    A single-threaded executor with one cached wait set and direct callbacks.

    One difference from rclpy's: once the context is shut down,
    :meth:`spin_once` returns without waiting instead of raising
    ``ExternalShutdownException`` (``spin`` returns in both).

    Parameters
    ----------
    context : rclpy.context.Context, optional
        The context to use (the default context when None).
    pool_threads : int
        Threads for the callbacks of a :class:`BlockingCallbackGroup`; with
        0 they run in the spinning thread like the others.

    """

    def __init__(self, *, context=None, pool_threads=0):
        super().__init__(context=context)
        self._plan = None
        self._plan_lock = threading.Lock()
        self._ready = deque()
        self._pool = ThreadPoolExecutor(pool_threads) if pool_threads > 0 else None
        self._pooled = []

    def __del__(self):
        """Let rclpy clean up, unless its constructor failed (a shutdown during start-up)."""
        if getattr(self, '_sigint_gc', None) is not None:
            super().__del__()

    def _spin_once_impl(self, timeout_sec=None, wait_condition=lambda: False):
        self._raise_pooled_errors()
        self._resume_tasks()
        if not self._ready:
            if wait_condition():
                return
            self._wait(_timeout_ns(timeout_sec))
        try:
            ready = self._ready.popleft()
        except IndexError:
            return  # nothing ready, or dropped by a shutdown meanwhile
        if not self._is_shutdown:
            self._run(ready)
        self._raise_pooled_errors()

    def remove_node(self, node):
        """Remove ``node``; its entities are let go of now if no wait is in progress."""
        super().remove_node(node)
        self._release_plan_unless_waiting()

    def shutdown(self, timeout_sec=None):
        """
        Stop executing callbacks; wait up to ``timeout_sec`` for the pooled ones.

        Returns whether every pooled callback finished in time. The wait plan
        is released here, or by the spinning thread when its wait returns.
        """
        pooled_done = True
        if self._pool is not None:
            # Before the guards go: a pooled callback wakes the executor when it is taken.
            pending = wait_for_futures(list(self._pooled), timeout=_wait_s(timeout_sec))
            pooled_done = not pending.not_done
        done = super().shutdown(timeout_sec) and pooled_done
        if self._pool is not None:
            self._pool.shutdown(wait=False)
        self._drop_ready()
        self._release_plan_unless_waiting()
        return done

    def _drop_ready(self):
        while self._ready:
            try:
                self._ready.popleft().entity._executor_event = False
            except IndexError:
                return

    def _release_plan_unless_waiting(self):
        """Release the plan now unless the spinning thread is in a wait (it releases it then)."""
        if self._plan_lock.acquire(blocking=False):
            try:
                self._release_plan()
            finally:
                self._plan_lock.release()

    def _release_plan(self):
        if self._plan is not None:
            self._plan.release()
            self._plan = None

    def _refresh_plan(self):
        """
        Build the wait plan again if the nodes' entities changed or one was destroyed.

        The entities are compared only after the executor's guard woke a
        wait: rclpy wakes the executor whenever a node gains or loses an
        entity, and when a node is added or removed.
        """
        plan = self._plan
        if plan is not None and not (plan.stale or plan.woken):
            return
        snapshot = snapshot_of(self.get_nodes())
        if plan is not None:
            plan.woken = False
            if not plan.stale and plan.key == entity_key(snapshot):
                return
            self._release_plan()
        self._plan = WaitPlan(snapshot, (self._guard, self._sigint_gc), self._context,
                              pooled=self._pool is not None)

    def _wait(self, timeout_ns):
        """Wait for the nodes' entities; queue the ready ones."""
        with self._plan_lock:
            if self._is_shutdown or not self._context.ok():
                self._release_plan()
                return
            self._refresh_plan()
            if self._is_shutdown:
                # Its guards may be gone already: nothing would end the wait.
                self._release_plan()
                return
            found = self._plan.wait(timeout_ns, self.can_execute)
            if self._is_shutdown or not self._context.ok():
                self._release_plan()
                return
        for ready in found:
            if ready.dispatch is not Dispatch.DIRECT:
                ready.entity._executor_event = True  # not waited on again until taken
        self._ready.extend(found)

    def _run(self, ready):
        entity = ready.entity
        if ready.dispatch is Dispatch.DIRECT:
            # A group busy with a suspended coroutine: the entity stays ready for later.
            if entity.callback_group.can_execute(entity):
                call = self._take(ready.kind, entity)
                if call is not None:
                    call()
        elif ready.dispatch is Dispatch.POOLED:
            self._pooled.append(self._pool.submit(self._pooled_work, ready.kind, entity))
        else:
            entity._executor_event = False
            handler = self._make_handler(entity, ready.node, self._rclpy_take(ready.kind))
            handler()
            if handler.done():
                handler.result()  # raise its exception

    def _pooled_work(self, kind, entity):
        if not entity.callback_group.beginning_execution(entity):
            entity._executor_event = False
            self._wake_quietly()
            return
        try:
            try:
                call = self._take(kind, entity)
            finally:
                entity._executor_event = False
                self._wake_quietly()
            if call is not None:
                call()
        finally:
            entity.callback_group.ending_execution(entity)

    def _wake_quietly(self):
        """Wake the spinning thread; nothing to wake once the executor is shut down."""
        try:
            self.wake()
        except InvalidHandle:
            pass

    def _take(self, kind, entity):
        """Take an entity's work; return the call of its callback (None: nothing to do)."""
        try:
            if kind is Kind.SUBSCRIPTION:
                return self._take_message(entity)
            if kind is Kind.TIMER:
                with entity.handle:
                    if not entity.handle.is_timer_ready():
                        return None  # cancelled since it was ready
                    entity.handle.call_timer()
                return entity.callback
            return self._take_request(entity)
        except InvalidHandle:
            self._mark_stale()  # destroyed since it was ready: wait without it
            return None

    def _mark_stale(self):
        plan = self._plan
        if plan is not None:
            plan.stale = True

    def _take_message(self, subscription):
        with subscription.handle:
            taken = subscription.handle.take_message(subscription.msg_type, subscription.raw)
        if taken is None:
            return None
        if subscription._callback_type is Subscription.CallbackType.MessageOnly:
            taken = taken[:1]
        return lambda: subscription.callback(*taken)

    def _take_request(self, service):
        with service.handle:
            request, header = service.handle.service_take_request(service.srv_type.Request)
        if header is None:
            return None

        def respond():
            service.send_response(service.callback(request, service.srv_type.Response()),
                                  header)
        return respond

    def _rclpy_take(self, kind):
        return {Kind.TIMER: self._take_timer, Kind.SUBSCRIPTION: self._take_subscription,
                Kind.GUARD: self._take_guard_condition, Kind.CLIENT: self._take_client,
                Kind.SERVICE: self._take_service, Kind.WAITABLE: self._take_waitable}[kind]

    def _resume_tasks(self):
        """Run the tasks in progress (coroutines waiting for a future) once, as rclpy does."""
        if not self._tasks:
            return
        with self._tasks_lock:
            self._tasks = [entry for entry in self._tasks
                           if not (entry[0].done() or entry[0].cancelled())]
            pending = [task for task, _, _ in reversed(self._tasks) if not task.executing()]
        for task in pending:
            task()
            if task.done():
                task.result()  # raise its exception

    def _raise_pooled_errors(self):
        """Drop the finished pooled callbacks; raise the first error among them."""
        if not self._pooled:
            return
        done = [future for future in self._pooled if future.done()]
        self._pooled = [future for future in self._pooled if not future.done()]
        for future in done:
            future.result()


def _timeout_ns(timeout_sec):
    if isinstance(timeout_sec, TimeoutObject):
        timeout_sec = timeout_sec.timeout
    if timeout_sec is None or timeout_sec < 0:
        return WAIT_FOREVER_NS
    return int(timeout_sec * NS_PER_S)


def _wait_s(timeout_sec):
    """Return a timeout for ``concurrent.futures.wait`` (None: no limit)."""
    return None if timeout_sec is None or timeout_sec < 0 else timeout_sec
