"""The Jazzy ``main`` pattern, shared by every node of the package."""

import sys

import rclpy
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException, MultiThreadedExecutor
from rclpy.executors import SingleThreadedExecutor

EXIT_BAD_CONFIGURATION = 2


def spin_node(label, factory, args=None, threads=1):
    """
    Create a node, spin it until Ctrl-C or shutdown, and clean up.

    Parameters
    ----------
    label : str
        Name used in the error message of an invalid configuration.
    factory : callable
        Builds the node (after ``rclpy.init``).
    args : list of str, optional
        Command-line arguments for ``rclpy.init``.
    threads : int
        Executor threads (1: single-threaded executor).

    Returns
    -------
    int
        Exit code: 0, or 2 when the node rejected its parameters.

    """
    rclpy.init(args=args)
    node = None
    code = 0
    try:
        node = factory()
        executor = MultiThreadedExecutor(num_threads=threads) if threads > 1 \
            else SingleThreadedExecutor()
        executor.add_node(node)
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (ValueError, ParameterException) as exc:
        print(f'{label}: invalid parameters: {exc}', file=sys.stderr, flush=True)
        code = EXIT_BAD_CONFIGURATION
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return code


def exit_with(code):
    """Exit with ``code`` unless it is 0 (keeps ``main()`` returning normally)."""
    if code:
        sys.exit(code)
