"""The one ``main()`` of every node: init, build, spin, shut down (the Jazzy pattern)."""

from __future__ import annotations

from typing import Callable, Tuple, Type

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node

__all__ = ['run_node']


def run_node(factory: Callable[[], Node], name: str, args=None,
             refusals: Tuple[Type[BaseException], ...] = (ValueError,)) -> int:
    """
    Run the node ``factory()`` builds until shutdown; return the exit status.

    The node is built before the ``try`` (docs/design.md): if building it raises one of
    ``refusals`` (a parameter out of range, a bad scenario, a link that cannot
    open) the reason is logged as fatal under ``name`` and the status is 1.
    Ctrl-C and an external shutdown end the spin normally (status 0).
    """
    rclpy.init(args=args)
    try:
        node = factory()
    except refusals as exc:
        rclpy.logging.get_logger(name).fatal(f'refusing to start: {exc}')
        rclpy.try_shutdown()
        return 1
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0
