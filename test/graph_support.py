"""
A graph per test for topic-level tests (shared by test/ros and test/mavlink).

Every test gets its own ``rclpy.Context`` (``Graph``), builds its nodes with
``context=graph.context`` and spins them in one executor until a predicate holds
or a monotonic deadline passes (never a bare sleep). DDS stays on this machine
and on the test run's domain (test/conftest.py).
"""

from __future__ import annotations

import time
from typing import Callable, List

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from std_srvs.srv import Trigger


class Graph:
    """One rclpy context, one executor and the nodes of one test (a context manager)."""

    def __init__(self):
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.nodes: List[Node] = []

    def add(self, node: Node) -> Node:
        self.executor.add_node(node)
        self.nodes.append(node)
        return node

    def spin_until(self, predicate: Callable[[], bool], timeout: float = 10.0) -> bool:
        """Spin until ``predicate()`` is true (True) or ``timeout`` s pass (False)."""
        deadline = time.monotonic() + timeout
        while not predicate():
            if time.monotonic() > deadline:
                return False
            self.executor.spin_once(timeout_sec=0.005)
        return True

    def spin_for(self, seconds: float) -> None:
        """Spin for ``seconds`` of monotonic time."""
        self.spin_until(lambda: False, seconds)

    def call(self, node: Node, service: str, timeout: float = 5.0,
             ready_timeout: float = 5.0) -> Trigger.Response:
        """
        Call a std_srvs/Trigger service from ``node`` and spin until the response.

        Waits ``ready_timeout`` s for the service and ``timeout`` s for its answer.
        ``self.sent`` / ``self.answered``: wall times just before the request went
        out (the service already discovered) and when the response was in.
        """
        client = node.create_client(Trigger, service)
        assert self.spin_until(client.service_is_ready, ready_timeout), \
            f'{service} not available'
        self.sent = wall_now()
        future = client.call_async(Trigger.Request())
        assert self.spin_until(future.done, timeout), f'{service} did not answer'
        self.answered = wall_now()
        node.destroy_client(client)
        return future.result()

    def close(self) -> None:
        for node in self.nodes:
            self.executor.remove_node(node)
            node.destroy_node()
        self.executor.shutdown()
        rclpy.try_shutdown(context=self.context)

    def __enter__(self) -> 'Graph':
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def wall_now() -> float:
    """Return the system clock (s): the node clocks' time when use_sim_time is off."""
    return time.time()
