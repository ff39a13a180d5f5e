"""
The one ``main()`` of every node: init, build, spin, shut down (the Jazzy pattern).

Every executable takes ``--executor {single,events,multi}`` before ``--ros-args``
(else the ``DMP_OTSA_EXECUTOR`` environment variable, else ``single``; ``companion``:
``events``): rclpy's
SingleThreadedExecutor (what ``rclpy.spin`` uses), ``rclpy.experimental.EventsExecutor``
(C++, no wait set rebuilt per wake-up: about half the CPU) or the MultiThreadedExecutor.
"""

from __future__ import annotations

import concurrent.futures
import os
import sys
import traceback
from typing import Callable, List, Optional, Sequence, Tuple, Type, Union

import rclpy
from rclpy.executors import (ExternalShutdownException, MultiThreadedExecutor,
                             SingleThreadedExecutor)
from rclpy.node import Node

__all__ = ['run_node', 'callback_name', 'make_executor', 'executor_choice', 'EXECUTORS',
           'EXECUTOR_ENV', 'EXIT_REFUSED', 'EXIT_CRASHED']

EXIT_REFUSED = 1   #: the node refused to start (a parameter out of range, ...)
EXIT_CRASHED = 2   #: a callback raised: the node stopped

#: ``--executor`` choices, see :func:`make_executor`
EXECUTORS = ('single', 'events', 'multi')
#: environment variable read when no ``--executor`` is given
EXECUTOR_ENV = 'DMP_OTSA_EXECUTOR'


def make_executor(kind: str, context=None):
    """
    Return a new executor of ``kind`` (one of :data:`EXECUTORS`) on ``context``.

    ``single``: SingleThreadedExecutor; ``events``: rclpy.experimental.EventsExecutor;
    ``multi``: MultiThreadedExecutor with 2 threads. ValueError for another name.
    """
    if kind == 'single':
        return SingleThreadedExecutor(context=context)
    if kind == 'events':
        from rclpy.experimental import EventsExecutor
        return EventsExecutor(context=context)
    if kind == 'multi':
        return MultiThreadedExecutor(num_threads=2, context=context)
    raise ValueError(f'executor {kind!r} is unknown: expected one of {", ".join(EXECUTORS)}')


def executor_choice(args: Optional[Sequence[str]] = None, default: str = 'single') -> str:
    """
    Return the executor asked for by ``--executor NAME`` (or ``--executor=NAME``).

    ``args`` is the full command line (``sys.argv`` when None); ROS arguments
    (after ``--ros-args``) are not looked at. Without the flag: the
    ``DMP_OTSA_EXECUTOR`` environment variable, else ``default``. ValueError names
    a missing or unknown value.
    """
    argv = list(sys.argv if args is None else args)
    if '--ros-args' in argv:
        argv = argv[:argv.index('--ros-args')]
    kind = os.environ.get(EXECUTOR_ENV) or default
    for i, arg in enumerate(argv):
        if arg == '--executor':
            if i + 1 >= len(argv):
                raise ValueError(f'--executor needs a value: one of {", ".join(EXECUTORS)}')
            kind = argv[i + 1]
        elif arg.startswith('--executor='):
            kind = arg.split('=', 1)[1]
    if kind not in EXECUTORS:
        raise ValueError(f'executor {kind!r} is unknown: expected one of {", ".join(EXECUTORS)}')
    return kind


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


Built = Union[Node, Sequence[Node]]


def run_node(factory: Callable[[], Built], name: str, args=None,
             refusals: Tuple[Type[BaseException], ...] = (ValueError,),
             executor: str = 'single') -> int:
    """
    Run the node(s) ``factory()`` builds until shutdown; return the exit status.

    ``factory`` returns one node, or a sequence of nodes spun together on one
    executor (the ``companion`` executable); the executor is :func:`executor_choice`'s
    (``executor``: its default).
    The nodes are built before the ``try`` (docs/design.md): if building raises one of
    ``refusals`` (a parameter out of range, a bad scenario, a link that cannot
    open) or the ``--executor`` value is unknown, the reason is logged as fatal
    under ``name`` and the status is :data:`EXIT_REFUSED` (1). Ctrl-C and an
    external shutdown end the spin normally (status 0), also when a callback that was
    still running (the multi-threaded executor) raises because the context is already
    shut down: that is logged at INFO. The nodes are destroyed only after every
    callback still running has returned (the multi-threaded executor's threads are
    joined: rclpy 7.1 does not wait for them). An exception out of any
    callback is never silent: every node's ``on_fatal(exc)`` runs first if it has
    one (planner_node uses it to stop its setpoints and publish ABORTED), then the
    traceback is logged at FATAL naming the node and the callback, and the status
    is :data:`EXIT_CRASHED` (2).
    """
    rclpy.init(args=args)
    try:
        kind = executor_choice(args, executor)
        built = factory()
    except refusals as exc:
        rclpy.logging.get_logger(name).fatal(f'refusing to start: {exc}')
        rclpy.try_shutdown()
        return EXIT_REFUSED
    nodes: List[Node] = [built] if isinstance(built, Node) else list(built)
    status = 0
    executor = make_executor(kind)
    try:
        for node in nodes:
            executor.add_node(node)
        _spin(executor)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception as exc:
        if executor.context.ok():
            status = EXIT_CRASHED
            _report_crash(nodes, name, exc)
        else:   # Ctrl-C came first: a callback still running meets the shut-down context
            rclpy.logging.get_logger(name).info(
                f'shutting down: {type(exc).__name__} in a callback after the shutdown '
                f'began ({exc})')
    finally:
        executor.shutdown()
        _join_workers(executor)
        for node in nodes:
            node.destroy_node()
        rclpy.try_shutdown()
    return status


def _join_workers(executor) -> None:
    """
    Wait for the callbacks still running in a MultiThreadedExecutor's threads.

    rclpy 7.1's ``Executor.shutdown`` does not wait for them (it tests the flag it
    has just set), so the nodes would be destroyed, and the context shut down, under
    a callback still running in a worker thread. A callback queued but not started
    is cancelled. The pool is the executor's private ``_executor``; other executors
    have none.
    """
    pool = getattr(executor, '_executor', None)
    if isinstance(pool, concurrent.futures.ThreadPoolExecutor):
        pool.shutdown(wait=True, cancel_futures=True)


def _spin(executor) -> None:
    """Spin until the context shuts down (``EventsExecutor.spin()`` busy-waits in rclpy 7.1)."""
    context = executor.context
    while context.ok():
        executor.spin_once(timeout_sec=1.0)


def _report_crash(nodes: List[Node], name: str, exc: Exception) -> None:
    logger = rclpy.logging.get_logger(name)
    for node in nodes:
        hook = getattr(node, 'on_fatal', None)
        if hook is not None:
            try:
                hook(exc)
            except Exception as hook_exc:      # still report the first failure below
                logger.error(f'on_fatal failed: {type(hook_exc).__name__}: {hook_exc}')
    where = next((w for w in (callback_name(exc, n) for n in nodes) if w), 'a callback')
    text = ''.join(traceback.format_exception(exc)).rstrip()
    logger.fatal(f'{name} stopped: {type(exc).__name__} in {where}: {exc}\n{text}')
