"""The one ``main()`` of every node: init, build, spin, shut down (the Jazzy pattern)."""

from __future__ import annotations

import traceback
from typing import Callable, Optional, Tuple, Type

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node

__all__ = ['run_node', 'callback_name', 'EXIT_REFUSED', 'EXIT_CRASHED']

EXIT_REFUSED = 1   #: the node refused to start (a parameter out of range, ...)
EXIT_CRASHED = 2   #: a callback raised: the node stopped


def callback_name(exc: BaseException, node: Node) -> Optional[str]:
    """
    Return the qualified name of the ``node`` method that ``exc`` came out of, if any.

    The outermost frame of the traceback whose ``self`` is ``node`` is the
    callback the executor called (a timer, subscription or service callback).
    """
    tb = exc.__traceback__
    while tb is not None:
        frame = tb.tb_frame
        if frame.f_locals.get('self') is node:
            return frame.f_code.co_qualname
        tb = tb.tb_next
    return None


def run_node(factory: Callable[[], Node], name: str, args=None,
             refusals: Tuple[Type[BaseException], ...] = (ValueError,)) -> int:
    """
    Run the node ``factory()`` builds until shutdown; return the exit status.

    The node is built before the ``try`` (docs/design.md): if building it raises one of
    ``refusals`` (a parameter out of range, a bad scenario, a link that cannot
    open) the reason is logged as fatal under ``name`` and the status is
    :data:`EXIT_REFUSED` (1). Ctrl-C and an external shutdown end the spin
    normally (status 0). An exception out of any callback is never silent: the
    node's ``on_fatal(exc)`` runs first if it has one (planner_node uses it to stop
    its setpoints and publish ABORTED), then the traceback is logged at FATAL naming
    the node and the callback, and the status is :data:`EXIT_CRASHED` (2).
    """
    rclpy.init(args=args)
    try:
        node = factory()
    except refusals as exc:
        rclpy.logging.get_logger(name).fatal(f'refusing to start: {exc}')
        rclpy.try_shutdown()
        return EXIT_REFUSED
    status = 0
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception as exc:
        status = EXIT_CRASHED
        _report_crash(node, name, exc)
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return status


def _report_crash(node: Node, name: str, exc: Exception) -> None:
    logger = rclpy.logging.get_logger(name)
    hook = getattr(node, 'on_fatal', None)
    if hook is not None:
        try:
            hook(exc)
        except Exception as hook_exc:      # still report the first failure below
            logger.error(f'on_fatal failed: {type(hook_exc).__name__}: {hook_exc}')
    where = callback_name(exc, node) or 'a callback'
    text = ''.join(traceback.format_exception(exc)).rstrip()
    logger.fatal(f'{name} stopped: {type(exc).__name__} in {where}: {exc}\n{text}')
