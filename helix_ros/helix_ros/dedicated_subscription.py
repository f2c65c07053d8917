"""A subscription served by a thread of its own instead of the node's executor.

Why: the controller answers every pose with rates, and rclpy's executor rebuilds its wait
set over all the node's entities (parameter services, timers, QoS event handlers, ~30 of
them) on every wake-up. With cold caches (a pose every 10 ms) that alone costs ~0.15 ms per
pose; a thread that waits on the one subscription does not (``bench/latency.py``).

The subscription is an ordinary one of the node (it shows in the graph as the node's), in a
callback group that no executor runs; everything else of the node stays on whatever
executor spins it. The callback therefore runs concurrently with the node's other
callbacks: the node must serialise them itself (the controller takes one lock in each).

The thread waits with rclpy's wait set the way ``rclpy.wait_for_message`` does. It ends on
:meth:`DedicatedSubscription.stop` or when the context shuts down; an exception from the
callback is logged (throttled) and the thread carries on with the next message.
"""

from __future__ import annotations

import threading
from collections.abc import Callable

from rclpy.callback_groups import CallbackGroup
from rclpy.guard_condition import GuardCondition
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node
from rclpy.qos import QoSProfile

_WAIT_TIMEOUT_NS = 200_000_000  # re-check the stop flag at least this often
_JOIN_TIMEOUT_S = 5.0


class _NoExecutorGroup(CallbackGroup):
    """A callback group whose entities no executor takes (a dedicated thread serves them)."""

    def can_execute(self, entity) -> bool:
        return False

    def beginning_execution(self, entity) -> bool:
        return False

    def ending_execution(self, entity) -> None:
        pass


class DedicatedSubscription:
    """``node.create_subscription(...)``, with ``callback`` run on a thread of its own.

    Parameters are those of :meth:`rclpy.node.Node.create_subscription`; ``callback`` gets
    the message (its serialized bytes when ``raw``). The thread starts at once.
    """

    def __init__(
        self,
        node: Node,
        msg_type,
        topic: str,
        callback: Callable[[object], None],
        qos_profile: QoSProfile,
        *,
        raw: bool = False,
    ):
        self._node = node
        self._callback = callback
        self._subscription = node.create_subscription(
            msg_type, topic, callback, qos_profile, callback_group=_NoExecutorGroup(), raw=raw
        )
        self._wake = GuardCondition(None, None, context=node.context)
        self._stopping = threading.Event()
        self._thread = threading.Thread(
            target=self._run, name=f"{node.get_name()}:{topic}", daemon=True
        )
        node.context.on_shutdown(self._request_stop)
        self._thread.start()

    @property
    def subscription(self):
        """The rclpy subscription (for its topic name, QoS, publisher count)."""
        return self._subscription

    def stop(self) -> None:
        """End the thread and wait for it; then the subscription may be destroyed."""
        self._request_stop()
        if self._thread is not threading.current_thread():
            self._thread.join(_JOIN_TIMEOUT_S)
        self._wake.destroy()

    def _request_stop(self) -> None:
        self._stopping.set()
        try:
            self._wake.trigger()
        except Exception:  # already destroyed, or the context is gone: the flag is enough
            pass

    def _run(self) -> None:
        subscription = self._subscription
        context = self._node.context
        try:
            wait_set = _rclpy.WaitSet(1, 1, 0, 0, 0, 0, context.handle)
        except Exception:  # the context shut down before the thread started
            return
        while not self._stopping.is_set():
            try:
                with subscription.handle, self._wake.handle:
                    wait_set.clear_entities()
                    wait_set.add_subscription(subscription.handle)
                    wait_set.add_guard_condition(self._wake.handle)
                    wait_set.wait(_WAIT_TIMEOUT_NS)
                    if self._stopping.is_set() or not wait_set.is_ready("subscription", 0):
                        continue
                    taken = subscription.handle.take_message(
                        subscription.msg_type, subscription.raw
                    )
            except Exception:  # destroyed handle or shut-down context: nothing left to serve
                if not self._stopping.is_set() and context.ok():
                    self._node.get_logger().error(
                        f"the thread serving '{subscription.topic_name}' stopped on an error",
                        throttle_duration_sec=1.0,
                    )
                return
            if taken is None:
                continue
            try:
                self._callback(taken[0])
            except Exception as error:  # a bug in the callback must not end the thread
                self._node.get_logger().error(
                    f"'{subscription.topic_name}' callback raised {error!r}",
                    throttle_duration_sec=1.0,
                )
